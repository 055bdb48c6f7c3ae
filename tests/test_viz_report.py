"""The HTML report: self-contained, and in headless Chromium its 3-D replays draw without console errors."""

from __future__ import annotations

import io
import shutil
import tempfile
import time
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("plotly")

import armbug  # noqa: E402
from armbug.experiments.bench import summarize, write_outputs  # noqa: E402
from armbug.viz.replay import TRAIL_COLOR, replay_data, replay_figure  # noqa: E402
from armbug.viz.report import write_html_report  # noqa: E402

CHROMEDRIVER_PATHS = ("/usr/bin/chromedriver", "/usr/lib/chromium/chromedriver")
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
CHROME_FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--no-first-run", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                "--host-resolver-rules=MAP * ~NOTFOUND", "--window-size=1280,1000")
"""Headless, software WebGL (SwiftShader), and no network at all: the page must not need it."""
PAGE_TIMEOUT_S = 60.0
MIN_CANVAS_COLOURS = 40
MIN_TRAIL_PIXELS = 20
TRAIL_TOLERANCE = 40
"""A screenshot pixel within this of the trail colour (per channel) counts as trail."""


class _Tags(HTMLParser):
    """Every start tag with its attributes (script bodies are data, not tags)."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    rows = []
    for planner in ("go-to-goal", "boundary-following"):
        for seed in range(3):
            result = armbug.run_trial(armbug.seed_scenario(seed), planner=planner, sim="point")
            row = {"planner": planner, "controller": None, "sim": "point", "suite": "seed", "seed": seed,
                   "status": result.status, "wall_time": 0.0}
            row.update(result.metrics)
            rows.append(row)
    write_outputs(tmp / "bench", rows, summarize(rows), {"sim": "point"})
    replays = [armbug.run_trial(armbug.seed_scenario(0), sim="kinematic"),
               armbug.run_trial(armbug.seed_scenario(1), sim="point")]
    path = write_html_report(tmp / "bench", tmp / "report.html", replay_results=replays)
    return path, replays


def test_page_is_self_contained(report):
    path, replays = report
    text = path.read_text(encoding="utf-8")
    parser = _Tags()
    parser.feed(text)
    for tag, attrs in parser.tags:
        for name in ("src", "href", "data", "action", "poster"):
            value = (attrs.get(name) or "").strip().lower()
            assert not value.startswith(("http:", "https:", "//", "ftp:")), f"<{tag} {name}={value[:60]}>"
        if tag == "script":
            assert "src" not in attrs                      # every script is inline
        if tag == "link":
            assert (attrs.get("rel") or "") != "stylesheet"
    images = [a for t, a in parser.tags if t == "img"]
    assert len(images) == 3 and all(a["src"].startswith("data:image/png;base64,") for a in images)
    assert text.count('class="replay"') == len(replays)
    assert "<table" in text and "boundary-following" in text and "Wilson" in text
    # The checks above pass vacuously on a page with no script: the replays need plotly.js inline.
    assert sum(1 for tag, _ in parser.tags if tag == "script") >= 1
    assert "* plotly.js v" in text and text.count("Plotly.newPlot") >= len(replays)


def test_replay_data_is_the_arm_skeleton(report):
    _, replays = report
    data = replay_data(replays[0])
    assert data.links_world.shape == (len(data.sample_index), 8, 3)
    np.testing.assert_allclose(data.links_world[:, -1], replays[0].trajectory.x[data.sample_index], atol=1e-9)
    np.testing.assert_allclose(data.links_world[:, 0], 0.0, atol=1e-12)          # fixed base at the origin
    fig = replay_figure(replays[0])
    assert len(fig.frames) == len(data.sample_index) > 1
    assert replay_data(replays[1]).links_world.shape[1] == 0                      # point sim: no arm


def _browser_or_skip():
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (pip install selenium)")
    browser = next((shutil.which(n) for n in CHROMIUM_NAMES if shutil.which(n)), None)
    driver = next((p for p in CHROMEDRIVER_PATHS if Path(p).exists()), shutil.which("chromedriver"))
    if browser is None or driver is None:
        pytest.skip("Chromium and chromedriver are not installed (apt-get install chromium chromium-driver)")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in CHROME_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tempfile.mkdtemp(prefix='armbug-chromium-')}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(driver), options=options)


def _png_rgb(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def _trail_pixels(image: np.ndarray) -> int:
    target = np.array([int(TRAIL_COLOR[k:k + 2], 16) for k in (1, 3, 5)])
    return int(np.count_nonzero(np.all(np.abs(image.astype(int) - target) <= TRAIL_TOLERANCE, axis=2)))


@pytest.mark.slow
def test_page_opens_in_headless_chromium_and_the_replay_draws(report):
    path, replays = report
    from selenium.webdriver.common.by import By

    driver = _browser_or_skip()
    try:
        driver.set_page_load_timeout(PAGE_TIMEOUT_S)
        driver.get(path.as_uri())
        deadline = time.monotonic() + PAGE_TIMEOUT_S
        selector = ".js-plotly-plot .gl-container canvas"
        while time.monotonic() < deadline:
            if driver.execute_script(f"return document.querySelectorAll('{selector}').length") >= len(replays):
                break
            time.sleep(0.2)
        else:
            pytest.fail("the plotly replays did not render a WebGL canvas")
        time.sleep(1.0)                                      # let the first WebGL frame land
        canvas = driver.find_element(By.CSS_SELECTOR, "#replay-0 .gl-container canvas")
        driver.execute_script("arguments[0].scrollIntoView()", canvas)
        final = _png_rgb(canvas.screenshot_as_png)
        assert len(np.unique(final.reshape(-1, 3), axis=0)) > MIN_CANVAS_COLOURS
        assert _trail_pixels(final) > MIN_TRAIL_PIXELS       # the red EE trail is drawn in 3-D
        # Scrub to the first frame: the trail (the whole path at the last frame) mostly goes.
        driver.execute_script("Plotly.animate('replay-0', ['0'], {frame: {duration: 0, redraw: true}, "
                              "transition: {duration: 0}, mode: 'immediate'})")
        time.sleep(1.0)
        first = _png_rgb(canvas.screenshot_as_png)
        assert _trail_pixels(first) < 0.5 * _trail_pixels(final)
        resources = driver.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
        assert not [r for r in resources if r.startswith(("http:", "https:"))]
        severe = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert not severe, severe
    finally:
        driver.quit()
