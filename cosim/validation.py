"""Checks a trajectory must pass before the ego follows it, and the fallback when it does not."""

from __future__ import annotations

import math

import numpy as np

from hdmap.polyline import project_on_polyline
from v2x.plan import PlanRequest, Trajectory, TrajectoryStatus

MIN_DURATION = 1.0
"""A trajectory must cover at least this much time [s]."""
MAX_ABS_ACCEL = 9.8
"""Largest |acceleration| a trajectory may ask for [m/s^2]."""
MAX_START_OFFSET = 0.5
"""Largest distance of the first sample from the ego's position [m]."""
FALLBACK_DECEL = 2.4
"""Deceleration of the fallback stop [m/s^2]."""


def trajectory_problem(traj: Trajectory, request: PlanRequest) -> str | None:
    """Why `traj` must not be followed, or None if it may."""
    if traj.status is TrajectoryStatus.FAILED:
        return "planner reported failure"
    if traj.t.size < 2:
        return "fewer than 2 samples"
    for name in ("t", "x", "y", "heading", "speed", "accel", "curvature"):
        if not np.all(np.isfinite(getattr(traj, name))):
            return f"non-finite {name}"
    if np.any(np.diff(traj.t) <= 0.0):
        return "time not increasing"
    if traj.duration < MIN_DURATION - 1e-9:
        return f"shorter than {MIN_DURATION:g} s"
    if np.any(np.abs(traj.accel) > MAX_ABS_ACCEL):
        return f"acceleration beyond +-{MAX_ABS_ACCEL:g} m/s^2"
    x0 = float(np.interp(request.t, traj.t, traj.x))
    y0 = float(np.interp(request.t, traj.t, traj.y))
    if math.hypot(x0 - request.ego.x, y0 - request.ego.y) > MAX_START_OFFSET:
        return f"starts more than {MAX_START_OFFSET:g} m from the ego"
    return None


def braking_trajectory(
    request: PlanRequest, decel: float = FALLBACK_DECEL, dt: float = 0.1
) -> Trajectory:
    """Stop at `decel` along the reference path from the ego's position."""
    ref, ego = request.reference, request.ego
    v0 = max(ego.speed, 0.0)
    t_stop = v0 / decel
    n = max(int(math.ceil(max(t_stop, MIN_DURATION) / dt)) + 1, 11)
    tau = dt * np.arange(n)
    v = np.maximum(v0 - decel * tau, 0.0)
    dist = np.where(tau < t_stop, v0 * tau - 0.5 * decel * tau**2, 0.5 * v0 * t_stop)
    (s0,), (d0,) = project_on_polyline(ref.x, ref.y, ref.s, [ego.x], [ego.y])
    s = s0 + dist
    heading = np.interp(s, ref.s, ref.heading)
    x = np.interp(s, ref.s, ref.x) - d0 * np.sin(heading)
    y = np.interp(s, ref.s, ref.y) + d0 * np.cos(heading)
    a = np.where(v > 0.0, -decel, 0.0)
    return Trajectory(
        t=request.t + tau,
        x=x,
        y=y,
        heading=heading,
        speed=v,
        accel=a,
        curvature=np.interp(s, ref.s, ref.curvature),
        planner_id="fallback-stop",
        status=TrajectoryStatus.DEGRADED,
        ego_id=request.ego_id,
        seq=request.seq,
    )
