"""The results store: one SQLite file (WAL mode), one row per trial keyed by its config hash.

Rows are written by one writer, one transaction per trial, as results arrive: a sweep killed
at any moment keeps every finished trial and no half row, and a re-run skips them (resume).
The configuration columns derive from core.config: `suite`, `seed`, one column per scalar
option (planner, controller, sim, noise, max_time, ...), and `params` (JSON of the parameter
tables); an older store gains a new option's column when opened.
"""

from __future__ import annotations

import csv
import json
import math
import sqlite3
import time
from collections.abc import Iterator
from functools import partial
from pathlib import Path
from typing import Any

from ..core.config import SCENARIO_OPTIONS, TrialSpec, config_options, scalar_options
from ..core.errors import InputError
from ..core.validate import check_output_file, write_atomic
from ..core.version import __version__
from .store_file import (
    APPLICATION_ID,
    BUSY_TIMEOUT_S,
    ReadConnection,
    StoreLock,
    check_ownership,
    check_store_path,
    inspect_for_writing,
    read_header,
)
from .summary import with_metrics

SQL_TYPES = {"str": "TEXT", "float": "REAL", "int": "INTEGER"}
CONFIG_COLUMNS: tuple[str, ...] = (*SCENARIO_OPTIONS, *(name for name, _ in scalar_options()))
"""suite, seed, then every scalar TrialConfig option."""
RESULT_COLUMNS = ("status", "error", "wall_time", "attempts", "version")
BASE_COLUMNS: tuple[str, ...] = ("key", *CONFIG_COLUMNS, "params", *RESULT_COLUMNS)


def _schema() -> str:
    opts = {**SCENARIO_OPTIONS, **dict(scalar_options())}
    config = ",\n    ".join(f"{name} {SQL_TYPES[opts[name].kind]}" for name in CONFIG_COLUMNS)
    return f"""
CREATE TABLE IF NOT EXISTS trials (
    key TEXT PRIMARY KEY,
    {config},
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


def spec_columns(spec: TrialSpec) -> dict[str, Any]:
    """The spec's configuration columns: suite, seed, scalar options (no controller for the point
    sim) and `params` as JSON {"planner": {...}, "controller": {...}}."""
    canonical = spec.config.canonical()
    row: dict[str, Any] = {"suite": spec.suite, "seed": spec.seed}
    row.update({name: canonical[name] for name, _ in scalar_options()})
    params = {opt.owner: canonical[name] for name, opt in config_options() if opt.kind == "params"}
    row["params"] = json.dumps(params, sort_keys=True)
    return row


REQUIRED_COLUMNS = ("key", "suite", "seed", "planner", "params", "status", "metrics")
"""A table without these is not an armbug store; other missing columns (an older version's) read as NULL."""


def _row(spec: TrialSpec, status: str, metrics: dict[str, Any], wall_time: float, error: str | None,
         attempts: int) -> dict[str, Any]:
    """A trial's store row, column name -> value; `wall_time` in [s]."""
    return {"key": spec.key, **spec_columns(spec), "config": spec.canonical_json(), "status": status,
            "error": error, "metrics": json.dumps(_json_safe(metrics)), "wall_time": wall_time,
            "attempts": attempts, "version": __version__, "finished_at": time.time()}


def _insert_sql(row: dict[str, Any]) -> str:
    """The INSERT OR REPLACE statement of a row of these columns (a newer row replaces an older)."""
    return f"INSERT OR REPLACE INTO trials ({', '.join(row)}) VALUES ({', '.join('?' * len(row))})"


class ResultsStore:
    """A results store at `path` (created, with its folder, if missing); trajectories beside it in
    `trajectory_dir` (default: <stem>-trajectories/). Opened through experiments.store_file: a file
    that is not armbug's, or a symbolic link, is refused before anything is written; a writer holds
    the store's lock (a second one is refused); `readonly` opens an existing store for reading only,
    creating no file beside it. `field` names the store in error messages (--store, STORE, --out)."""

    def __init__(self, path: str | Path, trajectory_dir: str | Path | None = None, readonly: bool = False,
                 field: str | None = None) -> None:
        self.path = Path(path)
        self.field = field or ("STORE" if readonly else "--store")
        if not readonly:
            check_store_path(self.path, self.field)     # a reader may follow a link: it changes nothing
        elif self.path.exists() and not self.path.is_file():
            raise InputError(self.field, f"{self.path} is not a file")
        self._trajectory_dir = Path(trajectory_dir) if trajectory_dir is not None else None
        self.readonly = readonly
        self._reader: ReadConnection | None = None
        self._lock: StoreLock | None = None
        if readonly:
            read_header(self.path, self.field)
            self._reader = ReadConnection(self.path, self.field)
            self._db = self._reader.db
            try:
                check_ownership(self._db, self.path, self.field, REQUIRED_COLUMNS)
                self._columns = self._check_schema()
            except InputError:
                self._reader.close()
                raise
            return
        self._open_for_writing()

    def _open_for_writing(self) -> None:
        """Lock, check ownership read-only, and only then switch to WAL and create the table."""
        existed = self.path.exists()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(self.field, f"cannot create the folder of {self.path}: {exc.strerror}") from None
        self._lock = StoreLock(self.path, self.field, exclusive=True, create=True)
        try:
            kind = inspect_for_writing(self.path, self.field, REQUIRED_COLUMNS)
            self._db = sqlite3.connect(self.path, timeout=BUSY_TIMEOUT_S)
        except BaseException:
            self._lock.release()
            if not existed:
                self.path.unlink(missing_ok=True)     # the empty file the lock created
            raise
        try:
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            if kind == "new":
                self._db.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            self._db.executescript(_schema())
            self._add_missing_columns()
            self._columns = self._check_schema()
        except (sqlite3.Error, InputError) as exc:
            self.close()                         # a refused store keeps no connection open
            if isinstance(exc, InputError):
                raise
            raise InputError(self.field, f"cannot write {self.path}: {exc}") from None

    def _check_schema(self) -> set[str]:
        """The trials table's columns; a file without an armbug `trials` table is bad input naming it."""
        try:
            have = {row[1] for row in self._db.execute("PRAGMA table_info(trials)")}
        except sqlite3.DatabaseError as exc:
            raise InputError(self.field, f"{self.path} is not an armbug results store: {exc}") from None
        if not have:
            raise InputError(self.field, f"{self.path} is not an armbug results store (it has no `trials` table)")
        missing = [c for c in REQUIRED_COLUMNS if c not in have]
        if missing:
            raise InputError(self.field, f"{self.path} is not an armbug results store: its `trials` table lacks "
                                         f"the columns {', '.join(missing)}")
        return have

    def _add_missing_columns(self) -> None:
        """A store written before an option existed gains its column (NULL for the old rows)."""
        have = {row[1] for row in self._db.execute("PRAGMA table_info(trials)")}
        opts = dict(scalar_options())
        for name in CONFIG_COLUMNS:
            if name not in have:
                self._db.execute(f"ALTER TABLE trials ADD COLUMN {name} {SQL_TYPES[opts[name].kind]}")

    def _query(self, sql: str, params: tuple[Any, ...] = ()) -> list[Any]:
        """Every row of a read query; an unreadable (e.g. page-corrupted) store is bad input naming it."""
        try:
            return list(self._db.execute(sql, params))
        except sqlite3.DatabaseError as exc:
            raise InputError(self.field, f"{self.path} cannot be read: {exc}") from None

    @classmethod
    def open_existing(cls, path: str | Path, trajectory_dir: str | Path | None = None) -> ResultsStore:
        """An existing store, read-only (for export, report, plot): a missing file is bad input."""
        if not Path(path).is_file():
            raise InputError("STORE", f"{path} does not exist")
        return cls(path, trajectory_dir, readonly=True)

    def close(self) -> None:
        """Close the database connection (a writer: then drop the lock; a reader: its temporary copy)."""
        db = getattr(self, "_db", None)
        if self._reader is not None:
            self._reader.close()
        elif db is not None:
            db.close()
        if self._lock is not None:
            self._lock.release()

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def trajectory_dir(self) -> Path:
        """Where the trials' trajectory .npz files are saved, one per key."""
        if self._trajectory_dir is not None:
            return self._trajectory_dir
        return self.path.with_name(self.path.stem + "-trajectories")

    def trajectory_path(self, key: str) -> Path:
        """The saved trajectory of the trial with this key (it may not exist)."""
        return self.trajectory_dir / f"{key}.npz"

    def finished_keys(self, retry_errors: bool = False) -> set[str]:
        """Keys of every stored trial (`retry_errors`: but those stored as `error`)."""
        where = " WHERE status != 'error'" if retry_errors else ""
        return {row[0] for row in self._query(f"SELECT key FROM trials{where}")}

    def error_keys(self) -> set[str]:
        """Keys of the trials stored as `error` (a resume retries them)."""
        return {row[0] for row in self._query("SELECT key FROM trials WHERE status = 'error'")}

    def write(self, spec: TrialSpec, status: str, metrics: dict[str, Any], wall_time: float,
              error: str | None = None, attempts: int = 1) -> None:
        """One trial's row, in its own transaction (replacing an older row of the same key);
        `wall_time` in [s]."""
        row = _row(spec, status, metrics, wall_time, error, attempts)
        self._write([row])

    def write_many(self, results: list[tuple[TrialSpec, dict[str, Any], int]]) -> None:
        """Several trials' rows in one transaction, in the given order: (spec, executor result
        row {status, metrics, error, wall_time [s]}, attempts) each."""
        rows = [_row(spec, r["status"], r["metrics"], r["wall_time"], r["error"], attempts)
                for spec, r, attempts in results]
        if rows:
            self._write(rows)

    def _write(self, rows: list[dict[str, Any]]) -> None:
        """Rows in one transaction; a store that cannot be written (read-only, immutable, full disk,
        corrupt) is bad input naming it -- every row committed before stays."""
        try:
            with self._db:
                self._db.executemany(_insert_sql(rows[0]), [tuple(row.values()) for row in rows])
        except sqlite3.DatabaseError as exc:
            raise InputError(self.field, f"cannot write {self.path}: {exc} (the rows written before are kept)"
                             ) from None

    def rows(self) -> Iterator[dict[str, Any]]:
        """Every trial as a flat dict: the base columns and every metric (a column an older store lacks
        is None); a metrics cell that is not a JSON object is bad input naming the file and the trial."""
        select = ", ".join(c if c in self._columns else f"NULL AS {c}" for c in BASE_COLUMNS)
        try:
            cursor = self._db.execute(f"SELECT {select}, metrics FROM trials ORDER BY rowid")
            for values in cursor:
                row = dict(zip(BASE_COLUMNS, values[:-1]))
                yield with_metrics(row, self._metrics(row["key"], values[-1]))
        except sqlite3.DatabaseError as exc:
            raise InputError(self.field, f"{self.path} cannot be read: {exc}") from None

    def _metrics(self, key: Any, text: Any) -> dict[str, Any]:
        try:
            metrics = json.loads(text) if isinstance(text, (str, bytes)) else None
        except (ValueError, RecursionError):
            metrics = None
        if not isinstance(metrics, dict):
            raise InputError(self.field, f"{self.path}: the metrics of trial {str(key)[:12]} are not a JSON object")
        return metrics

    def count(self) -> int:
        """The number of stored trials."""
        return int(self._query("SELECT COUNT(*) FROM trials")[0][0])

    def count_of(self, keys: set[str]) -> int:
        """How many of these keys are stored (a sweep counts its own trials, not the store's others)."""
        return len(keys & {row[0] for row in self._query("SELECT key FROM trials")})

    def integrity_ok(self) -> bool:
        """SQLite's `PRAGMA integrity_check` passes."""
        return bool(self._query("PRAGMA integrity_check")[0][0] == "ok")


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


def write_rows_csv(rows: list[dict[str, Any]], out_path: str | Path, columns: list[str],
                   field: str = "--csv") -> None:
    """Rows as one CSV file, written atomically (lists and dicts as JSON; missing cells empty)."""
    write_atomic(out_path, partial(write_csv_file, rows, columns), field)


def write_csv_file(rows: list[dict[str, Any]], columns: list[str], path: Path) -> None:
    """Rows as CSV into `path` (lists and dicts as JSON; missing cells empty)."""
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(v) for k, v in row.items()})


def export_csv(store: ResultsStore, out_path: str | Path) -> int:
    """Write the store as CSV (one row per trial), whole or not at all; the number of rows."""
    check_output_file(out_path, "--csv", [store.path])
    rows = list(store.rows())
    write_rows_csv(rows, out_path, export_columns(rows))
    return len(rows)


def export_parquet(store: ResultsStore, out_path: str | Path) -> int:
    """Write the store as Parquet (needs pyarrow: the `parquet` extra); the number of rows."""
    try:
        import pyarrow as pa  # type: ignore[import-not-found, unused-ignore]
        import pyarrow.parquet as pq  # type: ignore[import-not-found, unused-ignore]
    except ImportError:
        raise InputError("--parquet", "needs pyarrow: pip install 'armbug[parquet]'") from None
    check_output_file(out_path, "--parquet", [store.path])
    rows = list(store.rows())
    columns = export_columns(rows)
    table = pa.table({c: [_cell(r.get(c)) for r in rows] for c in columns})
    write_atomic(out_path, lambda tmp: pq.write_table(table, tmp), "--parquet")
    return len(rows)

