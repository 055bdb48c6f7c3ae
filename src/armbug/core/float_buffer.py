"""Python floats written into a numpy array's memory in one call (`FloatBuffer.write`).

A controller step builds its rows on Python floats (a numpy call on a 3-vector costs more than
the arithmetic) and must then hand them to numpy. Assigning a list to an array slice converts
element by element (~2.6 us for 42 floats); `struct.pack_into` on the array's bytes writes the
same IEEE doubles in about half that. The values are stored exactly (a float is its double).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence

import numpy as np

DOUBLE_BYTES = 8
"""The size of a float64 [bytes]."""


class FloatBuffer:
    """A C-contiguous float64 array (any shape), seen as a flat sequence of doubles."""

    def __init__(self, array: np.ndarray) -> None:
        if array.dtype != np.float64 or not array.flags.c_contiguous:
            raise ValueError("FloatBuffer needs a C-contiguous float64 array")
        self.array = array
        self._bytes = memoryview(array.data).cast("B")
        self._packers: dict[int, Callable[..., None]] = {}
        """struct.Struct(count doubles).pack_into by count (a step's counts repeat)."""

    def write(self, start: int, values: Sequence[float]) -> None:
        """array.flat[start:start + len(values)] = values (struct.error, nothing written, when
        they would run past the array's end)."""
        count = len(values)
        pack = self._packers.get(count)
        if pack is None:
            pack = self._packers[count] = struct.Struct(f"={count}d").pack_into
        pack(self._bytes, DOUBLE_BYTES * start, *values)
