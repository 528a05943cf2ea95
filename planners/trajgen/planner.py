"""`GeneratorPlanner`: any EXP2 trajectory generator as a `Planner`.

Each request: the guide (default: the request's reference window with its corridor bounds), the
follower state from the ego (course = yaw + slip angle of the reference point; lateral
acceleration from the reference curvature at the ego, or from the previous trajectory), the
generator's 40 m path, and a constant-speed time parameterisation of it (dt 0.1 s, accel 0)
covering at least the path's length and 1 s; past the path's end the trajectory goes straight
on. Heading and curvature are those of the path (finite differences along its arc length).
The path starts at the ego, so the first sample is the ego's position (no stitching: every
generator of the benchmark re-plans from the measured state, as the seed's did).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np

from hdmap.polyline import closest_on_polyline
from v2x.plan import PlanRequest, Trajectory, TrajectoryStatus

from ..base import Planner
from .base import TRAJECTORY_LENGTH, FollowerState, Generator, Guide


@dataclass(frozen=True)
class TimingSettings:
    """How a path becomes a trajectory."""

    dt: float = 0.1
    """Sample spacing [s]."""
    min_duration: float = 1.0
    """Shortest trajectory [s] (the co-simulator rejects shorter ones)."""
    max_samples: int = 1201
    """Longest trajectory in samples (at very low speed the path would take minutes)."""
    length: float = TRAJECTORY_LENGTH
    """Path length asked of the generator [m]."""
    a_lat_source: Literal["reference", "previous"] = "reference"
    """Lateral acceleration of the follower: v^2 times the reference curvature at the ego, or
    v^2 times the curvature of the previous trajectory where the ego is (the reference on the
    first call)."""


def reference_guide(request: PlanRequest) -> Guide:
    """The request's reference window with its corridor bounds."""
    ref = request.reference
    return Guide(ref.x, ref.y, ref.b_left, ref.b_right)


def distinct_points(path: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """`path` without points closer than `tol` [m] to their predecessor."""
    d = np.diff(path, axis=0)
    keep = np.concatenate(([True], np.hypot(d[:, 0], d[:, 1]) > tol))
    return path if keep.all() else path[keep]


def path_heading_curvature(path: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(arc length [m], heading [rad], curvature [1/m]) at each point of a path of distinct
    points, by second-order finite differences over arc length (`np.gradient`, non-uniform)."""
    d = np.diff(path, axis=0)
    s = np.concatenate(([0.0], np.cumsum(np.hypot(d[:, 0], d[:, 1]))))
    if s.size < 3:
        if s.size < 2:
            return s, np.zeros(1), np.zeros(1)
        h = math.atan2(d[0, 1], d[0, 0])
        return s, np.full(2, h), np.zeros(2)
    dx = np.gradient(path[:, 0], s, edge_order=2)
    dy = np.gradient(path[:, 1], s, edge_order=2)
    heading = np.unwrap(np.arctan2(dy, dx))
    return s, heading, np.gradient(heading, s, edge_order=2)


class GeneratorPlanner(Planner):
    """A trajectory generator run at a constant speed set-point."""

    def __init__(self, generator: Generator, speed: float | None = None,
                 guide_fn: Callable[[PlanRequest], Guide] | None = None,
                 timing: TimingSettings | None = None) -> None:
        """:param speed: speed set-point [m/s]; None: the request's target speed.
        :param guide_fn: the guide of a request; None: its reference window."""
        self.generator = generator
        self.name = generator.name
        self.speed = speed
        self.guide_fn = guide_fn or reference_guide
        self.timing = timing or TimingSettings()
        self._previous: Trajectory | None = None

    def reset(self) -> None:
        self.generator.reset()
        self._previous = None

    def follower_state(self, request: PlanRequest) -> FollowerState:
        """The ego as the generators see it: course and lateral acceleration."""
        ego, ref = request.ego, request.reference
        beta = math.atan(ego.rear_to_cog * math.tan(ego.steer) / ego.wheelbase) \
            if ego.wheelbase > 0 else 0.0
        kappa = None
        prev = self._previous
        if self.timing.a_lat_source == "previous" and prev is not None and prev.t.size > 1:
            i, u, _ = closest_on_polyline(prev.x, prev.y, ego.x, ego.y)
            j = min(i + 1, prev.t.size - 1)
            kappa = float(prev.curvature[i] + u * (prev.curvature[j] - prev.curvature[i]))
        if kappa is None:
            i, u, _ = closest_on_polyline(ref.x, ref.y, ego.x, ego.y)
            j = min(i + 1, ref.s.size - 1)
            kappa = float(ref.curvature[i] + u * (ref.curvature[j] - ref.curvature[i]))
        return FollowerState(x=ego.x, y=ego.y, heading=ego.heading + beta, speed=ego.speed,
                             a_lat=ego.speed ** 2 * kappa)

    def plan(self, request: PlanRequest) -> Trajectory:
        state = self.follower_state(request)
        guide = self.guide_fn(request)
        t0 = time.perf_counter()
        path = self.generator.generate(state, guide, self.timing.length)
        solve_time = time.perf_counter() - t0
        info = self.generator.last_info
        status = TrajectoryStatus.OK if info.status == "ok" else TrajectoryStatus.DEGRADED
        speed = request.target_speed if self.speed is None else self.speed
        traj = self.time_parameterise(path, speed, request, solve_time, status)
        self._previous = traj
        return traj

    def time_parameterise(self, path: np.ndarray, speed: float, request: PlanRequest,
                          solve_time: float = 0.0,
                          status: TrajectoryStatus = TrajectoryStatus.OK) -> Trajectory:
        """Constant `speed` [m/s] along `path` [m] from `request.t`, every `dt`."""
        cfg = self.timing
        speed = max(float(speed), 0.0)
        path = distinct_points(np.asarray(path, dtype=float))
        s, heading, kappa = path_heading_curvature(path)
        length = float(s[-1])
        steps = math.ceil(length / (speed * cfg.dt) - 1e-9) if speed > 0 else 0
        n = min(max(steps, math.ceil(cfg.min_duration / cfg.dt - 1e-9)) + 1, cfg.max_samples)
        tau = cfg.dt * np.arange(n)
        sq = speed * tau
        x = np.interp(sq, s, path[:, 0])
        y = np.interp(sq, s, path[:, 1])
        h = np.interp(sq, s, heading)
        k = np.interp(sq, s, kappa)
        beyond = np.maximum(sq - length, 0.0)                  # straight on past the end
        x = x + beyond * math.cos(heading[-1])
        y = y + beyond * math.sin(heading[-1])
        k = np.where(beyond > 0.0, 0.0, k)
        return Trajectory(t=request.t + tau, x=x, y=y, heading=h, speed=np.full(n, speed),
                          accel=np.zeros(n), curvature=k, planner_id=self.generator.name,
                          solve_time=solve_time, status=status, ego_id=request.ego_id,
                          seq=request.seq)
