"""Heavy libraries load only when a picture is made, never at `import armbug`."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("matplotlib", "imageio", "plotly", "PIL", "selenium")


def _loaded_after(statement: str) -> list[str]:
    code = f"{statement}\nimport sys\nprint(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return [m for m in out.stdout.strip().split(",") if m]


def test_import_armbug_loads_no_viz_library():
    assert _loaded_after("import armbug, armbug.cli, armbug.viz") == []


def test_viz_entry_modules_defer_their_libraries():
    """video needs Pillow for the drawing; the encoders, matplotlib and plotly load on first use."""
    loaded = _loaded_after("import armbug.viz.video, armbug.viz.report, armbug.viz.explainer, armbug.viz.replay")
    assert set(loaded) <= {"PIL"}
