"""Import pybullet without its banner ("pybullet build time: ...") on stderr, so that bad
input gives exactly one line there. Every armbug module imports pybullet from here."""

from __future__ import annotations

import importlib
import os
import sys
from types import ModuleType


def _import_quietly() -> ModuleType:
    """The pybullet module, imported with file descriptor 2 pointed at /dev/null meanwhile."""
    try:
        sys.stderr.flush()
        saved_fd = os.dup(2)
    except (OSError, ValueError, AttributeError):   # no usable fd 2 (embedded interpreters)
        return importlib.import_module("pybullet")
    devnull_fd = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull_fd, 2)
    try:
        module = importlib.import_module("pybullet")
    finally:
        os.dup2(saved_fd, 2)
        os.close(saved_fd)
        os.close(devnull_fd)
    return module


pb = _import_quietly()
"""The pybullet module (untyped: every attribute is Any; wrap results in typed numpy/int/float)."""
