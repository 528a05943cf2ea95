"""The run log: one row per ego per step, plus a thinned track of every other road user."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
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
    (
        "decel_vru",
        "deceleration needed to stop before the path of a VRU in conflict in time (predicted "
        "PET < 1.5 s), at most 9.81 (= unavoidable by braking) [m/s^2]",
    ),
)
"""Columns of `log.parquet`, with units."""

NONDETERMINISTIC_COLUMNS = ("solve_time",)
"""Columns that hold wall-clock measurements; everything else is a pure function of the inputs
(same scenario, seed and settings: bit-identical, in process or across planner processes, jobs
and Dask; `tests/test_determinism.py`). The one place that names them."""


TRAFFIC_COLUMNS = ("t", "id", "cls", "x", "y", "speed")
"""The traffic log's columns: one row per road user and recorded step."""


@dataclass
class Recorder:
    """Accumulates rows column-wise and turns them into DataFrames at the end."""

    _log: dict[str, list] = field(default_factory=lambda: {c: [] for c, _ in LOG_COLUMNS})
    _traffic: list[tuple] = field(default_factory=list)
    """Per recorded step: (t, ids, classes, x, y, speed), the snapshot's columns as they are."""

    def ego_row(self, **values) -> None:
        for c, _ in LOG_COLUMNS:
            self._log[c].append(values[c])

    def traffic(self, t: float, ids, classes, xs, ys, speeds) -> None:
        """The road users of one step, kept as the snapshot's columns (copied: a snapshot may
        reuse its buffers) and joined into one frame at the end."""
        self._traffic.append(
            (t, tuple(ids), tuple(classes), np.array(xs), np.array(ys), np.array(speeds))
        )

    def log_frame(self) -> pd.DataFrame:
        return pd.DataFrame(self._log)

    def traffic_frame(self) -> pd.DataFrame:
        steps = self._traffic
        if not steps:
            return pd.DataFrame({c: [] for c in TRAFFIC_COLUMNS})
        n = np.array([len(s[1]) for s in steps], dtype=np.int64)
        value = {c: c.value for c in {c for s in steps for c in set(s[2])}}

        def column(i: int) -> np.ndarray:
            return np.concatenate([s[i] for s in steps])

        return pd.DataFrame(
            {
                "t": np.repeat(np.array([s[0] for s in steps], dtype=float), n),
                "id": [vid for s in steps for vid in s[1]],
                "cls": [value[c] for s in steps for c in s[2]],
                "x": column(3),
                "y": column(4),
                "speed": column(5),
            }
        )
