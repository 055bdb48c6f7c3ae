"""The results store: one SQLite file (WAL mode), one row per trial keyed by its config hash.

Rows are written by one writer, one transaction per trial, as results arrive: a sweep killed
at any moment keeps every finished trial and no half row, and a re-run skips them (resume).
"""

from __future__ import annotations

import csv
import json
import math
import sqlite3
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .. import __version__
from ..core.errors import InputError
from .spec import TrialSpec

SCHEMA = """
CREATE TABLE IF NOT EXISTS trials (
    key TEXT PRIMARY KEY,
    planner TEXT NOT NULL, controller TEXT, sim TEXT NOT NULL, suite TEXT NOT NULL,
    seed INTEGER NOT NULL, noise REAL NOT NULL,
    params TEXT NOT NULL,          -- JSON: planner_params and controller_params
    config TEXT NOT NULL,          -- the spec's canonical JSON (what the key hashes)
    status TEXT NOT NULL,          -- reached | timeout | deadlock | collision | error
    error TEXT,
    metrics TEXT NOT NULL,         -- JSON object of the trial's metrics
    wall_time REAL NOT NULL,       -- [s]
    attempts INTEGER NOT NULL,
    version TEXT NOT NULL,
    finished_at REAL NOT NULL      -- Unix time [s]
);
"""
BASE_COLUMNS = ("key", "planner", "controller", "sim", "suite", "seed", "noise", "params", "status", "error",
                "wall_time", "attempts", "version")
BUSY_TIMEOUT_S = 30.0


class ResultsStore:
    """A results store at `path` (created with its folder if missing)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_file():
            raise InputError("--store", f"{self.path} is not a file")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._db = sqlite3.connect(self.path, timeout=BUSY_TIMEOUT_S)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.executescript(SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise InputError("--store", f"{self.path} is not an armbug results store: {exc}") from None

    @classmethod
    def open_existing(cls, path: str | Path) -> ResultsStore:
        """An existing store (for export and report): a missing file is bad input."""
        if not Path(path).is_file():
            raise InputError("STORE", f"{path} does not exist")
        return cls(path)

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def trajectory_dir(self) -> Path:
        return self.path.with_name(self.path.stem + "-trajectories")

    def finished_keys(self) -> set[str]:
        return {row[0] for row in self._db.execute("SELECT key FROM trials")}

    def write(self, spec: TrialSpec, status: str, metrics: dict[str, Any], wall_time: float,
              error: str | None = None, attempts: int = 1) -> None:
        """One trial's row, in its own transaction (replacing an older row of the same key)."""
        params = {"planner": spec.planner_params, "controller": spec.controller_params}
        with self._db:
            self._db.execute(
                "INSERT OR REPLACE INTO trials VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                (spec.key, spec.planner, spec.controller if spec.sim != "point" else None, spec.sim, spec.suite,
                 spec.seed, spec.noise, json.dumps(params, sort_keys=True), spec.canonical_json(), status, error,
                 json.dumps(_json_safe(metrics)), wall_time, attempts, __version__, time.time()))

    def rows(self) -> Iterator[dict[str, Any]]:
        """Every trial as a flat dict: the base columns and every metric."""
        cursor = self._db.execute(f"SELECT {', '.join(BASE_COLUMNS)}, metrics FROM trials ORDER BY rowid")
        for values in cursor:
            row = dict(zip(BASE_COLUMNS, values[:-1]))
            row.update(json.loads(values[-1]))
            yield row

    def count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM trials").fetchone()[0])


def _json_safe(value: Any) -> Any:
    """NaN and infinities become null (JSON has neither)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def export_columns(rows: list[dict[str, Any]]) -> list[str]:
    """The base columns, then every metric name in first-seen order."""
    columns = list(BASE_COLUMNS)
    for row in rows:
        for name in row:
            if name not in columns:
                columns.append(name)
    return columns


def _cell(value: Any) -> Any:
    return json.dumps(value) if isinstance(value, (list, dict)) else value


def export_csv(store: ResultsStore, out_path: str | Path) -> int:
    """Write the store as CSV (one row per trial), whole or not at all; the number of rows."""
    rows = list(store.rows())
    out_path = Path(out_path)
    tmp = out_path.with_name(f".{out_path.name}.tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=export_columns(rows))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(v) for k, v in row.items()})
    tmp.replace(out_path)
    return len(rows)


def export_parquet(store: ResultsStore, out_path: str | Path) -> int:
    """Write the store as Parquet (needs pyarrow: the `parquet` extra)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise InputError("--parquet", "needs pyarrow: pip install 'armbug[parquet]'") from None
    rows = list(store.rows())
    columns = export_columns(rows)
    table = pa.table({c: [_cell(r.get(c)) for r in rows] for c in columns})
    out_path = Path(out_path)
    tmp = out_path.with_name(f".{out_path.name}.tmp")
    pq.write_table(table, tmp)
    tmp.replace(out_path)
    return len(rows)
