"""What the pictures are made from: one trial (anything shaped like a finished trial's result --
see `TrialResultLike` -- or an `armbug run --out` folder), and many trials (an `armbug bench --out`
folder with results.csv and summary.json, or a sweep's results store). No heavy imports here, and
no import of the trial loop: viz reads records, it never runs a trial."""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.config import TrialConfig
from ..core.errors import InputError
from ..core.records import Trajectory
from ..core.robot_spec import NAMED_ARMS, RobotSpec, named_robot, pybullet_data_dir, urdf_robot
from ..core.scenario import Scenario
from ..core.validate import read_json_file
from ..planners import MODE_NAMES

RUN_FILES = ("scenario.json", "trajectory.npz", "result.json")
BENCH_FILES = ("results.csv",)
NUMERIC_COLUMNS = ("seed", "time", "path_length", "shortest_path", "path_ratio", "time_ratio",
                   "min_clearance_ee", "min_clearance_arm", "mode_switches", "max_joint_speed_ratio",
                   "min_joint_limit_margin", "longest_stall", "final_error", "wall_time",
                   "effort_torque", "effort_dynamic", "energy", "effort_accel", "jerk_ee", "max_torque_ratio",
                   "tracking_error", "saturated_steps")
INT_COLUMNS = ("seed", "mode_switches", "saturated_steps")


@runtime_checkable
class TrialResultLike(Protocol):
    """What viz needs of a finished trial's result (`armbug.trial.TrialResult` is one): the
    scenario, the recorded trajectory, the ending and metrics, and the configuration that names
    the planner and the sim. Structural, so viz never imports the trial loop."""

    @property
    def status(self) -> str:
        """reached | timeout | deadlock | collision."""

    @property
    def metrics(self) -> Mapping[str, Any]:
        """result.json's metrics (SI units: [m], [s], ratios)."""

    @property
    def trajectory(self) -> Trajectory:
        """The recorded trajectory (world frame, SI units)."""

    @property
    def scenario(self) -> Scenario:
        """The scenario the trial ran on."""

    @property
    def config(self) -> TrialConfig:
        """The trial's options; viz reads `planner` and `sim`."""


ANY_SPEED_LIMIT_RAD_S = 10.0
"""A replayed --urdf arm whose URDF has no velocity limits is drawn with this [rad/s] (drawing
needs none; the trial's own --speed-limit is not recorded)."""


@dataclass
class TrialRecord:
    """One trial as the viz needs it: scenario, trajectory and the labels of its result."""

    scenario: Scenario
    trajectory: Trajectory
    planner: str
    sim: str
    status: str
    metrics: dict[str, Any] = field(default_factory=dict)
    mode_names: dict[int, str] = field(default_factory=lambda: dict(MODE_NAMES))

    @property
    def has_arm(self) -> bool:
        """False for the point sim (q has shape (T, 0))."""
        return bool(self.trajectory.q.shape[1] > 0)

    @property
    def arm_spec(self) -> RobotSpec:
        """The arm the trial ran (result.json's `robot` object: a named arm by name, any other by its
        URDF and EE link); the iiwa for a record without one."""
        robot = self.metrics.get("robot")
        if not isinstance(robot, Mapping):
            return named_robot("iiwa")
        name, urdf, ee_link = robot.get("name"), str(robot.get("urdf", "")), str(robot.get("ee_link", ""))
        if name in NAMED_ARMS and named_robot(str(name)).urdf == urdf:
            return named_robot(str(name))
        path = urdf if os.path.isabs(urdf) else os.path.join(pybullet_data_dir(), urdf)
        return urdf_robot(path, ee_link, ANY_SPEED_LIMIT_RAD_S)

    @property
    def duration_s(self) -> float:
        """Simulated time of the last recorded sample [s]."""
        return float(self.trajectory.t[-1]) if len(self.trajectory) else 0.0

    @property
    def label(self) -> str:
        """e.g. 'seed-0 boundary-following [kinematic]: reached'."""
        return f"{self.scenario.name} {self.planner} [{self.sim}]: {self.status}"

    def mode_name(self, code: int) -> str:
        """The name of mode `code` (its number as text when unknown)."""
        return self.mode_names.get(int(code), str(int(code)))

    @classmethod
    def from_result(cls, result: TrialResultLike) -> TrialRecord:
        """The record of a finished trial's result (e.g. `armbug.run_trial(...)`'s)."""
        return cls(scenario=result.scenario, trajectory=result.trajectory, planner=result.config.planner,
                   sim=result.config.sim, status=result.status, metrics=dict(result.metrics))

    @classmethod
    def from_run_dir(cls, run_dir: str | Path) -> TrialRecord:
        """Read `armbug run --out DIR`'s three files; InputError naming a missing one."""
        run_dir = Path(run_dir)
        for name in RUN_FILES:
            if not (run_dir / name).is_file():
                raise InputError("run_dir", f"{run_dir} has no {name} (expected `armbug run --out` output)")
        scenario = Scenario.from_json(run_dir / "scenario.json")
        trajectory = Trajectory.load_npz(run_dir / "trajectory.npz")
        result = read_json_file(run_dir / "result.json", "run_dir", "a result.json")
        if not isinstance(result, dict):
            raise InputError("run_dir", f"{run_dir / 'result.json'} must hold a JSON object, "
                                        f"got {type(result).__name__}")
        try:
            modes = {int(k): str(v) for k, v in dict(result.get("modes") or {}).items()} or dict(MODE_NAMES)
        except (TypeError, ValueError):
            raise InputError("run_dir", f"{run_dir / 'result.json'}: `modes` must map mode codes to names") from None
        return cls(scenario=scenario, trajectory=trajectory, planner=str(result.get("planner", "?")),
                   sim=str(result.get("sim", "?")), status=str(result.get("status", "?")),
                   metrics=result, mode_names=modes)


TrialLike = TrialResultLike | TrialRecord | str | Path
"""One trial: a result (TrialResultLike), a TrialRecord or an `armbug run --out` folder."""


def as_record(trial: TrialLike) -> TrialRecord:
    """A TrialRecord from a trial result, a TrialRecord or an `armbug run --out` folder."""
    if isinstance(trial, TrialRecord):
        return trial
    if isinstance(trial, (str, Path)):
        return TrialRecord.from_run_dir(trial)
    if isinstance(trial, TrialResultLike):
        return TrialRecord.from_result(trial)
    raise InputError("trial", f"expected a trial result, TrialRecord or run folder, got {type(trial).__name__}")


def obstacle_centers_at(record: TrialRecord, t_s: float) -> list[NDArray[np.float64]]:
    """Every obstacle's centre [m] at time t [s] (moving obstacles from the scenario's centre at
    t = 0 by their velocity, path or sweep, as the simulation moves them)."""
    return [o.position_at(t_s) for o in record.scenario.obstacles]


def switch_indices(mode: ArrayLike) -> NDArray[np.intp]:
    """Sample indices where the mode differs from the previous sample's, shape (S,)."""
    return np.flatnonzero(np.diff(np.asarray(mode, dtype=np.int64))) + 1


def frame_sample_indices(t_s: ArrayLike, fps: float, hold_s: float = 0.0) -> NDArray[np.intp]:
    """Trajectory row shown by each video frame, shape (N,): for a trajectory lasting D [s],
    N = round(D * fps) + 1 frames, frame k showing the sample nearest to min(k / fps, D) and the
    last frame the last sample, then round(hold_s * fps) repeats of the last sample."""
    if not (np.isfinite(fps) and fps > 0):
        raise InputError("fps", f"must be a finite number > 0 [1/s], got {fps}")
    if not (np.isfinite(hold_s) and hold_s >= 0):
        raise InputError("hold_s", f"must be a finite number >= 0 [s], got {hold_s}")
    t = np.asarray(t_s, dtype=np.float64)       # (T,) [s]
    if t.size == 0:
        raise InputError("trajectory", "has no samples")
    duration = float(t[-1] - t[0])
    count = int(round(duration * fps)) + 1
    times = np.minimum(t[0] + np.arange(count) / fps, t[-1])
    times[-1] = t[-1]
    after = np.clip(np.searchsorted(t, times), 0, len(t) - 1)    # first sample at or after
    before = np.clip(after - 1, 0, len(t) - 1)
    nearest = np.where(np.abs(t[before] - times) <= np.abs(t[after] - times), before, after)
    hold = np.full(int(round(hold_s * fps)), nearest[-1])
    return np.concatenate([nearest, hold]).astype(np.intp)


# -- bench folders --------------------------------------------------------------------------------
def _parse_cell(column: str, text: str) -> Any:
    if column not in NUMERIC_COLUMNS:
        return text
    if text == "" or text.lower() in ("none", "nan"):
        return None
    value = float(text)
    if column in INT_COLUMNS and math.isfinite(value):
        return int(value)
    return value


def read_results_csv(path: str | Path) -> list[dict[str, Any]]:
    """results.csv as a list of rows (numbers parsed, empty cells None)."""
    with Path(path).open(newline="") as fh:
        return [{k: _parse_cell(k, v) for k, v in row.items()} for row in csv.DictReader(fh)]


GROUP_BY = ("planner", "controller", "sim", "suite", "noise", "params")
"""A bench or sweep row's group: as experiments.report.GROUP_BY (fields a bench row lacks are None)."""
SQLITE_MAGIC = b"SQLite format 3\x00"


def _params_text(value: Any) -> str:
    if value in (None, "", "{}"):
        return ""
    data = json.loads(value) if isinstance(value, str) else value
    parts = [f"{k}={v}" for owner in ("planner", "controller") for k, v in sorted((data.get(owner) or {}).items())]
    return ", ".join(parts)


@dataclass
class BenchData:
    """A bench folder or a sweep store: every trial row and the run's meta (bench only, may be empty)."""

    rows: list[dict[str, Any]]
    meta: dict[str, Any] = field(default_factory=dict)
    source: Path | None = None
    is_store: bool = False

    def groups(self) -> dict[tuple[Any, ...], list[dict[str, Any]]]:
        """Rows by GROUP_BY values, in first-seen order."""
        out: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
        for row in self.rows:
            out.setdefault(tuple(row.get(k) for k in GROUP_BY), []).append(row)
        return out

    def group_label(self, key: tuple[Any, ...], sep: str = "\n") -> str:
        """'planner' + sep + 'suite', then every other GROUP_BY field that varies between groups."""
        values = dict(zip(GROUP_BY, key))
        varying = [k for k in GROUP_BY[1:] if k != "suite" and len({g[GROUP_BY.index(k)] for g in self.groups()}) > 1]
        extra = []
        for k in varying:
            if k == "params":
                extra.append(_params_text(values[k]) or "defaults")
            elif k == "noise":
                extra.append(f"noise {values[k]:g} m" if values[k] is not None else "noise -")
            else:
                extra.append(str(values[k]))
        return sep.join([str(values["planner"]), ", ".join([str(values["suite"]), *extra])])


def load_store_rows(path: str | Path) -> list[dict[str, Any]]:
    """Every row of a sweep's results store (SQLite)."""
    from ..experiments.store import ResultsStore

    with ResultsStore.open_existing(path) as store:
        return list(store.rows())


def is_store_file(path: str | Path) -> bool:
    """True when `path` is an SQLite file (a results store)."""
    path = Path(path)
    if not path.is_file():
        return False
    with path.open("rb") as fh:
        return fh.read(len(SQLITE_MAGIC)) == SQLITE_MAGIC


BenchLike = BenchData | str | Path | Iterable[dict[str, Any]]
"""A bench folder, its results.csv, a sweep store (SQLite file), rows (dicts) or a BenchData."""


def load_bench(bench: BenchLike) -> BenchData:
    """A BenchData from a bench folder, a results.csv file, a sweep store, or rows in memory."""
    if isinstance(bench, BenchData):
        return bench
    if isinstance(bench, (str, Path)):
        path = Path(bench)
        if is_store_file(path):
            rows = load_store_rows(path)
            if not rows:
                raise InputError("store", f"{path} holds no trials")
            return BenchData(rows=rows, source=path, is_store=True)
        csv_path = path if path.is_file() else path / "results.csv"
        if not csv_path.is_file():
            raise InputError("bench_dir", f"{path} is neither an `armbug bench --out` folder (results.csv) "
                                          "nor a results store")
        meta: dict[str, Any] = {}
        summary = csv_path.parent / "summary.json"
        if summary.is_file():
            data = read_json_file(summary, "bench_dir", "a bench summary.json")
            meta = data.get("meta", {}) if isinstance(data, dict) else {}
        rows = read_results_csv(csv_path)
        if not rows:
            raise InputError("bench_dir", f"{csv_path} holds no trial rows")
        return BenchData(rows=rows, meta=meta, source=csv_path.parent)
    rows = [dict(r) for r in bench]
    if not rows:
        raise InputError("rows", "no trial rows")
    return BenchData(rows=rows, is_store="params" in rows[0])


def is_run_dir(path: str | Path) -> bool:
    """True when `path` holds `armbug run --out`'s files."""
    return all((Path(path) / name).is_file() for name in RUN_FILES)


def is_bench_dir(path: str | Path) -> bool:
    """True when `path` holds `armbug bench --out`'s results.csv."""
    return (Path(path) / "results.csv").is_file()
