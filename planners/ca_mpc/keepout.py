"""Keeping a clearance margin to pedestrians and cyclists (issue 21): the car neither moves nor
pulls away while a VRU (from the V2X deliveries, as every obstacle) is, or is predicted to be,
within `margin` of the footprint the car sweeps over the next seconds.

Space-time check. The car's footprint (the length x width rectangle) is placed at the stages of
a motion over the next `sweep_time` seconds: the plan the solver returned, or the pull-away
(`pull_away`: from the current speed and acceleration to the reference velocity at the
acceleration and jerk limits) for a car that stands or creeps. Each VRU's predicted mean at the
same stage is a capsule along its velocity (a walker is nearly a disc, a cyclist a bar along its
heading). A VRU whose clearance to the footprint at some stage is below `margin` is a conflict.
Because the footprint at stage 0 is where the car is now, a walker who has just passed the
car's path counts until it has cleared the footprint's corners by the margin. VRUs behind the
rear bumper do not count (a cyclist that caught up behind a waiting car: keeping that distance
is the follower's job).

The clearance is measured on the predictions' means; the chance constraints keep the
uncertainty in the solver's problem (`chance`).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import shapely
from shapely.geometry import Polygon

from hdmap.polyline import project_on_polyline
from v2x.plan import ObjectClass, PlanRequest

from ..vehicle.footprint import cog_to_centre
from .chance import erfinv_factor
from .predict import Prediction
from .spline import interp

VRU_CLASSES = (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST)

LEGACY = False
"""`pull_away` and `conflicts` as before issue 22's second round outside the solver (the
recurrence on numpy scalars, the clearances a VRU at a time): the benchmark's baseline, the
same numbers."""


def pull_away(
    v0: float, a0: float, v_cap: np.ndarray | float, n: int, dt: float, a_max: float, jerk: float
) -> tuple[np.ndarray, np.ndarray]:
    """(speeds, distances) at the stages 0..n of the quickest comfortable pull-away: the
    acceleration rises from a0 at `jerk` to `a_max` and eases off at `jerk` so that the speed
    reaches `v_cap` (a number, or per stage) without overshoot [m/s], [m]."""
    cap = np.broadcast_to(np.asarray(v_cap, dtype=float), (n + 1,))
    if not LEGACY:
        return _pull_away_floats(v0, a0, cap, n, dt, a_max, jerk)
    v = np.empty(n + 1)
    dist = np.zeros(n + 1)
    v[0], a = max(v0, 0.0), min(a0, a_max)
    for k in range(n):
        room = max(float(cap[k + 1]) - v[k], 0.0)
        a_next = min(a + jerk * dt, a_max, math.sqrt(2.0 * jerk * room))
        # constant jerk over the step (as the planner's model integrates it): the speed gains
        # the mean of the two accelerations
        v[k + 1] = min(max(v[k] + 0.5 * (a + a_next) * dt, 0.0), max(float(cap[k + 1]), v[k]))
        a = a_next
        dist[k + 1] = dist[k] + 0.5 * (v[k] + v[k + 1]) * dt
    return v, dist


def _pull_away_floats(v0, a0, cap: np.ndarray, n: int, dt: float, a_max: float, jerk: float):
    """`pull_away`'s recurrence on Python floats (the same operations in the same order on
    the same doubles as on numpy's scalars: the same numbers, a fifth of the time)."""
    caps = cap[1:].tolist()
    vk, a = float(max(v0, 0.0)), float(min(a0, a_max))
    jd, tj, a_max = jerk * dt, 2.0 * jerk, float(a_max)
    v, dist = [vk], [0.0]
    dk = 0.0
    for ck in caps:
        room = max(ck - vk, 0.0)
        a_next = min(a + jd, a_max, math.sqrt(tj * room))
        nxt = min(max(vk + 0.5 * (a + a_next) * dt, 0.0), max(ck, vk))
        a = a_next
        dk = dk + 0.5 * (vk + nxt) * dt
        vk = nxt
        v.append(vk)
        dist.append(dk)
    return np.array(v), np.array(dist)


def _capsule(pr: Prediction) -> tuple[float, float, float, float]:
    """(unit x, unit y, half length, radius) of a VRU's capsule along its velocity [m]."""
    return _track_capsule(pr.track)


def _track_capsule(tr) -> tuple[float, float, float, float]:
    """`_capsule` of a prediction of the track `tr`."""
    speed = math.hypot(tr.vx, tr.vy)
    length, width = max(tr.length, 0.3), max(tr.width, 0.3)
    if speed < 0.2 or length <= width:
        return 1.0, 0.0, 0.0, 0.5 * math.hypot(length, width)
    return tr.vx / speed, tr.vy / speed, 0.5 * (length - width), 0.5 * width


@dataclasses.dataclass(frozen=True)
class Stale:
    """How the keep-out counts a VRU whose last report is old (`vru_stale_speed`): from
    `after` seconds of age on, it may have stopped anywhere between where it was reported and
    its constant-velocity prediction, and be up to `speed` (age - after) [m], at most `cap`,
    off that path in any direction (a walker who turned onto the pavement, or stopped)."""

    after: float
    speed: float
    cap: float
    strict: bool = False
    """The reachable-set guard (`vru_reach_speed`): a VRU counts as behind the car only when
    its whole set (its reported position and its prediction now, widened by the reach) lies
    behind the rear bumper by more than the margin (`conflicts`); otherwise by its mean."""

    def reach(self, age: float) -> float:
        """The extra radius [m] at a report age [s]."""
        return min(self.speed * max(age - self.after, 0.0), self.cap)

    def stale(self, age: float) -> bool:
        return self.speed > 0.0 and age > self.after


STALE_SAMPLES = 6
"""Points along the path from a stale report to its prediction (`Stale`)."""


def clearances(
    request: PlanRequest,
    xs: np.ndarray,
    ys: np.ndarray,
    hs: np.ndarray,
    pr: Prediction,
    stale: Stale | None = None,
) -> np.ndarray:
    """Clearance [m] of the VRU `pr` (its predicted means) to the car's footprint with its
    reference point at (xs, ys) and heading hs at the stages 0..len(xs)-1; with `stale` and
    an old report, of the set `Stale` describes."""
    ego = request.ego
    centre = cog_to_centre(ego.cog_to_front, ego.length)
    k = len(xs)
    ux, uy, half, radius = _capsule(pr)
    # the capsule's axis sampled at 5 points (its ends and between): point-to-rectangle each
    f = np.linspace(-half, half, 5) if half > 0.0 else np.zeros(1)
    mx, my = pr.mu[:k, 0:1], pr.mu[:k, 1:2]
    tr = pr.track
    age = float(request.t) - tr.t
    if stale is not None and stale.stale(age):
        # from the reported position (stopped there) to the prediction (walked on)
        g = np.linspace(0.0, 1.0, STALE_SAMPLES)[None, :]
        mx = (tr.x + g * (mx - tr.x))[:, :, None]
        my = (tr.y + g * (my - tr.y))[:, :, None]
        radius += stale.reach(age)
        px = (mx + f[None, None, :] * ux).reshape(k, -1)
        py = (my + f[None, None, :] * uy).reshape(k, -1)
    else:
        px = mx + f[None, :] * ux
        py = my + f[None, :] * uy
    c, s = np.cos(hs)[:, None], np.sin(hs)[:, None]
    cx = xs[:, None] + centre * c
    cy = ys[:, None] + centre * s
    lon = (px - cx) * c + (py - cy) * s
    lat = -(px - cx) * s + (py - cy) * c
    dx = np.maximum(np.abs(lon) - 0.5 * ego.length, 0.0)
    dy = np.maximum(np.abs(lat) - 0.5 * ego.width, 0.0)
    return np.min(np.hypot(dx, dy), axis=1) - radius


def behind(
    request: PlanRequest, pr: Prediction, by: float = 0.0, set_of: Stale | None = None
) -> bool:
    """The VRU is behind the car's rear bumper now (by more than `by` [m]); with `set_of`
    (`Stale.strict`), its whole age-inflated set: its reported position and its prediction
    now, each by more than `by` plus the reach at the report's age and the VRU's half
    diagonal."""
    ego = request.ego
    rear = ego.cog_to_front - ego.length
    c, s = math.cos(ego.heading), math.sin(ego.heading)
    lon = (pr.mu[0, 0] - ego.x) * c + (pr.mu[0, 1] - ego.y) * s
    if set_of is None:
        return lon < rear - by
    tr = pr.track
    reach = set_of.reach(float(request.t) - tr.t) if set_of.stale(float(request.t) - tr.t) else 0.0
    lon_reported = (tr.x - ego.x) * c + (tr.y - ego.y) * s
    return max(lon, lon_reported) + reach + tr.radius < rear - by


def ahead(request: PlanRequest, pr: Prediction) -> bool:
    """The VRU (its predicted mean now) is ahead of the car's front bumper: in front of it, not
    beside it (`zebra_commit`: a car clearing a crossing holds only for those)."""
    ego = request.ego
    lon = (pr.mu[0, 0] - ego.x) * math.cos(ego.heading) + (pr.mu[0, 1] - ego.y) * math.sin(
        ego.heading
    )
    return lon > ego.cog_to_front


def conflicts(
    request: PlanRequest,
    predictions,
    xs: np.ndarray,
    ys: np.ndarray,
    hs: np.ndarray,
    margin: float,
    moving: np.ndarray | None = None,
    stale: Stale | None = None,
) -> tuple:
    """Keys of the VRUs closer than `margin` to the footprint at some stage of the motion
    (xs, ys, hs); with `moving` (bool per stage), only at the stages where the car moves; with
    `stale`, a VRU of an old report by the set `Stale` describes (with `Stale.strict`, a VRU
    behind the rear bumper counts unless its whole set is behind it by more than `margin`)."""
    out = []
    strict = stale if stale is not None and stale.strict else None
    if not LEGACY:
        return _conflicts_batched(request, predictions, xs, ys, hs, margin, moving, stale)
    for pr in predictions:
        if pr.track.cls not in VRU_CLASSES:
            continue
        if behind(request, pr, margin if strict else 0.0, strict):
            continue
        gap = clearances(request, xs, ys, hs, pr, stale)
        hit = gap < margin
        if moving is not None:
            hit &= moving
        if np.any(hit):
            out.append(pr.track.key)
    return tuple(sorted(out))


_AXIS_POINTS = 5
"""Points a capsule's axis is sampled at (`clearances`)."""


@functools.lru_cache(maxsize=256)
def _axis(half: float) -> np.ndarray:
    """`clearances`' points along a capsule's axis, padded to `_AXIS_POINTS` (a disc's one
    point repeated: the same minimum); made once per half length (read-only)."""
    f = np.linspace(-half, half, _AXIS_POINTS) if half > 0.0 else np.zeros(_AXIS_POINTS)
    f.flags.writeable = False
    return f


NEAR_SLACK = 1.0e-3
"""`_near` drops a VRU only when a lower bound of its clearance exceeds the margin by this much
[m] (rounding moves the clearances by some 1e-13 m: the same keys)."""


def _near(batch: list, caps: list, xs, ys, hs, centre: float, ego, margin: float):
    """The VRUs of `batch` (and their `_capsule`s) that may come within `margin` of the
    footprint: a VRU whose predicted mean stays farther from the footprint's centre than the
    footprint's half diagonal, its capsule's half length and radius and the margin (plus
    `NEAR_SLACK`) at every stage has a clearance above the margin at every stage (the triangle
    inequality), so `clearances` cannot make it a conflict."""
    k = len(xs)
    cx = xs + centre * np.cos(hs)
    cy = ys + centre * np.sin(hs)
    mu = np.stack([pr.mu[:k] for pr in batch])
    reach = 0.5 * math.hypot(ego.length, ego.width) + np.array([c[2] + c[3] for c in caps])
    lower = np.min(np.hypot(mu[:, :, 0] - cx, mu[:, :, 1] - cy), axis=1) - reach
    keep = lower <= margin + NEAR_SLACK
    if keep.all():
        return batch, caps
    idx = np.flatnonzero(keep)
    return [batch[i] for i in idx], [caps[i] for i in idx]


def _conflicts_batched(request, predictions, xs, ys, hs, margin, moving, stale) -> tuple:
    """`conflicts` with every VRU of a fresh report at once: `clearances`' expressions on
    (VRUs, stages, points) arrays, each VRU's axis padded to the same number of points by
    repeating its one point (a disc): element by element the same numbers, so the same keys;
    a VRU of a stale report (`Stale`) a VRU at a time as before."""
    strict = stale if stale is not None and stale.strict else None
    k = len(xs)
    out, batch = [], []
    t = float(request.t)
    if strict is None and not LEGACY3:  # `behind` by the mean, its cosine and sine taken once
        ego = request.ego
        rear = ego.cog_to_front - ego.length - 0.0
        ch, sh = math.cos(ego.heading), math.sin(ego.heading)
        ex, ey = ego.x, ego.y
        front = []
        for pr in predictions:
            if pr.track.cls not in VRU_CLASSES:
                continue
            mu = pr.mu
            if not (mu[0, 0] - ex) * ch + (mu[0, 1] - ey) * sh < rear:
                front.append(pr)
        predictions, strict_skip = front, True
    else:
        strict_skip = False
    for pr in predictions:
        if not strict_skip:
            if pr.track.cls not in VRU_CLASSES:
                continue
            if behind(request, pr, margin if strict else 0.0, strict):
                continue
        if (stale is not None and stale.stale(t - pr.track.t)) or len(pr.mu) < k:
            gap = clearances(request, xs, ys, hs, pr, stale)  # (a short one raises there)
            hit = gap < margin
            if moving is not None:
                hit &= moving
            if np.any(hit):
                out.append(pr.track.key)
        else:
            batch.append(pr)
    if batch and not LEGACY3:
        out += _batch_hits(request, batch, xs, ys, hs, margin, moving)
        return tuple(sorted(out))
    if batch:
        ego = request.ego
        centre = cog_to_centre(ego.cog_to_front, ego.length)
        caps = [_capsule(pr) for pr in batch]
        batch, caps = _near(batch, caps, xs, ys, hs, centre, ego, margin)
    if batch:
        ux = np.array([c[0] for c in caps])[:, None, None]
        uy = np.array([c[1] for c in caps])[:, None, None]
        f = np.stack([_axis(c[2]) for c in caps])[:, None, :]
        radius = np.array([c[3] for c in caps])[:, None]
        mu = np.stack([pr.mu[:k] for pr in batch])
        px = mu[:, :, 0:1] + f * ux
        py = mu[:, :, 1:2] + f * uy
        c, s = np.cos(hs)[:, None], np.sin(hs)[:, None]
        cx = xs[:, None] + centre * c
        cy = ys[:, None] + centre * s
        ddx, ddy = px - cx, py - cy
        lon = ddx * c + ddy * s
        lat = -ddx * s + ddy * c
        dx = np.maximum(np.abs(lon) - 0.5 * ego.length, 0.0)
        dy = np.maximum(np.abs(lat) - 0.5 * ego.width, 0.0)
        hit = np.min(np.hypot(dx, dy), axis=2) - radius < margin
        if moving is not None:
            hit &= moving
        out += [pr.track.key for pr, h in zip(batch, np.any(hit, axis=1)) if h]
    return tuple(sorted(out))


LEGACY3 = False
"""`conflicts` as before issue 22's third round outside the solver (the headings' cosines and
sines, the footprint's centres and the VRUs' means stacked twice: for `_near` and for the
batch; the behind-the-car check taking the heading's cosine and sine per VRU; the capsules
made at every call; numpy's `stack`, `min`, `any` and `interp` through their wrappers): the
benchmark's baseline, the same keys."""


def _batch_hits(request, batch, xs, ys, hs, margin, moving) -> list:
    """The keys of the VRUs of `batch` (fresh reports) that conflict: `_near`'s bound and the
    batch's clearances of `_conflicts_batched` with the cosines and sines of the headings,
    the footprint's centres and the stacked means made once (the same arrays: the same
    numbers, so the same keys)."""
    ego = request.ego
    centre = cog_to_centre(ego.cog_to_front, ego.length)
    caps = [_capsule_of(pr.track) for pr in batch]
    k = len(xs)
    c1, s1 = np.cos(hs), np.sin(hs)
    cx1 = xs + centre * c1
    cy1 = ys + centre * s1
    mu = np.array([pr.mu[:k] for pr in batch], dtype=float)  # (np.stack's rows)
    reach = 0.5 * math.hypot(ego.length, ego.width) + np.array([c[2] + c[3] for c in caps])
    lower = _min(np.hypot(mu[:, :, 0] - cx1, mu[:, :, 1] - cy1), 1) - reach
    keep = lower <= margin + NEAR_SLACK
    if not keep.all():
        idx = np.flatnonzero(keep)
        if not idx.size:
            return []
        batch, caps, mu = [batch[i] for i in idx], [caps[i] for i in idx], mu[idx]
    ux = np.array([c[0] for c in caps])[:, None, None]
    uy = np.array([c[1] for c in caps])[:, None, None]
    f = np.array([_axis(c[2]) for c in caps])[:, None, :]
    radius = np.array([c[3] for c in caps])[:, None]
    px = mu[:, :, 0:1] + f * ux
    py = mu[:, :, 1:2] + f * uy
    c, s = c1[:, None], s1[:, None]
    ddx, ddy = px - cx1[:, None], py - cy1[:, None]
    lon = ddx * c + ddy * s
    lat = -ddx * s + ddy * c
    dx = np.maximum(np.abs(lon) - 0.5 * ego.length, 0.0)
    dy = np.maximum(np.abs(lat) - 0.5 * ego.width, 0.0)
    hit = _min(np.hypot(dx, dy), 2) - radius < margin
    if moving is not None:
        hit &= moving
    return [pr.track.key for pr, h in zip(batch, _any(hit, 1)) if h]


_CAPSULES: dict = {}
"""`_capsule_of`: id of a track -> (the track, its capsule)."""


def _capsule_of(tr) -> tuple[float, float, float, float]:
    """`_capsule` of a prediction of the track `tr`, made once per track object (a track is
    immutable; a cycle asks for its VRUs' capsules once or twice, the next one again)."""
    got = _CAPSULES.get(id(tr))
    if got is not None and got[0] is tr:
        return got[1]
    if len(_CAPSULES) > 512:
        _CAPSULES.clear()
    cap = _track_capsule(tr)
    _CAPSULES[id(tr)] = (tr, cap)  # tr kept: its id is not reused while here
    return cap


_min = np.minimum.reduce
"""`np.min(a, axis)` without its wrapper (the same reduction)."""
_any = np.logical_or.reduce
"""`np.any(a, axis)` of a bool array without its wrapper (the same reduction)."""


def along_reference(cycle, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, heading) of the reference point moved `dist` [m] along the reference from the
    car's position, on its lateral offset (the heading of the car at stage 0)."""
    s = cycle.x_init[6] + dist
    s_end = cycle.s_ref[-1]
    sc = np.minimum(s, s_end)
    ip = np.interp if LEGACY3 else interp  # (the C function np.interp calls for real values)
    h = ip(sc, cycle.s_ref, cycle.heading_ref)
    extra = np.maximum(s - s_end, 0.0)
    x = ip(sc, cycle.s_ref, cycle.x_ref) + extra * np.cos(h) - cycle.d0 * np.sin(h)
    y = ip(sc, cycle.s_ref, cycle.y_ref) + extra * np.sin(h) + cycle.d0 * np.cos(h)
    x += cycle.x_init[0] - x[0]
    y += cycle.x_init[1] - y[0]
    h = h.copy()
    h[0] = cycle.x_init[2]
    return x, y, h


KERB_WALKER_RADIUS = 0.35
"""`kerb_prior`: the half size of the walker who may wait at a crossing's kerb end [m]."""
KERB_STEP = 0.2
"""`kerb_prior`: how far she may step onto the road from the end line [m] (SUMO's walkers
stand on the crossing's end line and step 0.17 m beyond it as they start)."""
MOVE_OVER_TAPER = 12.0
"""The lateral shift of `move_over` builds up and eases off over this length of path [m]
(0.6 m over 12 m: a lateral acceleration below 0.2 m/s^2 at 8 m/s)."""


def move_over(request: PlanRequest, predictions, cfg) -> PlanRequest:
    """The request with its reference path moved over within the lane, away from the
    pedestrians and cyclists beside it, as a careful driver passes a walker at the kerb (the
    planner setting `vru_move_over`, off by default).

    A VRU counts whose predicted disc stays at the lane's edge or beyond it (its centre within
    its radius of the edge, or farther out) over the whole prediction and off the route's
    crossings: one walking into the lane, or on the stripes, is for braking to yield to (the
    solver's constraints, the zebra rule, `conflicts`). At each stage k of its prediction at
    which the car can be beside it -- its arc length within the footprint's reach of the car
    anywhere between standing where it is and the quickest comfortable pull-away
    (`pull_away`) at that time -- the path is shifted so that the car's side keeps
    `cfg.vru_clearance` from the disc beyond the chance back-off of the prediction's lateral
    uncertainty at that stage (erfinv(1 - 2 epsilon) sqrt(2) sigma_k: the margin holds with
    the probability the chance constraints give). The shift is full along the stretch where
    the footprint overlaps the disc lengthwise (plus the margin), eases in and out over
    `MOVE_OVER_TAPER`, and is at most the lane's room (its corridor less the car's half width
    and `road_margin`); VRUs on both sides share it. The corridor edges, the curvature (so the
    speed profile) and `s` stay the lane's. Returns the request itself when nothing moves."""
    ref, ego = request.reference, request.ego
    margin = cfg.vru_clearance
    vrus = [pr for pr in predictions if pr.track.cls in VRU_CLASSES]
    kerb = cfg.kerb_prior and bool(ref.crossings)
    if margin <= 0.0 or not (vrus or kerb):
        return request
    half_w = 0.5 * ego.width
    if not vrus:
        want_left, want_right = kerb_shift(ref, margin, half_w, ego.cog_to_front, ego.length)
        return _moved(request, want_left, want_right, half_w, cfg.road_margin)
    kfac = erfinv_factor(cfg.epsilon) * math.sqrt(2.0)
    front = ego.cog_to_front
    rear = ego.length - ego.cog_to_front
    (s0,), _ = project_on_polyline(ref.x, ref.y, ref.s, [ego.x], [ego.y])
    n = min(len(pr.mu) for pr in vrus) - 1
    v_cap = max(request.target_speed, ego.speed, cfg.v_ref)
    _, reach = pull_away(ego.speed, ego.accel, v_cap, n, cfg.dt, cfg.a_max, cfg.jerk_max)
    stripes = [Polygon(np.column_stack([c.x, c.y])) for c in ref.crossings]
    if kerb:
        want_left, want_right = kerb_shift(ref, margin, half_w, front, ego.length)
    else:
        want_left, want_right = np.zeros(ref.s.size), np.zeros(ref.s.size)
    for pr in vrus:
        radius = _capsule(pr)[3]
        mu, sig = pr.mu[: n + 1], pr.sigma[: n + 1]
        sk, dk = project_on_polyline(ref.x, ref.y, ref.s, mu[:, 0], mu[:, 1])
        edge = np.where(
            dk < 0.0, np.interp(sk, ref.s, ref.b_right), np.interp(sk, ref.s, ref.b_left)
        )
        if np.any(np.abs(dk) < edge - radius):
            continue  # its path enters the lane: a crossing VRU
        if any(np.any(shapely.contains_xy(poly, mu[:, 0], mu[:, 1])) for poly in stripes):
            continue  # on a crossing
        h = np.interp(sk, ref.s, ref.heading)
        nx, ny = -np.sin(h), np.cos(h)
        var = np.maximum(nx * nx * sig[:, 0] + 2.0 * nx * ny * sig[:, 1] + ny * ny * sig[:, 2], 0.0)
        shift = margin + radius + half_w + kfac * np.sqrt(var) - np.abs(dk)
        # the car's reference point at arc length s is beside the disc of stage k for s in
        # [sk - front - r - margin, sk + rear + r + margin]; it can be in [s0, s0 + reach_k]
        lo = sk - front - radius - margin
        hi = sk + rear + radius + margin
        k = np.flatnonzero((shift > 0.0) & (hi >= s0) & (lo <= s0 + reach))
        if k.size == 0:
            continue
        dist = np.maximum(
            np.maximum(lo[k, None] - ref.s[None, :], ref.s[None, :] - hi[k, None]), 0.0
        )
        ease = 0.5 * (1.0 + np.cos(np.pi * np.minimum(dist / MOVE_OVER_TAPER, 1.0)))
        wanted = np.max(shift[k, None] * ease, axis=0)
        target = want_left if dk[k[0]] < 0.0 else want_right
        np.maximum(target, wanted, out=target)
    return _moved(request, want_left, want_right, half_w, cfg.road_margin)


def kerb_shift(ref, margin: float, half_w: float, front: float, length: float):
    """(want_left, want_right) [m] along the reference for `kerb_prior`: at each crossing of
    the route, a walker of KERB_WALKER_RADIUS may wait on the end line of the crossing on
    either side of the lane (the outline's outermost point that side) and step KERB_STEP onto
    the road; the car's side keeps `margin` from her while its footprint is beside the
    crossing lengthwise (plus her radius and the margin), the shift easing in and out over
    MOVE_OVER_TAPER. An end farther out than that needs no shift (the far kerb across the
    other lane)."""
    want_left, want_right = np.zeros(ref.s.size), np.zeros(ref.s.size)
    reach = margin + KERB_WALKER_RADIUS
    for c in ref.crossings:
        sk, dk = project_on_polyline(ref.x, ref.y, ref.s, c.x, c.y)
        lo = float(np.min(sk)) - front - reach
        hi = float(np.max(sk)) + (length - front) + reach
        dist = np.maximum(np.maximum(lo - ref.s, ref.s - hi), 0.0)
        ease = 0.5 * (1.0 + np.cos(np.pi * np.minimum(dist / MOVE_OVER_TAPER, 1.0)))
        for end, target in ((float(np.min(dk)), want_left), (float(np.max(dk)), want_right)):
            # the right end (d < 0) pushes the car left, the left end right
            if (end < 0.0) is not (target is want_left):
                continue
            shift = reach + KERB_STEP + half_w - abs(end)
            if shift > 0.0:
                np.maximum(target, shift * ease, out=target)
    return want_left, want_right


def _moved(request: PlanRequest, want_left, want_right, half_w: float, road_margin: float):
    """The request with its reference moved left by `want_left` and right by `want_right`
    [m along ref.s], each at most the lane's room that side (its corridor less the car's half
    width and `road_margin`); the corridor edges follow, `s` and the curvature stay."""
    ref = request.reference
    if not (np.any(want_left > 0.0) or np.any(want_right > 0.0)):
        return request
    room_left = np.maximum(ref.b_left - half_w - road_margin, 0.0)
    room_right = np.maximum(ref.b_right - half_w - road_margin, 0.0)
    off = np.minimum(want_left, room_left) - np.minimum(want_right, room_right)
    if not np.any(np.abs(off) > 1e-3):
        return request
    slope = np.gradient(off, ref.s) if ref.s.size > 1 else np.zeros_like(off)
    moved = dataclasses.replace(
        ref,
        x=ref.x - off * np.sin(ref.heading),
        y=ref.y + off * np.cos(ref.heading),
        heading=ref.heading + np.arctan(slope),
        b_left=ref.b_left - off,
        b_right=ref.b_right + off,
    )
    return dataclasses.replace(request, reference=moved)
