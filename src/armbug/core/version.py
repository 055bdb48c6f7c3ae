"""The package version, in the pure core so every layer can stamp records without importing `armbug`."""

from __future__ import annotations

__version__ = "0.1.0"
