"""What every local planner of one cycle shares: the initial state, the path window with the
adaptive reference velocity, the vehicle discs, the selected obstacle predictions and the
parameter vector without homotopy constraints.

Adaptive reference velocity s_t(s) (D4.2 section 2.3): the target speed, capped by the speed
limit, by the curve speed sqrt(a_lat_comfort / |kappa|) over a preview of the path ahead (so the
car slows before a tight corner, not in it) and by sqrt(2 a_stop (s_stop - s)), which brings it
to a stop with its front bumper `stop_margin` before the route's end.

Obstacle radius: the obstacle's disc plus the vehicle disc's plus `obstacle_margin`; where the
car is already closer than that (a pedestrian stepped out beside it, a prediction jumped), the
radius starts at what the current state satisfies and grows back at `radius_recovery`, so the
problem stays feasible and the plan regains the margin instead of the planner failing.

Obstacle selection: the `n_obstacles` predictions closest to the nominal motion (the warm start),
within `relevance_distance` of the ego and not behind its rear bumper (a cyclist catching up
behind a car waiting at the zebra is predicted into its back, which no plan of the car can
avoid: keeping the distance is the follower's job, as on the road). Vehicles driving against
the path's direction in the other half of the road are left to the road boundaries (a single
disc per obstacle would block the neighbouring lane for a long car).

Zebra crossings (`zebra`): where the car yields at one, the reference velocity stops its front
bumper before the stripes and `s_max` bounds its progress there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hdmap.polyline import project_on_polyline
from v2x.plan import ObjectClass, PlanRequest

from ..vehicle.footprint import cog_to_centre
from .chance import erfinv_factor
from .predict import Prediction
from .problem import Layout
from .settings import CaMpcSettings, CaMpcWeights
from .spline import SplineWindow, fit_window, interp, project_on_reference
from .zebra import ZebraStop, zebra_stop

LEGACY = False
"""`prepare` as before issue 22's work outside the solver: the benchmark's baseline, the same
cycle."""
LEGACY3 = False
"""`prepare` as before issue 22's third round outside the solver (the obstacles' radii now
from lists of their first means and covariances, the obstacles stacked by `np.stack`, the
zebra rules projecting the walkers again, `np.max` / `np.min` / `np.interp` through their
wrappers, the reference velocity's minima of stacked rows): the benchmark's baseline, the same
cycle."""
LEGACY2 = False
"""`prepare` as before issue 22's second round outside the solver (the frame and the obstacle
choice looking up the projections `prepare` made; the horizon's times and the empty obstacle
slots made anew): the benchmark's baseline, the same cycle."""


@dataclass(frozen=True)
class VehicleDiscs:
    offsets: np.ndarray
    """Disc centres ahead of the reference point along the heading [m]."""
    radius: float
    """[m]."""

    @staticmethod
    def cover(length: float, width: float, cog_to_front: float, n: int) -> "VehicleDiscs":
        """n equal discs covering the length x width footprint."""
        centre = cog_to_centre(cog_to_front, length)
        seg = length / n
        offsets = centre + (np.arange(n) + 0.5 - 0.5 * n) * seg
        return VehicleDiscs(offsets=offsets, radius=math.hypot(0.5 * seg, 0.5 * width))


@dataclass(frozen=True, eq=False)
class Cycle:
    t: float
    x_init: np.ndarray
    """(x, y, psi, v, a, delta, s) at the request time."""
    window: SplineWindow
    discs: VehicleDiscs
    predictions: tuple[Prediction, ...]
    """The obstacles in the problem, in slot order."""
    obstacles: np.ndarray
    """(N+1, n_obstacles, 6) obstacle parameters."""
    params: np.ndarray
    """Parameter vector with every homotopy slot inactive."""
    l_r: float
    wheelbase: float
    s_ref: np.ndarray
    x_ref: np.ndarray
    y_ref: np.ndarray
    heading_ref: np.ndarray
    v_ref: np.ndarray
    """Adaptive reference velocity on the window's samples [m/s]."""
    d0: float
    """Lateral offset of the ego from the reference [m]."""
    s_max: float = float("inf")
    """Largest progress the plan may reach: the stop point at the route's end, or as far as a
    stop at 4 m/s^2 takes the car if that is beyond it; before a zebra the car yields at, its
    stop point (or as far as a stop at 5 m/s^2 takes the car) [m]."""
    zebra: "ZebraStop | None" = None
    """The zebra stop of this cycle, if any."""


@lru_cache(maxsize=32)
def _cover(length: float, width: float, cog_to_front: float, n: int) -> VehicleDiscs:
    """`VehicleDiscs.cover`, made once per vehicle (its offsets read-only)."""
    discs = VehicleDiscs.cover(length, width, cog_to_front, n)
    discs.offsets.flags.writeable = False
    return discs


def reference_top(request: PlanRequest, cfg: CaMpcSettings) -> float:
    """The top of the adaptive reference velocity [m/s]: Table 1's v_ref (`cfg.v_ref`, 2.5 m/s)
    capped by the request's target speed, or the target speed with `cfg.v_ref_from_target`."""
    if cfg.v_ref_from_target:
        return float(request.target_speed)
    return min(float(cfg.v_ref), float(request.target_speed))


def reference_velocity(request: PlanRequest, cfg: CaMpcSettings) -> np.ndarray:
    """The adaptive reference velocity s_t on the reference window's samples [m/s]: the top
    (`reference_top`) capped by the speed limit, by a_lat_comfort on the largest curvature
    within 2.5 s + 5 m ahead, and by braking at a_stop to the route's end."""
    ref = request.reference
    v_top = reference_top(request, cfg)
    if ref.s.size <= 1:
        ds = 1.0
    elif LEGACY:
        ds = float(np.median(np.diff(ref.s)))
    else:  # np.diff's subtraction without its wrapper (`LEGACY2`: with it)
        ds = _median(np.diff(ref.s) if LEGACY2 else ref.s[1:] - ref.s[:-1])
    look = 2.5 * v_top + 5.0
    k_abs = np.abs(ref.curvature)
    # the largest curvature of the samples i .. i + span (those there are): one sliding
    # window (a max is exact: the same numbers as shifting one sample at a time)
    span = min(max(int(math.ceil(look / max(ds, 1e-3))), 1), max(k_abs.size - 1, 0))
    if span > 0 and not LEGACY:
        k_ahead = _max_ahead(k_abs, span + 1)
    elif span > 0:
        padded = np.concatenate([k_abs, np.full(span, -np.inf)])
        k_ahead = np.lib.stride_tricks.sliding_window_view(padded, span + 1).max(axis=1)
    else:
        k_ahead = k_abs.copy()
    v_curve = np.sqrt(cfg.a_lat_comfort / np.maximum(k_ahead, 1e-9))
    s_stop = ref.route_length - request.ego.cog_to_front - cfg.stop_margin
    v_stop = np.sqrt(2.0 * cfg.a_stop * np.maximum(s_stop - ref.s, 0.0))
    if LEGACY3:
        return np.minimum.reduce([np.full(ref.s.size, v_top), ref.speed_limit, v_curve, v_stop])
    # the reduction's pairwise minima in its order, without stacking the rows (the same numbers)
    out = np.minimum(np.full(ref.s.size, v_top), ref.speed_limit)
    np.minimum(out, v_curve, out=out)
    return np.minimum(out, v_stop, out=out)


def _max_ahead(a: np.ndarray, width: int) -> np.ndarray:
    """max(a[i : i + width]) for every i (the samples there are): maxima of windows doubling
    in width, then of two overlapping ones (a max is exact: the numbers of a sliding window's
    max, nan where one is in the window)."""
    m = a.copy()
    w = 1
    while 2 * w <= width:
        # m[i] = max(a[i : i + 2 w]); past the end the shorter windows stay as they are
        if w < m.size:
            np.maximum(m[:-w], m[w:], out=m[:-w])
        w *= 2
    if w < width:  # two windows of w cover [i, i + width)
        r = width - w
        if r < m.size:
            out = m.copy()
            np.maximum(m[:-r], m[r:], out=out[:-r])
            return out
    return m


def _median(a: np.ndarray) -> float:
    """`np.median` of a 1-d array, bit for bit (the middle of the sorted values, or the mean
    of the two middle ones as numpy takes it, (a + b) / 2; nan if any is), without its
    overhead."""
    srt = np.sort(a)
    if np.isnan(srt[-1]):
        return float("nan")
    k = srt.size // 2
    return float(srt[k]) if srt.size % 2 else float((srt[k - 1] + srt[k]) / 2.0)


@dataclass(frozen=True, eq=False)
class Frame:
    """What a warm start needs of a cycle (its time, initial state and reference, the ego's
    lateral offset), known before the obstacles are chosen: `LocalPlanner.guess` takes it as
    it takes a `Cycle`."""

    t: float
    x_init: np.ndarray
    s_ref: np.ndarray
    x_ref: np.ndarray
    y_ref: np.ndarray
    heading_ref: np.ndarray
    d0: float


def frame(request: PlanRequest, cfg: CaMpcSettings, projected=None) -> Frame:
    """The ego on the reference: its initial state (x, y, psi, v, a, delta, s) and offset;
    `projected`: the ego's (s, d) on the reference, as `spline.project_on_reference` gave it."""
    ref, ego = request.reference, request.ego
    if projected is not None:
        s0, d0 = projected
    elif LEGACY:
        (s0,), (d0,) = project_on_polyline(ref.x, ref.y, ref.s, [ego.x], [ego.y])
    else:
        (s0,), (d0,) = project_on_reference(ref, [ego.x], [ego.y])
    s0, d0 = float(s0), float(d0)
    x_init = np.array(
        [
            ego.x,
            ego.y,
            ego.heading,
            max(ego.speed, 0.0),
            min(max(ego.accel, cfg.a_min), cfg.a_max),
            min(max(ego.steer, -cfg.steer_max), cfg.steer_max),
            s0,
        ]
    )
    return Frame(request.t, x_init, ref.s, ref.x, ref.y, ref.heading, d0)


def prepare(
    request: PlanRequest,
    cfg: CaMpcSettings,
    weights: CaMpcWeights,
    layout: Layout,
    predictions: list[Prediction],
    nominal_xy,
    committed: float | None = None,
) -> Cycle:
    """The shared data of one cycle. `nominal_xy` (N+1, 2): the warm start's positions, or a
    function of the cycle's `Frame` giving them (the warm start needs the initial state only:
    the cycle is prepared once), or None. `committed`: the near edge's arc length of the crossing
    the car has committed to clear (`zebra.commit_state`), or None."""
    ref, ego = request.reference, request.ego
    proj = None
    if not LEGACY and predictions:  # the ego and every prediction now, in one projection
        proj = project_on_reference(
            ref,
            [ego.x] + [pr.mu[0, 0] for pr in predictions],
            [ego.y] + [pr.mu[0, 1] for pr in predictions],
        )
        if LEGACY2:  # the frame and the choice look them up again
            proj = None
    fr = frame(request, cfg, None if proj is None else (proj[0][0], proj[1][0]))
    s0, d0, x_init = float(fr.x_init[6]), fr.d0, fr.x_init
    if callable(nominal_xy):
        nominal_xy = nominal_xy(fr) if predictions else None
    v_ref = reference_velocity(request, cfg)
    rule = cfg.zebra_rule
    if rule is None:
        zebra = None
    elif proj is None or LEGACY3:
        zebra = zebra_stop(request, predictions, rule, s0, committed)
    else:  # the walkers' projections of the one above
        zebra = zebra_stop(request, predictions, rule, s0, committed, (proj[0][1:], proj[1][1:]))
    if zebra is not None:  # stop before the crossing, as for the route's end
        v_ref = np.minimum(v_ref, np.sqrt(2.0 * cfg.a_stop * np.maximum(zebra.s_cog - ref.s, 0.0)))
    top = np.max(v_ref) if LEGACY3 else np.maximum.reduce(v_ref)  # (the same ufunc)
    reach = max(float(top), ego.speed, 1.0) * cfg.horizon * 1.15 + 5.0
    half_w = 0.5 * ego.width + cfg.road_margin
    # a car already outside its corridor gets it widened to contain it
    b_left = np.maximum(ref.b_left, d0 + half_w + 0.05)
    b_right = np.maximum(ref.b_right, -d0 + half_w + 0.05)
    window = fit_window(
        ref.s, ref.x, ref.y, ref.heading, b_left, b_right, v_ref, s0 - 2.0, reach, cfg.n_segments
    )
    if LEGACY:
        discs = VehicleDiscs.cover(ego.length, ego.width, ego.cog_to_front, cfg.n_discs)
    else:
        discs = _cover(ego.length, ego.width, ego.cog_to_front, cfg.n_discs)
    s_stop = ref.route_length - ego.cog_to_front - cfg.stop_margin
    chosen = select_obstacles(request, predictions, nominal_xy, cfg, s0, proj)
    kfac = erfinv_factor(cfg.epsilon)
    if LEGACY or LEGACY2:
        obstacles = layout.empty_obstacles()
        tau = cfg.dt * np.arange(cfg.horizon_steps + 1)
    else:  # the same numbers, made once
        obstacles = layout.empty_obstacles_template().copy()
        tau = _tau(cfg.dt, cfg.horizon_steps)
    if LEGACY:
        for j, pr in enumerate(chosen):
            obstacles[:, j, 0:2] = pr.mu
            r_full = pr.radius + discs.radius + cfg.obstacle_margin
            obstacles[:, j, 2] = np.minimum(
                r_full, _radius_now(x_init, discs, pr, kfac) + cfg.radius_recovery * tau
            )
            obstacles[:, j, 3:6] = pr.sigma
    elif chosen and not LEGACY3:  # as below, the radii now from the stacked means
        k = len(chosen)  # (np.stack's rows: an array of the list, its first two axes swapped)
        obstacles[:, :k, 0:2] = np.array([pr.mu for pr in chosen], dtype=float).swapaxes(0, 1)
        obstacles[:, :k, 3:6] = np.array([pr.sigma for pr in chosen], dtype=float).swapaxes(0, 1)
        now = _radii_now_of(x_init, discs, obstacles[0, :k, 0:2], obstacles[0, :k, 3:6], kfac)
        r_full = (np.array([pr.radius for pr in chosen]) + discs.radius + cfg.obstacle_margin)[
            :, None
        ]
        obstacles[:, :k, 2] = np.minimum(r_full, now[:, None] + cfg.radius_recovery * tau).T
    elif chosen:  # every chosen obstacle at once (element by element the same numbers)
        k = len(chosen)
        now = np.array(_radii_now(x_init, discs, chosen, kfac))[:, None]
        r_full = (np.array([pr.radius for pr in chosen]) + discs.radius + cfg.obstacle_margin)[
            :, None
        ]
        obstacles[:, :k, 0:2] = np.stack([pr.mu for pr in chosen], axis=1)
        obstacles[:, :k, 2] = np.minimum(r_full, now + cfg.radius_recovery * tau).T
        obstacles[:, :k, 3:6] = np.stack([pr.sigma for pr in chosen], axis=1)
    s_max = max(s_stop + 0.5, s0 + x_init[3] ** 2 / 8.0 + 0.1)
    if zebra is not None:  # never beyond the stop line, unless braking at 5 m/s^2 would be
        s_max = min(s_max, max(zebra.s_cog, s0 + x_init[3] ** 2 / 10.0 + 0.1))
    params = layout.pack(
        window,
        ego.rear_to_cog,
        ego.wheelbase,
        half_w,
        discs.offsets,
        weights,
        obstacles,
        layout.empty_homotopy() if LEGACY or LEGACY2 else layout.empty_homotopy_template(),
    )
    return Cycle(
        t=request.t,
        x_init=x_init,
        window=window,
        discs=discs,
        predictions=tuple(chosen),
        obstacles=obstacles,
        params=params,
        l_r=ego.rear_to_cog,
        wheelbase=ego.wheelbase,
        s_ref=ref.s,
        x_ref=ref.x,
        y_ref=ref.y,
        heading_ref=ref.heading,
        v_ref=v_ref,
        d0=d0,
        s_max=s_max,
        zebra=zebra,
    )


def _radius_now(x_init: np.ndarray, discs: VehicleDiscs, pr: Prediction, kfac: float) -> float:
    """The largest obstacle radius the current state satisfies (0.05 m to spare) [m]."""
    cx = x_init[0] + discs.offsets * math.cos(x_init[2]) - pr.mu[0, 0]
    cy = x_init[1] + discs.offsets * math.sin(x_init[2]) - pr.mu[0, 1]
    dist = np.hypot(cx, cy)
    ax, ay = cx / np.maximum(dist, 1e-9), cy / np.maximum(dist, 1e-9)
    sxx, sxy, syy = pr.sigma[0]
    back = kfac * np.sqrt(2.0 * (ax * ax * sxx + 2 * ax * ay * sxy + ay * ay * syy))
    return float(max(np.min(dist - back) - 0.05, 0.0))


def _radii_now(x_init: np.ndarray, discs: VehicleDiscs, preds, kfac: float) -> list[float]:
    """`_radius_now` of every prediction of `preds` at once (the same expressions on
    (predictions, discs) arrays: element by element the same numbers)."""
    mu0 = np.array([pr.mu[0] for pr in preds])
    s0 = np.array([pr.sigma[0] for pr in preds])
    gaps = _disc_gaps(x_init, discs, mu0, s0, kfac)
    return [float(max(m - 0.05, 0.0)) for m in np.min(gaps, axis=1)]


def _disc_gaps(x_init, discs: VehicleDiscs, mu0, s0, kfac: float) -> np.ndarray:
    """Each prediction's distance (rows: means `mu0` (k, 2), covariances `s0` (k, 3)) from each
    of the car's discs now, less its chance back-off along that direction [m]."""
    cx = (x_init[0] + discs.offsets * math.cos(x_init[2]))[None, :] - mu0[:, 0:1]
    cy = (x_init[1] + discs.offsets * math.sin(x_init[2]))[None, :] - mu0[:, 1:2]
    dist = np.hypot(cx, cy)
    ax, ay = cx / np.maximum(dist, 1e-9), cy / np.maximum(dist, 1e-9)
    sxx, sxy, syy = s0[:, 0:1], s0[:, 1:2], s0[:, 2:3]
    back = kfac * np.sqrt(2.0 * (ax * ax * sxx + 2 * ax * ay * sxy + ay * ay * syy))
    return dist - back


def _radii_now_of(x_init, discs: VehicleDiscs, mu0, s0, kfac: float) -> np.ndarray:
    """`_radii_now` of the means `mu0` (k, 2) and covariances `s0` (k, 3) now: the same
    expressions (the same numbers), as an array."""
    gaps = _disc_gaps(x_init, discs, mu0, s0, kfac)
    # max(m - 0.05, 0.0) of each row's minimum, as floats (a NaN row stays NaN's max)
    return np.array([max(m - 0.05, 0.0) for m in _min_rows(gaps).tolist()])


def _min_rows(a: np.ndarray) -> np.ndarray:
    """`np.min(a, axis=1)` without its wrapper."""
    return np.minimum.reduce(a, axis=1)


@lru_cache(maxsize=8)
def _tau(dt: float, n: int) -> np.ndarray:
    """`dt * np.arange(n + 1)`, made once (read-only)."""
    tau = dt * np.arange(n + 1)
    tau.flags.writeable = False
    return tau


def select_obstacles(
    request: PlanRequest,
    predictions: list[Prediction],
    nominal_xy: np.ndarray | None,
    cfg: CaMpcSettings,
    s0: float,
    projected=None,
) -> list[Prediction]:
    """`projected`: (s, d) of the ego and then of every prediction's first point on the
    reference, as `spline.project_on_reference` gave them (`prepare`), or None."""
    ref, ego = request.reference, request.ego
    s_rear = s0 - (ego.length - ego.cog_to_front)
    scored = []
    idx = [
        i
        for i, pr in enumerate(predictions)
        if not math.hypot(pr.mu[0, 0] - ego.x, pr.mu[0, 1] - ego.y) > cfg.relevance_distance
    ]
    near = [predictions[i] for i in idx]
    if not near:
        return []
    # every relevant prediction's first point projected in one call (row by row the same)
    px, py = [pr.mu[0, 0] for pr in near], [pr.mu[0, 1] for pr in near]
    if projected is not None and not LEGACY:
        s_near = [projected[0][1 + i] for i in idx]
        d_near = [projected[1][1 + i] for i in idx]
    elif LEGACY:
        s_near, d_near = project_on_polyline(ref.x, ref.y, ref.s, px, py)
    else:  # projected with the frame's (`prepare`)
        s_near, d_near = project_on_reference(ref, px, py)
    if not LEGACY:
        return _select(near, s_near, d_near, nominal_xy, cfg, ref, ego, s_rear)
    for pr, so, do in zip(near, s_near, d_near):
        if not _counts(pr, so, do, ref, ego, s_rear):
            continue
        if nominal_xy is not None:
            dist = float(
                np.min(np.hypot(pr.mu[:, 0] - nominal_xy[:, 0], pr.mu[:, 1] - nominal_xy[:, 1]))
            )
        else:
            dist = math.hypot(pr.mu[0, 0] - ego.x, pr.mu[0, 1] - ego.y)
        scored.append((dist - pr.radius, pr.track.key, pr))
    scored.sort(key=lambda r: (r[0], r[1]))
    # slot order by identity, not by distance: a slot keeps its obstacle while it stays chosen
    return sorted((pr for _, _, pr in scored[: cfg.n_obstacles]), key=lambda pr: pr.track.key)


def _counts(pr, so: float, do: float, ref, ego, s_rear: float) -> bool:
    """Whether `select_obstacles` scores a prediction whose first point projects to (so, do)
    on the reference: not an oncoming vehicle in the other half of the road, not behind the
    rear bumper (the follower keeps its distance, not the ego)."""
    if pr.track.cls is ObjectClass.VEHICLE:
        path_heading = float((np.interp if LEGACY3 else interp)(so, ref.s, ref.heading))
        heading = math.atan2(pr.track.vy, pr.track.vx)
        moving = math.hypot(pr.track.vx, pr.track.vy) > 1.0
        if moving and math.cos(heading - path_heading) < -0.7 and do > 0.5 * ego.width:
            return False
    return so >= s_rear


def _select(near, s_near, d_near, nominal_xy, cfg, ref, ego, s_rear) -> list[Prediction]:
    """`select_obstacles`' scoring with every kept prediction's distance to the nominal
    motion in one call ((predictions, stages) arrays: element by element the same)."""
    kept = []
    for pr, so, do in zip(near, s_near, d_near):
        if _counts(pr, so, do, ref, ego, s_rear):
            kept.append(pr)
    if not kept:
        return []
    if nominal_xy is not None:
        mu = np.array([pr.mu for pr in kept])
        nom = np.asarray(nominal_xy)
        dists = np.hypot(mu[:, :, 0] - nom[:, 0], mu[:, :, 1] - nom[:, 1])
        dists = np.min(dists, axis=1) if LEGACY3 else _min_rows(dists)
        scored = [(float(d) - pr.radius, pr.track.key, pr) for d, pr in zip(dists, kept)]
    else:
        scored = [
            (math.hypot(pr.mu[0, 0] - ego.x, pr.mu[0, 1] - ego.y) - pr.radius, pr.track.key, pr)
            for pr in kept
        ]
    scored.sort(key=lambda r: (r[0], r[1]))
    # slot order by identity, not by distance: a slot keeps its obstacle while it stays chosen
    return sorted((pr for _, _, pr in scored[: cfg.n_obstacles]), key=lambda pr: pr.track.key)
