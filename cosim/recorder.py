"""The run log: one row per ego per step, plus a thinned track of every other road user."""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

LOG_COLUMNS = (
    ("t", "simulation time [s]"),
    ("ego", "ego id"),
    ("x", "reference-point x [m]"),
    ("y", "reference-point y [m]"),
    ("heading", "yaw [rad]"),
    ("speed", "[m/s]"),
    ("a_lon", "longitudinal acceleration [m/s^2]"),
    ("a_lat", "lateral acceleration [m/s^2]"),
    ("jerk", "longitudinal jerk [m/s^3]"),
    ("yaw_rate", "[rad/s]"),
    ("steer", "road-wheel angle [rad]"),
    ("beta", "sideslip angle of the reference point [rad]"),
    ("s", "arc length along the reference path [m]"),
    ("e_lat", "lateral error of the reference point to the reference path [m]"),
    ("e_ang", "heading error to the reference path [rad]"),
    ("e_lat_traj", "lateral error of the control point to the trajectory [m]"),
    ("e_ang_traj", "heading error to the trajectory [rad]"),
    ("v_ref", "speed set-point from the trajectory [m/s]"),
    ("d_nearest", "clearance to the nearest other road user or obstacle [m]"),
    ("nearest", "id of that road user or obstacle"),
    ("d_vru", "clearance to the nearest pedestrian or cyclist [m]"),
    ("sumo_offset", "distance between SUMO's ego front bumper and the plant's [m]"),
    ("planner", "planner id of the trajectory followed"),
    (
        "solve_time",
        "planner time of that trajectory: the whole plan() wall time, request received to "
        "trajectory returned [s] (not deterministic)",
    ),
    ("fallback", "the ego followed a fallback trajectory"),
    ("ttc", "time to collision at constant velocities along the headings, footprints [s]"),
    ("ttc_other", "id of the road user or obstacle that TTC is measured against"),
    ("thw", "time headway to the leader [s]"),
    ("drac", "relative deceleration to avoid the TTC conflict [m/s^2]"),
    ("decel_vru", "deceleration needed to stop before a VRU's path [m/s^2]"),
)
"""Columns of `log.parquet`, with units."""

NONDETERMINISTIC_COLUMNS = ("solve_time",)
"""Columns that hold wall-clock measurements; everything else is a pure function of the inputs
(same scenario, seed and settings: bit-identical, in process or across planner processes, jobs
and Dask; `tests/test_determinism.py`). The one place that names them."""


@dataclass
class Recorder:
    """Accumulates rows column-wise and turns them into DataFrames at the end."""

    _log: dict[str, list] = field(default_factory=lambda: {c: [] for c, _ in LOG_COLUMNS})
    _traffic: dict[str, list] = field(
        default_factory=lambda: {c: [] for c in ("t", "id", "cls", "x", "y", "speed")}
    )

    def ego_row(self, **values) -> None:
        for c, _ in LOG_COLUMNS:
            self._log[c].append(values[c])

    def traffic(self, t: float, ids, classes, xs, ys, speeds) -> None:
        n = len(ids)
        self._traffic["t"].extend([t] * n)
        self._traffic["id"].extend(ids)
        self._traffic["cls"].extend(c.value for c in classes)
        self._traffic["x"].extend(xs.tolist())
        self._traffic["y"].extend(ys.tolist())
        self._traffic["speed"].extend(speeds.tolist())

    def log_frame(self) -> pd.DataFrame:
        return pd.DataFrame(self._log)

    def traffic_frame(self) -> pd.DataFrame:
        return pd.DataFrame(self._traffic)
