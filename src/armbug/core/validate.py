"""Shared input checks and the one atomic file writer.

Every check raises `InputError(field, problem)`: the CLI turns it into one line on stderr and
exit code 2. The writer leaves either the whole new file or the old state, never half a file.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .errors import InputError


def check_number(value: Any, field: str, minimum: float | None = None, strict: bool = False,
                 allow_inf: bool = False, unit: str = "") -> float:
    """`value` as a float; a bool, a non-number, NaN, an infinity (unless `allow_inf`) or a value
    below `minimum` (at or below it when `strict`) is bad input. `unit` (e.g. "m") only words the error."""
    suffix = f" [{unit}]" if unit else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(field, f"must be a number{suffix}, got {value!r}")
    number = float(value)
    if math.isnan(number) or (math.isinf(number) and not allow_inf):
        raise InputError(field, f"must be finite{suffix}, got {value!r}")
    if minimum is not None and (number <= minimum if strict else number < minimum):
        raise InputError(field, f"must be {'>' if strict else '>='} {minimum:g}{suffix}, got {value!r}")
    return number


def check_integer(value: Any, field: str, minimum: int = 0, maximum: int | None = None) -> int:
    """`value` as an int in [minimum, maximum]; a bool or a float is bad input."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(field, f"must be an integer, got {value!r}")
    if value < minimum or (maximum is not None and value > maximum):
        bound = f"between {minimum} and {maximum}" if maximum is not None else f">= {minimum}"
        raise InputError(field, f"must be {bound}, got {value}")
    return value


def check_choice(value: Any, field: str, choices: Sequence[str]) -> str:
    """`value` if it is one of `choices`, else bad input listing them."""
    if value not in choices:
        raise InputError(field, f"unknown value {value!r}; use one of {list(choices)}")
    return str(value)


def parse_number_text(text: str, field: str, minimum: float | None = None, strict: bool = False,
                      allow_inf: bool = False, unit: str = "") -> float:
    """A number typed on the command line (e.g. "0.02", "inf" where allowed)."""
    try:
        value = float(text)
    except ValueError:
        raise InputError(field, f"must be a number, got {text!r}") from None
    return check_number(value, field, minimum, strict, allow_inf, unit)


def parse_integer_text(text: str, field: str, minimum: int = 0) -> int:
    """A non-negative (or >= minimum) integer typed on the command line."""
    try:
        value = int(text)
    except ValueError:
        raise InputError(field, f"must be an integer, got {text!r}") from None
    return check_integer(value, field, minimum)


def check_output_dir(path: str | Path | None, field: str = "--out") -> Path | None:
    """An output folder, checked before any work: an existing non-folder is bad input."""
    if path is None:
        return None
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError(field, f"{out} exists and is not a folder")
    return out


def check_output_file(path: str | Path, field: str) -> Path:
    """An output file, checked before any work: its folder must exist, and the path, if it
    exists, must be a regular file (it is replaced whole)."""
    out = Path(path)
    if not out.resolve().parent.is_dir():
        raise InputError(field, f"the folder of {out} does not exist")
    if out.exists() and not out.is_file():
        raise InputError(field, f"{out} exists and is not a regular file")
    return out


def write_atomic(path: str | Path, write: Callable[[Path], Any], field: str = "output") -> Path:
    """Write `path` whole or not at all: `write(tmp)` fills a new file created exclusively in the
    target's folder (same file system), then `os.replace` moves it into place. A target that
    exists and is not a regular file is bad input; on any error the temporary file is removed."""
    target = Path(path)
    if target.exists() and not target.is_file():
        raise InputError(field, f"{target} exists and is not a regular file")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp" + target.suffix)
    os.close(fd)                                      # mkstemp created it exclusively (O_EXCL)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def write_text_atomic(path: str | Path, text: str, field: str = "output") -> Path:
    """`write_atomic` for a UTF-8 text file."""
    return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"), field)
