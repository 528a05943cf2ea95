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

from dataclasses import dataclass

import numpy as np

from hdmap.geometry import smoothstep

from .cycle import Cycle
from .predict import Prediction
from .settings import CaMpcSettings, TMpcSettings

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
    h = np.interp(sc, cycle.s_ref, cycle.heading_ref)
    extra = np.maximum(s - s_end, 0.0)
    x = np.interp(sc, cycle.s_ref, cycle.x_ref) + extra * np.cos(h) - d * np.sin(h)
    y = np.interp(sc, cycle.s_ref, cycle.y_ref) + extra * np.sin(h) + d * np.cos(h)
    return np.stack([x, y], axis=1)


def road_bounds(cycle: Cycle) -> tuple[float, float]:
    """(b_l, b_r): the narrowest corridor over the next 40 m [m]."""
    s0 = cycle.x_init[6]
    ahead = s0 + np.arange(0.0, 40.0, 2.0)
    return (
        float(np.min(np.interp(ahead, cycle.s_ref, _bound(cycle, "b_left")))),
        float(np.min(np.interp(ahead, cycle.s_ref, _bound(cycle, "b_right")))),
    )


def obstacles_frenet(cycle: Cycle, predictions) -> list[tuple[np.ndarray, np.ndarray]]:
    """(s, d) of each prediction's means on the reference (what `classify` needs of them)."""
    return [_frenet(cycle, pr.mu[:, 0], pr.mu[:, 1]) for pr in predictions]


def classify(
    cycle: Cycle, s: np.ndarray, d: np.ndarray, predictions, frenet=None, bounds=None
) -> tuple[str, ...]:
    """The homotopy class of the space-time path (s, d) per obstacle ("clear" for an obstacle
    that stays off the corridor over the horizon: no manoeuvre is about it). `frenet`
    (`obstacles_frenet`) and `bounds` (`road_bounds`) of this cycle, when given, are not
    computed again (the candidates of one cycle share them)."""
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


def candidates(
    cycle: Cycle, cfg: CaMpcSettings, tcfg: TMpcSettings, disc_radius: float, half_width: float
) -> list[GuidancePath]:
    """Every candidate path, classified and scored."""
    n, dt = cfg.horizon_steps, cfg.dt
    tau = dt * np.arange(n + 1)
    s0, d0, v0 = cycle.x_init[6], cycle.d0, cycle.x_init[3]
    b_l, b_r = road_bounds(cycle)
    offsets = sorted(
        {min(max(o, -b_r + half_width), b_l - half_width) for o in tcfg.lateral_offsets}
    )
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
    "guidance_paths",
    "homotopy_params",
    "half_space_satisfied",
]
