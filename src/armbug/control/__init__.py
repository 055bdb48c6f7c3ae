"""Velocity controllers by their CLI names."""

from __future__ import annotations

from ..errors import InputError
from .base import ControlInput, Controller, ControlOutput
from .dls import DlsController

CONTROLLERS: dict[str, type[Controller]] = {"dls": DlsController}


def make_controller(name: str) -> Controller:
    """A controller by name; InputError naming the choices otherwise."""
    if name not in CONTROLLERS:
        raise InputError("controller", f"unknown controller {name!r}; use one of {list(CONTROLLERS)}")
    return CONTROLLERS[name]()


__all__ = ["CONTROLLERS", "ControlInput", "ControlOutput", "Controller", "make_controller"]
