"""Exceptions raised by armbug.

`InputError` marks bad input (a scenario file, a CLI argument, a parameter): the CLI turns
it into one line on stderr and exit code 2. Anything else escaping is an internal error.
"""

from __future__ import annotations


class ArmbugError(Exception):
    """Base class of every exception armbug raises on purpose."""


class InputError(ArmbugError, ValueError):
    """Bad input: names the field and what is wrong with it."""

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


class UnreachableError(InputError):
    """A task-space position the arm cannot reach (position-only IK failed)."""
