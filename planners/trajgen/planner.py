"""`GeneratorPlanner`: any EXP2 trajectory generator as a `Planner`.

Each request: the guide (default: the request's reference window with its corridor bounds), the
follower state, the generator's 40 m path from it, and a constant-speed time parameterisation of
the path (dt 0.1 s, accel 0) covering at least the path's length and 1 s; past the path's end
the trajectory goes straight on. Heading and curvature are those of the path (second-order
finite differences along its arc length).

The follower's position and course are the ego's (course = yaw + slip angle of the reference
point), except while the ego tracks the previous trajectory closely: then they are that
trajectory's point abeam the ego and its heading there (trajectory stitching, as in
`lane-follow`; `TimingSettings.stitch_distance`, 0 disables it). Its lateral acceleration is
v^2 kappa with kappa from `TimingSettings.a_lat_source` (default: the reference curvature at
the ego). The first sample is therefore the ego's position or within `stitch_distance` (0.3 m)
of it.

Why stitch, and what re-planning at 10 Hz does to the methods. Measured in closed loop (the
kinematic plant and the seed's PIDs, 10 Hz re-planning, 40 m straight into the 22 m roundabout
at 8.3 m/s, starting 0.3 m off, 30 s; mean |distance to centreline| after 3 s):

- without stitching a new path hides the tracking error from the PID (its control point lies on
  the new path's first metre): `raw` oscillates out of the road (4.5 m; a kink at every
  re-plan); with stitching raw, splines and MPC keep to 0.03-0.25 m;
- the equidistant Beziers start with zero curvature (P0, P1, P2 collinear) and the car only ever
  drives the first 0.8 m of each path, so they leave the roundabout outwards with or without
  stitching (10-21 m); `bezier-opt` settles 1.3 m outside (its correction towards the guide lies
  far ahead). Holding each path for 1 s (`replan_period = 1.0`) brings bezier-eq-v to 0.47 m,
  bezier-eq-va to 0.97 m, bezier-opt to 0.24 m (bezier-eq-a: 1.6 m; eq. 3.5 gives d_s = d_fix on
  the straight, so it cuts into the roundabout).

Defaults: stitching on, a new path every request (`replan_period = 0`, the seed's "dynamic
trajectory generation").
"""

from __future__ import annotations

import dataclasses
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
    a_lat_source: Literal["reference", "previous", "steer"] = "reference"
    """Lateral acceleration of the follower, v^2 kappa, with kappa: the reference curvature at
    the ego; the previous trajectory's curvature where the ego is (the reference's on the first
    call; beware: the equidistant Bezier's is 0 at its start, so eq. 3.5 would feed back to
    d_s = d_fix); or the curvature the ego's steering angle drives (eq. 3.9)."""
    stitch_distance: float = 0.3
    """Re-plan from the previous trajectory while the ego is this close to it [m] (0: always
    from the ego)."""
    stitch_speed: float = 1.0
    """... and its speed this close to the planned one [m/s]."""
    replan_period: float = 0.0
    """Generate a new path only this often [s] while the ego tracks the current one (within
    `stitch_distance`); in between, answer with the current trajectory from the request time
    on. 0: a new path every request (the seed's dynamic generation)."""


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


def _on(xs, ys, values, px, py) -> tuple[float, float]:
    """(lateral offset [m], `values` interpolated) at the polyline point closest to (px, py)."""
    i, u, lateral = closest_on_polyline(xs, ys, px, py)
    j = min(i + 1, len(xs) - 1)
    return lateral, float(values[i] + u * (values[j] - values[i]))


class GeneratorPlanner(Planner):
    """A trajectory generator run at a constant speed set-point."""

    def __init__(
        self,
        generator: Generator,
        speed: float | None = None,
        guide_fn: Callable[[PlanRequest], Guide] | None = None,
        timing: TimingSettings | None = None,
    ) -> None:
        """:param speed: speed set-point [m/s]; None: the request's target speed.
        :param guide_fn: the guide of a request; None: its reference window."""
        self.generator = generator
        self.name = generator.name
        self.speed = speed
        self.guide_fn = guide_fn or reference_guide
        self.timing = timing or TimingSettings()
        self._previous: Trajectory | None = None
        self._generated_at = -math.inf

    def reset(self) -> None:
        self.generator.reset()
        self._previous = None
        self._generated_at = -math.inf

    def follower_state(self, request: PlanRequest) -> FollowerState:
        """The follower as the generator sees it (see the module docstring)."""
        ego = request.ego
        beta = (
            math.atan(ego.rear_to_cog * math.tan(ego.steer) / ego.wheelbase)
            if ego.wheelbase > 0
            else 0.0
        )
        pose = self._stitched(request) or (ego.x, ego.y, ego.heading + beta)
        return FollowerState(
            x=pose[0],
            y=pose[1],
            heading=pose[2],
            speed=ego.speed,
            a_lat=ego.speed**2 * self._curvature(request, beta),
        )

    def _curvature(self, request: PlanRequest, beta: float) -> float:
        """Path curvature of the follower [1/m] for its lateral acceleration."""
        ego, ref, prev = request.ego, request.reference, self._previous
        source = self.timing.a_lat_source
        if source == "steer":
            return math.cos(beta) * math.tan(ego.steer) / ego.wheelbase
        if source == "previous" and prev is not None and prev.t.size > 1:
            return _on(prev.x, prev.y, prev.curvature, ego.x, ego.y)[1]
        return _on(ref.x, ref.y, ref.curvature, ego.x, ego.y)[1]

    def _stitched(self, request: PlanRequest) -> tuple[float, float, float] | None:
        """(x, y, course) of the previous trajectory's point abeam the ego, if the ego tracks
        it closely."""
        cfg, ego, prev = self.timing, request.ego, self._previous
        if (
            cfg.stitch_distance <= 0.0
            or prev is None
            or prev.t.size < 2
            or not prev.t[0] <= request.t <= prev.t[-1]
        ):
            return None
        i, u, lateral = closest_on_polyline(prev.x, prev.y, ego.x, ego.y)
        if abs(lateral) > cfg.stitch_distance or not 0 < i + u < prev.t.size - 1:
            return None
        if abs(float(np.interp(request.t, prev.t, prev.speed)) - ego.speed) > cfg.stitch_speed:
            return None
        j = i + 1
        h0, h1 = prev.heading[i], prev.heading[j]
        return (
            float(prev.x[i] + u * (prev.x[j] - prev.x[i])),
            float(prev.y[i] + u * (prev.y[j] - prev.y[i])),
            float(h0 + u * math.remainder(h1 - h0, 2 * math.pi)),
        )

    def plan(self, request: PlanRequest) -> Trajectory:
        held = self._held(request)
        if held is not None:
            return held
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
        self._generated_at = request.t
        return traj

    def _held(self, request: PlanRequest) -> Trajectory | None:
        """The current trajectory from the request time on, if it is not yet due for renewal."""
        cfg, prev = self.timing, self._previous
        if cfg.replan_period <= 0.0 or prev is None:
            return None
        if (
            request.t - self._generated_at >= cfg.replan_period - 1e-9
            or request.t + 1.0 > prev.t[-1]
        ):
            return None
        if self._stitched(request) is None:
            return None
        t0 = time.perf_counter()
        out = prev.shifted(request.t)
        return dataclasses.replace(
            out, seq=request.seq, ego_id=request.ego_id, solve_time=time.perf_counter() - t0
        )

    def time_parameterise(
        self,
        path: np.ndarray,
        speed: float,
        request: PlanRequest,
        solve_time: float = 0.0,
        status: TrajectoryStatus = TrajectoryStatus.OK,
    ) -> Trajectory:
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
        beyond = np.maximum(sq - length, 0.0)  # straight on past the end
        x = x + beyond * math.cos(heading[-1])
        y = y + beyond * math.sin(heading[-1])
        k = np.where(beyond > 0.0, 0.0, k)
        return Trajectory(
            t=request.t + tau,
            x=x,
            y=y,
            heading=h,
            speed=np.full(n, speed),
            accel=np.zeros(n),
            curvature=k,
            planner_id=self.generator.name,
            solve_time=solve_time,
            status=status,
            ego_id=request.ego_id,
            seq=request.seq,
        )
