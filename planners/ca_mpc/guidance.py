"""Guidance: homotopy-distinct space-time paths around the predicted obstacles (D4.2 section
2.2, Figure 3), and the homotopy half-space constraints they give the local planners (section
2.3, Figure 4).

Candidates. From the ego's state, a family of space-time paths along the reference: a lateral
offset (blending smoothly from the current one over `LATERAL_TIME`) times a speed profile (a
fraction of the adaptive reference velocity reached at comfortable acceleration, or a stop).
Each is checked against the obstacles' predicted means (obstacle radius plus the vehicle disc's)
and scored by its deviation from the reference velocity and the centre line.

Homotopy class of a path with respect to one obstacle, in the path's Frenet frame:
- an obstacle that crosses the ego's lateral position within the horizon (a pedestrian on the
  zebra): "before" if the ego is already past it (in s) when it crosses, else "after";
- otherwise, if the ego reaches it: "left" or "right", the side of the obstacle the ego passes;
- otherwise "short" (the path stays behind it);
- "clear" for an obstacle that stays off the corridor (a pedestrian walking along the
  pavement): it gets no half-space.
The signature of a path is its class for every obstacle in the problem. The best collision-free
path of each signature is kept; the `n_guided` cheapest signatures guide the local planners.

Half-spaces. For obstacle j at stage k with guidance point g_k and predicted mean mu_k, the
local planner must keep its position p_k on g_k's side of the line through mu_k normal to
n = (g_k - mu_k) / |g_k - mu_k|:  n . p_k >= n . mu_k (zero radius: collision avoidance is the
chance constraint's job). It is left out where g_k is within 0.1 m of mu_k.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from hdmap.geometry import smoothstep

from .cycle import Cycle
from .predict import Prediction
from .settings import CaMpcSettings, TMpcSettings
from .spline import interp

LATERAL_TIME = 3.0
"""Time the guidance paths take to reach their lateral offset [s]."""
ACCEL = 1.5
"""Acceleration of the guidance speed profiles [m/s^2]."""
DECEL = 2.5
"""Deceleration of the guidance speed profiles [m/s^2]."""
CROSSING_MOTION = 1.0
"""An obstacle whose lateral position changes by more than this over the horizon crosses [m]."""


@dataclass(frozen=True, eq=False)
class GuidancePath:
    signature: tuple[str, ...]
    """Homotopy class per obstacle slot."""
    s: np.ndarray
    """(N+1) arc length [m]."""
    d: np.ndarray
    """(N+1) lateral offset [m]."""
    speed: np.ndarray
    """(N+1) [m/s]."""
    xy: np.ndarray
    """(N+1, 2) positions [m]."""
    cost: float
    collision_free: bool

    label: str = ""
    """The signature as text (`signature_label`)."""


def signature_label(signature, predictions) -> str:
    """A signature as text, naming each obstacle by its track; "clear" ones do not count."""
    parts = sorted(
        f"{obstacle_name(pr)}:{c}" for c, pr in zip(signature, predictions) if c != "clear"
    )
    return " ".join(parts) if parts else "free"


def obstacle_name(pr: Prediction) -> str:
    return "-".join(str(k) for k in pr.track.key)


def _frenet(cycle: Cycle, x, y):
    """(s, d) of points on the cycle's reference polyline (nearest vertex segment)."""
    from hdmap.polyline import project_on_polyline

    return project_on_polyline(cycle.x_ref, cycle.y_ref, cycle.s_ref, np.asarray(x), np.asarray(y))


def _to_xy(cycle: Cycle, s, d):
    s_end = cycle.s_ref[-1]
    sc = np.minimum(s, s_end)
    h = interp(sc, cycle.s_ref, cycle.heading_ref)
    extra = np.maximum(s - s_end, 0.0)
    x = interp(sc, cycle.s_ref, cycle.x_ref) + extra * np.cos(h) - d * np.sin(h)
    y = interp(sc, cycle.s_ref, cycle.y_ref) + extra * np.sin(h) + d * np.cos(h)
    return np.stack([x, y], axis=1)


_PER_CYCLE: "weakref.WeakKeyDictionary[Cycle, dict]" = weakref.WeakKeyDictionary()
"""What several calls of one cycle share (the obstacles' Frenet coordinates, the road bounds),
computed once per cycle; `legacy` (module switch, the benchmark's baseline): not kept."""

LEGACY = False
"""The guidance code before issue 22 (a candidate at a time, the cycle's shared data computed
again per call): the same paths, the benchmark's baseline (`bench_ca_mpc.py --legacy`)."""


def _shared(cycle: Cycle, name: str, make):
    if LEGACY:
        return make()
    memo = _PER_CYCLE.setdefault(cycle, {})
    if name not in memo:
        memo[name] = make()
    return memo[name]


def road_bounds(cycle: Cycle) -> tuple[float, float]:
    """(b_l, b_r): the narrowest corridor over the next 40 m [m]."""
    return _shared(cycle, "bounds", lambda: _road_bounds(cycle))


def _road_bounds(cycle: Cycle) -> tuple[float, float]:
    s0 = cycle.x_init[6]
    ahead = s0 + np.arange(0.0, 40.0, 2.0)
    return (
        float(np.min(np.interp(ahead, cycle.s_ref, _bound(cycle, "b_left")))),
        float(np.min(np.interp(ahead, cycle.s_ref, _bound(cycle, "b_right")))),
    )


def obstacles_frenet(cycle: Cycle, predictions) -> list[tuple[np.ndarray, np.ndarray]]:
    """(s, d) of each prediction's means on the reference (what `classify` needs of them)."""
    if LEGACY:
        return [_frenet(cycle, pr.mu[:, 0], pr.mu[:, 1]) for pr in predictions]
    if predictions is not cycle.predictions:
        return _frenet_all(cycle, predictions)
    return _shared(cycle, "frenet", lambda: _frenet_all(cycle, predictions))


def _frenet_all(cycle: Cycle, predictions) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every prediction's means projected in one call (point by point the same numbers)."""
    if not predictions:
        return []
    mu = np.concatenate([pr.mu for pr in predictions])
    s, d = _frenet(cycle, mu[:, 0], mu[:, 1])
    k = predictions[0].mu.shape[0]
    return [(s[i * k : (i + 1) * k], d[i * k : (i + 1) * k]) for i in range(len(predictions))]


def classify(
    cycle: Cycle, s: np.ndarray, d: np.ndarray, predictions, frenet=None, bounds=None
) -> tuple[str, ...]:
    """The homotopy class of the space-time path (s, d) per obstacle ("clear" for an obstacle
    that stays off the corridor over the horizon: no manoeuvre is about it). `frenet`
    (`obstacles_frenet`) and `bounds` (`road_bounds`) of this cycle, when given, are not
    computed again (the candidates of one cycle share them)."""
    if not LEGACY:
        return classify_many(cycle, np.asarray(s)[None], np.asarray(d)[None], predictions)[0]
    out = []
    b_l, b_r = road_bounds(cycle) if bounds is None else bounds
    if frenet is None:
        frenet = obstacles_frenet(cycle, predictions)
    for pr, (so, do) in zip(predictions, frenet):
        on_road = (do < b_l + pr.radius) & (do > -b_r - pr.radius) & (so > s[0] - 5.0)
        if not np.any(on_road):
            out.append("clear")
            continue
        rel = do - d
        crosses = abs(do[-1] - do[0]) > CROSSING_MOTION and np.any(np.sign(rel) != np.sign(rel[0]))
        if crosses:
            kc = int(np.flatnonzero(np.sign(rel) != np.sign(rel[0]))[0])
            out.append("before" if s[kc] > so[kc] else "after")
            continue
        ds = s - so
        if np.all(ds < 0.0):
            out.append("short")
            continue
        k = int(np.argmin(np.abs(ds)))
        out.append("left" if d[k] > do[k] else "right")
    return tuple(out)


def classify_many(cycle: Cycle, s: np.ndarray, d: np.ndarray, predictions) -> list[tuple[str, ...]]:
    """`classify` of the M paths s, d (M, N+1) at once, one obstacle at a time over all paths
    (the same comparisons of the same numbers: the same classes)."""
    m = s.shape[0]
    b_l, b_r = road_bounds(cycle)
    frenet = obstacles_frenet(cycle, predictions)
    if frenet and len({so.shape for so, _ in frenet}) == 1:
        return _classify_all(s, d, predictions, frenet, b_l, b_r)
    rows = np.arange(m)
    cols = []
    for pr, (so, do) in zip(predictions, frenet):
        on_road = np.any(
            (do < b_l + pr.radius) & (do > -b_r - pr.radius) & (so > s[:, :1] - 5.0), axis=1
        )
        sign = np.sign(do - d)
        flips = sign != sign[:, :1]
        crosses = (abs(do[-1] - do[0]) > CROSSING_MOTION) & np.any(flips, axis=1)
        kc = np.argmax(flips, axis=1)  # the first flip (where there is one)
        ds = s - so
        short = np.all(ds < 0.0, axis=1)
        k = np.argmin(np.abs(ds), axis=1)
        side = np.where(d[rows, k] > do[k], "left", "right")
        order = np.where(s[rows, kc] > so[kc], "before", "after")
        col = np.where(short, "short", side)
        col = np.where(crosses, order, col)
        cols.append(np.where(on_road, col, "clear").tolist())
    return [tuple(c[i] for c in cols) for i in range(m)]


_CLASSES = ("clear", "short", "left", "right", "before", "after")


def _classify_all(s, d, predictions, frenet, b_l: float, b_r: float) -> list[tuple[str, ...]]:
    """`classify_many` of every obstacle at once: (paths, obstacles, stages) arrays of the same
    numbers and comparisons, the classes as codes into `_CLASSES` until the end."""
    so = np.stack([f[0] for f in frenet])  # (P, N+1)
    do = np.stack([f[1] for f in frenet])
    radius = np.array([pr.radius for pr in predictions], dtype=float)[:, None]
    s3, d3 = s[:, None, :], d[:, None, :]  # (M, 1, N+1)
    on_road = np.any((do < b_l + radius) & (do > -b_r - radius) & (so > s3[:, :, :1] - 5.0), axis=2)
    sign = np.sign(do - d3)
    flips = sign != sign[:, :, :1]
    crosses = (abs(do[:, -1] - do[:, 0]) > CROSSING_MOTION) & np.any(flips, axis=2)
    kc = np.argmax(flips, axis=2)[:, :, None]  # the first flip (where there is one)
    ds = s3 - so
    short = np.all(ds < 0.0, axis=2)
    k = np.argmin(np.abs(ds), axis=2)[:, :, None]
    pk = np.arange(so.shape[0])[None, :, None]
    left = np.take_along_axis(d3, k, axis=2) > do[pk, k]  # d[m, k] > do[p, k]
    before = np.take_along_axis(s3, kc, axis=2) > so[pk, kc]
    code = np.where(short, 1, np.where(left[:, :, 0], 2, 3))
    code = np.where(crosses, np.where(before[:, :, 0], 4, 5), code)
    code = np.where(on_road, code, 0)
    return [tuple(_CLASSES[c] for c in row) for row in code.tolist()]


def candidates(
    cycle: Cycle, cfg: CaMpcSettings, tcfg: TMpcSettings, disc_radius: float, half_width: float
) -> list[GuidancePath]:
    """Every candidate path, classified and scored: the speed profiles, the paths' positions,
    collision checks and classes computed for all candidates at once (`LEGACY`: one at a time,
    the same numbers)."""
    if LEGACY:
        return _candidates_one_by_one(cycle, cfg, tcfg, disc_radius, half_width)
    n, dt = cfg.horizon_steps, cfg.dt
    tau = dt * np.arange(n + 1)
    s0, d0, v0 = cycle.x_init[6], cycle.d0, cycle.x_init[3]
    b_l, b_r = road_bounds(cycle)
    offsets = _lateral_offsets(tcfg, (b_l, b_r), half_width)
    factors = np.asarray(tcfg.speed_factors, dtype=float)
    nf, no = factors.size, len(offsets)
    vt_, st_ = np.empty((n + 1, nf)), np.empty((n + 1, nf))  # stage-major: contiguous steps
    vt_[0], st_[0] = v0, s0
    s_ref, v_ref_s = cycle.s_ref, cycle.v_ref
    for k in range(n):  # every speed profile's step k at once
        vk, sk = vt_[k], st_[k]
        a = np.minimum(np.maximum(factors * interp(sk, s_ref, v_ref_s) - vk, -DECEL), ACCEL)
        vn = vt_[k + 1]
        np.maximum(vk + a * dt, 0.0, out=vn)
        st_[k + 1] = sk + 0.5 * (vk + vn) * dt
    v, sp = vt_.T, st_.T
    blend = smoothstep(tau / LATERAL_TIME)
    dd = np.stack([d0 + (off - d0) * blend for off in offsets])  # (no, N+1)
    # candidate i = (factor i // no, offset i % no), as the loops of the legacy order
    s_all = np.repeat(sp, no, axis=0)
    v_all = np.repeat(v, no, axis=0)
    d_all = np.tile(dd, (nf, 1))
    xy_all = _to_xy_many(cycle, s_all, d_all)
    free = np.ones(nf * no, dtype=bool)
    for pr in cycle.predictions:
        gap = np.hypot(xy_all[:, :, 0] - pr.mu[:, 0], xy_all[:, :, 1] - pr.mu[:, 1])
        free &= ~np.any(gap[:, 1:] < pr.radius + disc_radius, axis=1)
    v_ref = interp(s_all, cycle.s_ref, cycle.v_ref)
    sigs = classify_many(cycle, s_all, d_all, cycle.predictions)
    # row means: each row reduced on its own, as np.mean of the row (contiguous rows)
    costs = np.mean((v_all - v_ref) ** 2, axis=1) + 0.5 * np.mean(d_all**2, axis=1)
    labels: dict[tuple, str] = {}
    out = []
    for i, sig in enumerate(sigs):
        if sig not in labels:
            labels[sig] = signature_label(sig, cycle.predictions)
        out.append(
            GuidancePath(
                signature=sig,
                s=s_all[i],
                d=d_all[i],
                speed=v_all[i],
                xy=xy_all[i],
                cost=float(costs[i]),
                collision_free=bool(free[i]),
                label=labels[sig],
            )
        )
    return out


def _to_xy_many(cycle: Cycle, s: np.ndarray, d: np.ndarray) -> np.ndarray:
    """`_to_xy` of paths (M, N+1): (M, N+1, 2)."""
    shape = s.shape
    return _to_xy(cycle, s.ravel(), d.ravel()).reshape(shape + (2,))


def _lateral_offsets(tcfg: TMpcSettings, bounds: tuple[float, float], half_width: float):
    """The candidates' end offsets, each kept within the road bounds (left, right), sorted."""
    b_l, b_r = bounds
    return sorted({min(max(o, -b_r + half_width), b_l - half_width) for o in tcfg.lateral_offsets})


def _candidates_one_by_one(
    cycle: Cycle, cfg: CaMpcSettings, tcfg: TMpcSettings, disc_radius: float, half_width: float
) -> list[GuidancePath]:
    n, dt = cfg.horizon_steps, cfg.dt
    tau = dt * np.arange(n + 1)
    s0, d0, v0 = cycle.x_init[6], cycle.d0, cycle.x_init[3]
    b_l, b_r = road_bounds(cycle)
    offsets = _lateral_offsets(tcfg, (b_l, b_r), half_width)
    frenet = obstacles_frenet(cycle, cycle.predictions)
    out = []
    for f in tcfg.speed_factors:
        v = np.empty(n + 1)
        s = np.empty(n + 1)
        v[0], s[0] = v0, s0
        for k in range(n):
            vt = f * float(np.interp(s[k], cycle.s_ref, cycle.v_ref))
            a = min(max((vt - v[k]) / 1.0, -DECEL), ACCEL)  # a scalar: np.clip costs 10x more
            v[k + 1] = max(v[k] + a * dt, 0.0)
            s[k + 1] = s[k] + 0.5 * (v[k] + v[k + 1]) * dt
        for off in offsets:
            d = d0 + (off - d0) * smoothstep(tau / LATERAL_TIME)
            xy = _to_xy(cycle, s, d)
            free = True
            for pr in cycle.predictions:
                gap = np.hypot(xy[:, 0] - pr.mu[:, 0], xy[:, 1] - pr.mu[:, 1])
                if np.any(gap[1:] < pr.radius + disc_radius):
                    free = False
                    break
            v_ref = np.interp(s, cycle.s_ref, cycle.v_ref)
            cost = float(np.mean((v - v_ref) ** 2) + 0.5 * np.mean(d**2))
            sig = classify(cycle, s, d, cycle.predictions, frenet, (b_l, b_r))
            out.append(
                GuidancePath(
                    signature=sig,
                    s=s.copy(),
                    d=d,
                    speed=v.copy(),
                    xy=xy,
                    cost=cost,
                    collision_free=free,
                    label=signature_label(sig, cycle.predictions),
                )
            )
    return out


def from_states(
    cycle: Cycle, xy: np.ndarray, speed: np.ndarray, disc_radius: float
) -> GuidancePath:
    """A guidance path from planned positions (N+1, 2) and speeds, classified and scored like
    the family's."""
    s, d = _frenet(cycle, xy[:, 0], xy[:, 1])
    free = all(
        not np.any(
            np.hypot(xy[1:, 0] - pr.mu[1:, 0], xy[1:, 1] - pr.mu[1:, 1]) < pr.radius + disc_radius
        )
        for pr in cycle.predictions
    )
    v_ref = np.interp(s, cycle.s_ref, cycle.v_ref)
    cost = float(np.mean((speed - v_ref) ** 2) + 0.5 * np.mean(d**2))
    sig = classify(cycle, s, d, cycle.predictions)
    return GuidancePath(
        signature=sig,
        s=s,
        d=d,
        speed=np.asarray(speed, dtype=float),
        xy=xy,
        cost=cost,
        collision_free=free,
        label=signature_label(sig, cycle.predictions),
    )


def _bound(cycle: Cycle, name: str) -> np.ndarray:
    from . import spline

    w = cycle.window
    return spline.evaluate(w.knots, w.coeffs[name], cycle.s_ref, 0, "hold")


def guidance_paths(
    cycle: Cycle,
    cfg: CaMpcSettings,
    tcfg: TMpcSettings,
    disc_radius: float,
    half_width: float,
    prefer: str | None = None,
    extra: tuple = (),
) -> list[GuidancePath]:
    """Up to `n_guided` homotopy-distinct, collision-free guidance paths, cheapest first (with no
    obstacle in the problem: the single cheapest path). The class `prefer` (last cycle's
    executed one) has its cost scaled by (1 - consistency_bonus) in the ranking, so that a
    tie (a box in the middle of a wide road) does not flip the manoeuvre every cycle. `extra`
    paths (last cycle's executed plan, `from_states`) compete with the family: the plan in
    execution stays a guidance path when the family's fixed lateral timing no longer fits."""
    best: dict[tuple, GuidancePath] = {}
    for c in list(extra) + candidates(cycle, cfg, tcfg, disc_radius, half_width):
        if not c.collision_free:
            continue
        if c.signature not in best or c.cost < best[c.signature].cost:
            best[c.signature] = c
    bonus = 1.0 - tcfg.consistency_bonus
    ranked = sorted(
        best.values(), key=lambda g: (g.cost * (bonus if g.label == prefer else 1.0), g.signature)
    )
    return ranked[: tcfg.n_guided]


def homotopy_params(path: GuidancePath, predictions, layout) -> np.ndarray:
    """(N+1, n_obstacles, 3) half-space parameters (n_x, n_y, c) of a guidance path."""
    h = layout.empty_homotopy()
    for j, pr in enumerate(predictions):
        if path.signature and path.signature[j] == "clear":
            continue
        diff = path.xy - pr.mu
        dist = np.hypot(diff[:, 0], diff[:, 1])
        ok = dist > 0.1
        nx = np.where(ok, diff[:, 0] / np.maximum(dist, 1e-9), 0.0)
        ny = np.where(ok, diff[:, 1] / np.maximum(dist, 1e-9), 0.0)
        h[:, j, 0] = nx
        h[:, j, 1] = ny
        h[:, j, 2] = np.where(ok, nx * pr.mu[:, 0] + ny * pr.mu[:, 1], -1.0)
    return h


def half_space_satisfied(xy: np.ndarray, h: np.ndarray, tol: float = 0.1) -> bool:
    """Whether positions (N+1, 2) keep every half-space of `h` (stages 1..N-1) within tol."""
    vals = h[:, :, 0] * xy[:, 0:1] + h[:, :, 1] * xy[:, 1:2] - h[:, :, 2]
    return bool(np.all(vals[1:-1] >= -tol))


__all__ = [
    "GuidancePath",
    "candidates",
    "classify",
    "classify_many",
    "guidance_paths",
    "homotopy_params",
    "half_space_satisfied",
]
