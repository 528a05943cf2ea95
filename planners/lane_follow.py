"""`lane-follow`: the built-in baseline planner every scenario runs with.

It follows the request's reference path at the target speed and

- slows for curvature ahead (lateral acceleration at most `a_lat_comfort`), and to the lane's
  speed limit;
- follows the nearest road user (or static obstacle) that is, or within the prediction horizon
  will be, inside the ego's lane band ahead, with the Intelligent Driver Model (Treiber et al.
  2000). Predictions are constant-velocity; an object that crosses the band (a pedestrian on a
  crossing, a car entering a roundabout) counts from where it enters, with its speed along the
  path, if the ego would arrive there while the object is still inside.

Re-planning starts from the previous trajectory's state at the request time while the ego tracks
it closely (trajectory stitching): re-anchoring every 0.1 s at the measured state would swallow
the tracking error and leave the PID controllers nothing to correct. When the ego is off by more
than `stitch_distance`, the trajectory starts at the ego's actual state and blends back onto the
reference with a smoothstep over `max(rejoin_time * v, rejoin_min)` metres. Either way the first
sample lies within 0.3 m of the ego.
No optimisation, no swerving: it brakes for what blocks its lane, and that is all it does.
"""

from __future__ import annotations

import bisect
import math
import time
from dataclasses import dataclass

import numpy as np

from hdmap.geometry import smoothstep
from hdmap.npfast import clip, diff, interp, max_reduce, min_reduce
from hdmap.polyline import Segments, closest_on_polyline, project_on_polyline
from v2x.plan import PlanRequest, Trajectory, TrajectoryStatus

from .base import Planner


@dataclass(frozen=True)
class LaneFollowSettings:
    horizon: float = 6.0
    """Trajectory length in time [s]."""
    dt: float = 0.1
    """Sample spacing [s]."""
    a_lat_comfort: float = 2.0
    """Lateral acceleration the speed profile keeps to in curves [m/s^2]."""
    curve_preview: float = 2.5
    """Curvature is looked at over the next `curve_preview * v + 5` metres [s]."""
    idm_accel: float = 1.5
    """IDM maximum acceleration a [m/s^2]."""
    idm_decel: float = 2.5
    """IDM comfortable deceleration b [m/s^2]."""
    max_decel: float = 7.0
    """Hardest braking the profile asks for [m/s^2]."""
    idm_time_gap: float = 1.2
    """IDM desired time gap T [s]."""
    min_gap: float = 2.0
    """IDM standstill gap s0 [m]."""
    lateral_margin: float = 0.3
    """Extra lateral clearance when deciding whether an object is in the ego's band [m]."""
    prediction_horizon: float = 4.0
    """How far ahead objects are predicted [s]."""
    rejoin_time: float = 1.5
    """Time to blend back onto the reference [s]."""
    rejoin_min: float = 4.0
    """Shortest blend distance [m]."""
    stitch_distance: float = 0.3
    """Re-plan from the previous trajectory while the ego is this close to it [m] ..."""
    stitch_speed: float = 1.0
    """... and its speed this close to the planned one [m/s]."""


def _interp1(x: float, xs: list[float], ys: list[float]) -> float:
    """np.interp for one float on Python lists (a numpy call costs more than the arithmetic)."""
    i = bisect.bisect_right(xs, x)
    if i <= 0:
        return ys[0]
    if i >= len(xs):
        return ys[-1]
    x0, x1 = xs[i - 1], xs[i]
    w = (x - x0) / (x1 - x0) if x1 > x0 else 0.0
    return ys[i - 1] + w * (ys[i] - ys[i - 1])


class ReferenceProjector:
    """`hdmap.polyline.project_on_polyline` onto one reference window with its per-segment
    terms computed once (`hdmap.polyline.Segments`: the same numbers, bit for bit). `of(ref)`
    keeps the last window's projector, so that the planners of one cycle (the MPCC and its
    given trajectory) share it; single points are memoised (the MPCC and lane-follow both
    project the ego)."""

    _last: ReferenceProjector | None = None

    def __init__(self, ref) -> None:
        self.ref = ref
        self._segments = Segments(ref.x, ref.y, ref.s)
        self._points: dict[tuple[float, float], tuple[float, float]] = {}

    @classmethod
    def of(cls, ref) -> ReferenceProjector:
        last = cls._last
        if last is None or last.ref is not ref:
            last = cls(ref)
            cls._last = last
        return last

    def project(self, px, py) -> tuple[np.ndarray, np.ndarray]:
        """(s [m], signed lateral offset d [m], positive left), one per point."""
        return self._segments.project(px, py)

    def point(self, x: float, y: float) -> tuple[float, float]:
        """(s, d) of one point as Python floats (memoised per window)."""
        key = (float(x), float(y))
        got = self._points.get(key)
        if got is None:
            got = self._points[key] = self._segments.point(*key)
        return got


def _median(a: np.ndarray) -> float:
    """float(np.median(a)) of a finite 1-D array, without numpy's per-call overhead."""
    if a.size == 0 or not np.isfinite(a).all():
        return float(np.median(a))
    v = sorted(a.tolist())
    n = len(v)
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2.0


class LaneFollowPlanner(Planner):
    """Reference-path follower with curve speed and IDM car following."""

    name = "lane-follow"

    def __init__(self, settings: LaneFollowSettings | None = None, legacy: bool = False) -> None:
        self.settings = settings or LaneFollowSettings()
        self.legacy = legacy
        """True: the implementation before issue #22's overhead work (numpy scalars in the
        speed loop, a numpy op per preview shift, every projection from scratch); the same
        trajectories bit for bit (tests/test_mpcc_speed.py), kept for bench_mpcc's before and
        after."""
        self._previous: Trajectory | None = None

    def plan(self, request: PlanRequest) -> Trajectory:
        t0 = time.perf_counter()
        cfg = self.settings
        ref = request.reference
        x0, y0, v0 = self._start(request)
        if self.legacy:
            (s_ego,), (d_ego,) = project_on_polyline(ref.x, ref.y, ref.s, [x0], [y0])
            s_ego, d_ego = float(s_ego), float(d_ego)
            leaders = self._leaders(request, s_ego)
            s, v, a = self._speed_profile_legacy(request, s_ego, v0, leaders)
        else:
            proj = ReferenceProjector.of(ref)
            s_ego, d_ego = proj.point(x0, y0)
            leaders = self._leaders(request, s_ego, proj.project)
            s, v, a = self._speed_profile(request, s_ego, v0, leaders)
        n = s.size
        ts = request.t + cfg.dt * np.arange(n)
        # Past the window's end (the route's end) the path goes on straight.
        beyond = np.maximum(s - ref.s[-1], 0.0)
        heading_ref = interp(s, ref.s, ref.heading)
        x_ref = interp(s, ref.s, ref.x) + beyond * np.cos(heading_ref)
        y_ref = interp(s, ref.s, ref.y) + beyond * np.sin(heading_ref)
        kappa = np.where(beyond > 0.0, 0.0, interp(s, ref.s, ref.curvature))
        blend = max(cfg.rejoin_time * v[0], cfg.rejoin_min)
        u = clip((s - s_ego) / blend, 0.0, 1.0)
        d = d_ego * (1.0 - smoothstep(u))
        dd_ds = -d_ego * 6.0 * u * (1.0 - u) / blend
        nx, ny = -np.sin(heading_ref), np.cos(heading_ref)
        x = x_ref + d * nx
        y = y_ref + d * ny
        heading = heading_ref + np.arctan(dd_ds)
        # curvature of the blended path: the reference's plus the offset's second derivative
        kappa = kappa + (-d_ego * 6.0 * (1.0 - 2.0 * u) / blend**2) * ((u > 0.0) & (u < 1.0))
        traj = Trajectory(
            t=ts,
            x=x,
            y=y,
            heading=heading,
            speed=v,
            accel=a,
            curvature=kappa,
            planner_id=self.name,
            solve_time=time.perf_counter() - t0,
            status=TrajectoryStatus.OK,
            ego_id=request.ego_id,
            seq=request.seq,
        )
        self._previous = traj
        return traj

    def reset(self) -> None:
        self._previous = None

    def _speed_profile_legacy(self, request, s_ego: float, v0: float, leaders):
        """(s, v, a) over the horizon: IDM and the desired speed (the loop before #22)."""
        cfg, ref = self.settings, request.reference
        n = int(round(cfg.horizon / cfg.dt)) + 1
        s = np.empty(n)
        v = np.empty(n)
        a = np.empty(n)
        s[0], v[0] = s_ego, max(v0, 0.0)
        v_des = self._v_desired_profile_legacy(request)
        ws = ref.s.tolist()
        for k in range(n):
            a[k] = self._accel(_interp1(s[k], ws, v_des), s[k], v[k], k * cfg.dt, leaders)
            if k + 1 < n:
                v_next = max(v[k] + a[k] * cfg.dt, 0.0)
                s[k + 1] = s[k] + 0.5 * (v[k] + v_next) * cfg.dt
                v[k + 1] = v_next
        return s, v, a

    def _speed_profile(self, request, s_ego: float, v0: float, leaders):
        """`_speed_profile_legacy` in Python floats (the same IEEE operations in the same
        order, lane-follow's `_accel` inlined): a numpy scalar costs more than its
        arithmetic."""
        cfg, ref = self.settings, request.reference
        n = int(round(cfg.horizon / cfg.dt)) + 1
        dt = cfg.dt
        v_des = self._v_desired_profile(request)
        ws = ref.s.tolist()
        a_max, b, s0, T, d_max = (
            cfg.idm_accel,
            cfg.idm_decel,
            cfg.min_gap,
            cfg.idm_time_gap,
            cfg.max_decel,
        )
        root = 2.0 * math.sqrt(a_max * b)
        sk, vk = s_ego, max(v0, 0.0)
        s_out, v_out, a_out = [sk], [vk], []
        # a subclass's own `_accel` (the platoon follower's) is called; lane-follow's is inlined
        own = type(self)._accel is not LaneFollowPlanner._accel
        for k in range(n):
            v0k = _interp1(sk, ws, v_des)
            tau = k * dt
            if own:
                acc = self._accel(v0k, sk, vk, tau, leaders)
            else:
                acc = a_max * (1.0 - (vk / v0k) ** 4)
                for s_lead, v_lead in leaders:
                    gap = s_lead + v_lead * tau - sk
                    if gap <= 0.1:
                        acc = -d_max
                        break
                    star = s0 + max(vk * T + vk * (vk - v_lead) / root, 0.0)
                    acc = min(acc, a_max * (1.0 - (vk / v0k) ** 4 - (star / gap) ** 2))
                else:
                    acc = max(acc, -d_max)
            a_out.append(acc)
            if k + 1 < n:
                v_next = max(vk + acc * dt, 0.0)
                sk = sk + 0.5 * (vk + v_next) * dt
                vk = v_next
                s_out.append(sk)
                v_out.append(vk)
        return np.array(s_out), np.array(v_out), np.array(a_out)

    def _start(self, request: PlanRequest) -> tuple[float, float, float]:
        """Where the new trajectory starts: on the previous one at the request time if the ego
        is still within `stitch_distance` and `stitch_speed` of it (so that re-planning does not
        swallow the tracking error the controller is correcting), else at the ego."""
        cfg, ego, prev = self.settings, request.ego, self._previous
        if (
            prev is not None
            and prev.t[0] <= request.t <= prev.t[-1]
            and (max_reduce(prev.x) - min_reduce(prev.x))
            + (max_reduce(prev.y) - min_reduce(prev.y))
            > 0.5
        ):
            # spatially: the point of the previous path abeam the ego (a speed-tracking
            # controller lags or leads in time; only the lateral deviation matters here)
            i, u, lateral = closest_on_polyline(prev.x, prev.y, ego.x, ego.y)
            pv = float(interp(request.t, prev.t, prev.speed))
            if (
                abs(lateral) <= cfg.stitch_distance
                and abs(pv - ego.speed) <= cfg.stitch_speed
                and 0 < i + u < prev.x.size - 1
            ):
                j = min(i + 1, prev.x.size - 1)
                return (
                    float(prev.x[i] + u * (prev.x[j] - prev.x[i])),
                    float(prev.y[i] + u * (prev.y[j] - prev.y[i])),
                    pv,
                )
        return ego.x, ego.y, ego.speed

    # -- speed profile ------------------------------------------------------------------------
    def _v_desired_profile_legacy(self, request: PlanRequest) -> list[float]:
        """`_v_desired_profile` as before #22: one numpy op per preview shift."""
        cfg, ref = self.settings, request.reference
        look = cfg.curve_preview * request.target_speed + 5.0
        ds = float(np.median(np.diff(ref.s))) if ref.s.size > 1 else 1.0
        k_abs = np.abs(ref.curvature)
        k_ahead = k_abs.copy()
        for shift in range(1, max(int(math.ceil(look / max(ds, 1e-3))), 1) + 1):
            if shift >= k_abs.size:
                break
            np.maximum(k_ahead[:-shift], k_abs[shift:], out=k_ahead[:-shift])
        return self._v_from_curvature(request, k_ahead)

    def _v_desired_profile(self, request: PlanRequest) -> list[float]:
        """Desired speed at each reference sample [m/s]: target, speed limit, and the curve
        speed sqrt(a_lat_comfort / max|kappa|) over the preview ahead of the sample."""
        cfg, ref = self.settings, request.reference
        look = cfg.curve_preview * request.target_speed + 5.0
        ds = _median(diff(ref.s)) if ref.s.size > 1 else 1.0
        k_abs = np.abs(ref.curvature)
        # the largest |kappa| over samples i .. i + shifts (clipped at the window's end), as one
        # sliding-window maximum; |kappa| >= 0, so the zero padding changes no maximum
        shifts = min(max(int(math.ceil(look / max(ds, 1e-3))), 1), k_abs.size - 1)
        # (maxima of power-of-two windows, doubled, then two overlapping ones per sample)
        n, span = k_abs.size, shifts + 1
        m, p = np.concatenate([k_abs, np.zeros(shifts)]), 1
        while 2 * p <= span:
            m = np.maximum(m[:-p], m[p:])  # m[i] = max(padded[i : i + 2p])
            p *= 2
        k_ahead = np.maximum(m[:n], m[span - p : span - p + n])
        return self._v_from_curvature(request, k_ahead)

    def _v_from_curvature(self, request: PlanRequest, k_ahead: np.ndarray) -> list[float]:
        cfg, ref = self.settings, request.reference
        # (the divisor is at least 1e-12: no division by zero to silence)
        v_curve = np.where(
            k_ahead > 1e-6, np.sqrt(cfg.a_lat_comfort / np.maximum(k_ahead, 1e-12)), np.inf
        )
        v = np.minimum(np.minimum(v_curve, ref.speed_limit), request.target_speed)
        return np.maximum(v, 0.5).tolist()

    def _accel(self, v0: float, s: float, v: float, tau: float, leaders) -> float:
        """IDM acceleration at (s [m], v [m/s]) with desired speed v0, `tau` [s] into the plan."""
        cfg = self.settings
        acc = cfg.idm_accel * (1.0 - (v / v0) ** 4)
        root = 2.0 * math.sqrt(cfg.idm_accel * cfg.idm_decel)
        for s_lead, v_lead in leaders:
            gap = s_lead + v_lead * tau - s
            if gap <= 0.1:
                return -cfg.max_decel
            star = cfg.min_gap + max(v * cfg.idm_time_gap + v * (v - v_lead) / root, 0.0)
            acc = min(acc, cfg.idm_accel * (1.0 - (v / v0) ** 4 - (star / gap) ** 2))
        return max(acc, -cfg.max_decel)

    def _leaders(
        self, request: PlanRequest, s_ego: float, project=None
    ) -> list[tuple[float, float]]:
        """(s of the obstacle's rear along the path [m], its speed along the path [m/s]).
        `project`: (px, py) -> (s, d) on the request's reference (default
        `project_on_polyline`)."""
        cfg, ref, ego = self.settings, request.reference, request.ego
        if not request.objects:
            return []
        taus = np.arange(0.0, cfg.prediction_horizon + 1e-9, 0.25)
        objs = request.objects
        ox = np.array([o.x for o in objs])
        oy = np.array([o.y for o in objs])
        oh = np.array([o.heading for o in objs])
        ov = np.array([o.speed for o in objs])
        half_len = np.array([0.5 * o.length for o in objs])
        half_w = np.array([0.5 * o.width for o in objs])
        px = ox[:, None] + ov[:, None] * np.cos(oh)[:, None] * taus[None, :]
        py = oy[:, None] + ov[:, None] * np.sin(oh)[:, None] * taus[None, :]
        if project is None:
            sp, dp = project_on_polyline(ref.x, ref.y, ref.s, px.ravel(), py.ravel())
        else:
            sp, dp = project(px.ravel(), py.ravel())
        sp = sp.reshape(px.shape)
        dp = dp.reshape(px.shape)
        # Off the window's ends a projection clamps to the end vertex: not in the band.
        inside_window = (sp > ref.s[0] + 1e-6) & (sp < ref.s[-1] - 1e-6)
        band = 0.5 * ego.width + half_w[:, None] + cfg.lateral_margin
        in_band = (np.abs(dp) < band) & inside_window
        conflict = in_band & (sp > s_ego)
        ch, sh = math.cos(ego.heading), math.sin(ego.heading)
        behind_same_way = ((ox - ego.x) * ch + (oy - ego.y) * sh < 0.0) & (
            np.cos(oh - ego.heading) > 0.5
        )
        v_arr = max(ego.speed, 1.0)
        out = []
        for j in range(len(objs)):
            ks = np.flatnonzero(conflict[j])
            if ks.size == 0:
                continue
            k = ks[0]
            if k > 0 and behind_same_way[j]:
                continue  # behind the ego and going its way: a follower or an overtaker
            # Gaps are from the ego's front bumper to the object's rear.
            s_in = float(sp[j, k]) - float(half_len[j]) - ego.cog_to_front
            psi_path = float(interp(sp[j, k], ref.s, ref.heading))
            v_along = max(0.0, float(ov[j] * math.cos(oh[j] - psi_path)))
            if k > 0:
                t_in, t_out = taus[k], taus[ks[-1]]
                t_arrive = max(s_in - s_ego, 0.0) / v_arr
                still_in = ks[-1] == taus.size - 1 or t_out + 1.0 > t_arrive
                if t_in > t_arrive + 1.5 or not still_in:
                    continue
                # it enters later: at tau = 0 its rear is where it will be minus what it covers
                s_in -= v_along * t_in
            out.append((s_in, v_along))
        return out
