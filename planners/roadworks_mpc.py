"""`roadworks-mpc`: the kinematic MPC trajectory generator within dynamic lane boundaries (EXP4,
D4.2 section 4.3).

The request's reference window carries the corridor bounds b_left, b_right of the current map
version (`PlanRequest.map_version`; the co-simulator applies every map update to them, one bound
per reference sample: the boundaries are discretised consistently with the reference). Each
request, in order:

1. the dynamic lane: wherever the right (left) bound comes closer to the reference than
   `lane_half_width`, the lane's centre moves left (right) so that it keeps that distance,
   or to the corridor's middle where the corridor is narrower than a lane; the offset o(s) is
   smoothed into a drivable lane shift with the envelope o*(s) = max_j o_j (1 - smoothstep(
   |s - s_j| / L)) (and min for shifts to the right), L = max(`shift_time` v, `shift_min`):
   the lane starts to move L before the boundary needs it, with a lateral acceleration of
   about 6 o v^2 / L^2 at most;
   the needed shifts of samples that dropped out of the window behind are remembered for a
   ramp length (`DynamicLane`);
2. the guide: the reference moved by o*(s) along its normals, with the corridor bounds
   measured from it and shrunk by half the ego's width plus `safety` (the MPC constrains the
   reference point);
3. the kinematic MPC (`planners.trajgen.mpc`, eqs. 3.9 and 3.10, solver built once; the
   corridor bounds are per-solve constraint bounds, so new map versions cost nothing to take
   in) tracks the guide within those bounds over `length` metres;
4. the path is time-parameterised at the target speed (`GeneratorPlanner`).

With the closure in the map the ego leaves the closed lane before the bollards, passes them
within the updated boundary, and returns to its lane after them. Where the corridor ahead is
narrower than the ego plus the margins (the road closed), the bounds there are dropped
(keeping the MPC feasible; no lane shift is asked for there) and the path is driven with a speed profile that stops
`standoff` metres before it (at `stop_decel`, or what stopping in the distance left needs). With a map that does not know
the closure the corridor is the whole carriageway and the ego drives on in its lane: it does
not look at objects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdmap.geometry import smoothstep
from hdmap.polyline import project_on_polyline
from v2x.plan import PlanRequest, Trajectory

from .trajgen.base import Guide
from .trajgen.mpc import KinematicMpc, MpcSettings
from .trajgen.planner import GeneratorPlanner, TimingSettings


@dataclass(frozen=True)
class DynamicLaneSettings:
    """How the dynamic lane follows the map's boundaries."""

    lane_half_width: float = 1.75
    """Distance the lane's centre keeps from a boundary that cuts in [m]."""
    safety: float = 0.25
    """Clearance of the ego's sides to the corridor bounds, on top of half its width [m]."""
    shift_time: float = 4.0
    """A lane shift takes this long at the current speed ... [s]"""
    shift_min: float = 30.0
    """... but at least this distance [m]."""
    q: float = 1.0
    """MPC weight of the squared lateral error to the guide [1/m^2], per stage."""
    r: float = 10.0
    """MPC weight of the squared steering change [1/rad^2], per stage."""
    n_stages: int = 25
    """MPC stages over the path."""
    length: float = 50.0
    """Path length of each plan [m]."""
    stop_decel: float = 2.5
    """Deceleration of a stop before an impassable corridor [m/s^2] (more if needed) ..."""
    max_decel: float = 8.0
    """... up to this [m/s^2]."""
    standoff: float = 3.0
    """Gap between the front bumper and an impassable corridor at standstill [m]."""


def needed_offset(b_left: np.ndarray, b_right: np.ndarray, half: float) -> np.ndarray:
    """Lateral shift [m] of the lane centre each sample needs (before smoothing)."""
    need_left = np.maximum(half - b_right, 0.0)  # the right bound cuts in
    need_right = np.maximum(half - b_left, 0.0)  # the left bound cuts in
    o = need_left - need_right
    narrow = b_left + b_right < 2.0 * half
    return np.where(narrow, 0.5 * (b_left - b_right), o)


def lane_offset(s: np.ndarray, s_need: np.ndarray, o_need: np.ndarray, ramp: float) -> np.ndarray:
    """Smoothed lateral shift o*(s) [m] of the lane centre at `s` from the needed shifts o_need
    at s_need (step 1 of the module docstring)."""
    w = 1.0 - smoothstep(np.abs(s[:, None] - s_need[None, :]) / ramp)
    up = np.max(np.maximum(o_need, 0.0)[None, :] * w, axis=1, initial=0.0)
    down = np.min(np.minimum(o_need, 0.0)[None, :] * w, axis=1, initial=0.0)
    return up + down


class DynamicLane:
    """The dynamic lane of successive requests. The needed shifts of the reference samples
    that have dropped out of the window behind the ego are remembered for one ramp length (the
    window starts a few metres behind the ego; without them a lane shift back would start as
    soon as the last bollard is behind the window, not a ramp after it). Samples in the window
    always come from the current map version."""

    def __init__(self, settings: DynamicLaneSettings) -> None:
        self.settings = settings
        self._s = np.zeros(0)
        self._o = np.zeros(0)

    def reset(self) -> None:
        self._s, self._o = np.zeros(0), np.zeros(0)

    def guide(self, request: PlanRequest) -> Guide:
        """The guide of step 2: the reference shifted onto the dynamic lane, with its bounds."""
        cfg = self.settings
        ref, ego = request.reference, request.ego
        ramp = max(cfg.shift_time * max(ego.speed, request.target_speed), cfg.shift_min)
        need = needed_offset(ref.b_left, ref.b_right, cfg.lane_half_width)
        # an impassable corridor has no lane to move into: the plan stops before it
        impassable = ref.b_left + ref.b_right < ego.width + 2.0 * cfg.safety
        need = np.where(impassable, 0.0, need)
        keep = (self._s < ref.s[0] - 1e-9) & (self._s > ref.s[0] - ramp)
        s_all = np.concatenate((self._s[keep], ref.s))
        o_all = np.concatenate((self._o[keep], need))
        nz = o_all != 0.0
        self._s, self._o = s_all[nz], o_all[nz]
        o = lane_offset(ref.s, self._s, self._o, ramp)
        nx, ny = -np.sin(ref.heading), np.cos(ref.heading)
        shrink = 0.5 * ego.width + cfg.safety
        bl, br = ref.b_left - o - shrink, ref.b_right + o - shrink
        # where the ego cannot pass, the bounds are dropped (the plan stops before; see
        # RoadworksMpcPlanner.plan) so that the MPC stays feasible
        bl, br = np.where(impassable, np.inf, bl), np.where(impassable, np.inf, br)
        return Guide(ref.x + o * nx, ref.y + o * ny, bl, br)

    def blocked_at(self, request: PlanRequest) -> float | None:
        """Arc length [m] of the first reference sample ahead of the ego where the corridor is
        narrower than the ego plus the safety margins, or None."""
        ref, ego = request.reference, request.ego
        narrow = ref.b_left + ref.b_right < ego.width + 2.0 * self.settings.safety
        if not narrow.any():
            return None
        (s_ego,), _ = project_on_polyline(ref.x, ref.y, ref.s, [ego.x], [ego.y])
        ahead = np.flatnonzero(narrow & (ref.s > s_ego))
        return float(ref.s[ahead[0]]) if ahead.size else None


class RoadworksMpcPlanner(GeneratorPlanner):
    """Kinematic MPC on the dynamic lane of the current map version."""

    def __init__(self, settings: DynamicLaneSettings | None = None) -> None:
        cfg = settings or DynamicLaneSettings()
        mpc = KinematicMpc(
            "roadworks-mpc", MpcSettings(q=cfg.q, r=cfg.r, n_stages=int(cfg.n_stages))
        )
        self.lane = DynamicLane(cfg)
        super().__init__(mpc, guide_fn=self.lane.guide, timing=TimingSettings(length=cfg.length))
        self.lane_settings = cfg

    def reset(self) -> None:
        super().reset()
        self.lane.reset()

    def plan(self, request: PlanRequest) -> Trajectory:
        """The MPC's path at the target speed; if the corridor ahead is impassable, the same path
        with a speed profile that stops `standoff` metres before it."""
        traj = super().plan(request)
        s_block = self.lane.blocked_at(request)
        if s_block is None:
            return traj
        ref, ego, cfg = request.reference, request.ego, self.lane_settings
        (s_ego,), _ = project_on_polyline(ref.x, ref.y, ref.s, [ego.x], [ego.y])
        stop = max(s_block - float(s_ego) - ego.cog_to_front - cfg.standoff, 0.0)
        out = stopping_profile(traj, ego.speed, stop, cfg.stop_decel, cfg.max_decel)
        self._previous = out
        return out


def stopping_profile(
    traj: Trajectory,
    v0: float,
    stop: float,
    decel: float,
    max_decel: float,
    dt: float = 0.1,
    hold: float = 1.0,
) -> Trajectory:
    """`traj`'s path driven from speed v0 [m/s] with v(s) = min(v0, sqrt(2 b (stop - s))),
    b = decel or the deceleration that stopping within `stop` metres needs (at most
    `max_decel`) [m/s^2], sampled every dt [s] up to the path's end or the stop, then standing
    still for `hold` seconds."""
    x, y, h, k = traj.x, traj.y, traj.heading, traj.curvature
    seg = np.hypot(np.diff(x), np.diff(y))
    s_path = np.concatenate(([0.0], np.cumsum(seg)))
    v0 = max(float(v0), 0.0)
    b = min(max(decel, v0 * v0 / (2.0 * max(stop, 1e-3))), max_decel)
    ts, ss, vs = [0.0], [0.0], [v0]
    s, v = 0.0, v0
    while v > 1e-3 and len(ts) < 2000:
        a = -b if v * v >= 2.0 * b * max(stop - s, 0.0) - 1e-9 else 0.0
        v_next = max(v + a * dt, 0.0)
        s += 0.5 * (v + v_next) * dt
        v = v_next
        ts.append(ts[-1] + dt)
        ss.append(min(s, s_path[-1]))
        vs.append(v)
        if s >= s_path[-1]:  # the stop lies beyond this path: the next plans brake on
            break
    for _ in range(int(round(hold / dt)) + 1 if v <= 1e-3 else 0):
        ts.append(ts[-1] + dt)
        ss.append(ss[-1])
        vs.append(0.0)
    ss, vs, ts = np.array(ss), np.array(vs), np.array(ts)
    acc = np.concatenate((np.diff(vs) / dt, [0.0]))
    return Trajectory(
        t=traj.t[0] + ts,
        x=np.interp(ss, s_path, x),
        y=np.interp(ss, s_path, y),
        heading=np.interp(ss, s_path, h),
        speed=vs,
        accel=acc,
        curvature=np.interp(ss, s_path, k),
        planner_id=traj.planner_id,
        solve_time=traj.solve_time,
        status=traj.status,
        ego_id=traj.ego_id,
        seq=traj.seq,
    )
