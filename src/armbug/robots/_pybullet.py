"""Import pybullet without its banner ("pybullet build time: ...") on stderr, so that bad
input gives exactly one line there. Every armbug module imports pybullet from here."""

from __future__ import annotations

import os
import sys


def _import_quietly():  # type: ignore[no-untyped-def]
    try:
        sys.stderr.flush()
        saved_fd = os.dup(2)
    except (OSError, ValueError, AttributeError):   # no usable fd 2 (embedded interpreters)
        import pybullet

        return pybullet
    devnull_fd = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull_fd, 2)
    try:
        import pybullet
    finally:
        os.dup2(saved_fd, 2)
        os.close(saved_fd)
        os.close(devnull_fd)
    return pybullet


pb = _import_quietly()
