"""Criticality measures of an ego against the road users around it, from footprints.

- TTC (time to collision): every road user keeps its speed along its current heading (no
  rotation); the two footprints A, B first touch at the smallest t >= 0 with
  (v_B - v_A) t in the Minkowski difference A - B (a convex polygon of up to 8 corners). That is
  a ray cast from the origin, done for all candidates at once with shapely.
- THW (time headway): the footprint gap to the leader (the nearest road user ahead whose heading
  is within 45 degrees and whose footprint overlaps the ego's lateral band) over the ego's speed.
- DRAC (deceleration rate to avoid a crash): the relative deceleration that brings the closing
  speed |v_B - v_A| to zero in the distance left to contact, |v_B - v_A| / (2 TTC).
- Deceleration to stop before a VRU's path: v^2 / (2 s) with s the ego front's distance along
  its heading to the band a moving pedestrian or cyclist sweeps, for VRUs on or walking towards
  the ego's path.
- PET (post-encroachment time) at conflict areas (zebra crossings cut into 2 m cells along
  the walking direction, the overlaps of junction-internal lanes of different connections:
  crossing and merging paths): the time between one
  road user's footprint leaving an area and another's entering it, sampled every step.
- Closest approach to each VRU: the smallest footprint clearance, when, per ego and VRU.

All positions in net coordinates [m], speeds [m/s], times [s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.strtree import STRtree

from planners.vehicle.footprint import footprint_corners

TTC_HORIZON = 10.0
"""Largest TTC looked for [s]; beyond it the TTC is inf (no conflict)."""
TTC_THRESHOLD = 1.5
"""Default threshold of the time spent under a critical TTC [s] (`[sim] ttc_threshold`)."""
LEADER_MAX_ANGLE = math.pi / 4
"""A leader's heading is within this of the ego's [rad]."""
VRU_MIN_SPEED = 0.2
"""VRUs slower than this have no path to stop before [m/s]."""
VRU_MIN_SIN = 0.3
"""VRU paths within asin(0.3) ~ 17 degrees of the ego's heading are not crossing paths."""
VRU_PATH_RANGE = 100.0
"""VRU paths further ahead than this are ignored [m]."""
CLOSEST_RANGE = 50.0
"""Closest approach per VRU is tracked within this centre distance [m]."""


def corners(cx, cy, heading, length, width) -> np.ndarray:
    """Footprint corners, shape (n, 4, 2) [m]."""
    px, py = footprint_corners(cx, cy, heading, length, width)
    return np.stack([np.atleast_2d(px), np.atleast_2d(py)], axis=-1)


def ttc_footprints(
    ego: np.ndarray,
    v_ego: np.ndarray,
    others: np.ndarray,
    v_others: np.ndarray,
    horizon=TTC_HORIZON,
) -> np.ndarray:
    """TTC [s] of the ego footprint `ego` (4, 2) moving at `v_ego` (2,) [m/s] against each of
    `others` (n, k, 2: k corners each, a convex outline) moving at `v_others` (n, 2): 0 where
    they overlap now, inf where they do not touch within `horizon`."""
    n = len(others)
    if n == 0:
        return np.empty(0)
    diff = (ego[None, :, None, :] - others[:, None, :, :]).reshape(n, -1, 2)
    hull = shapely.convex_hull(shapely.multipoints(diff))
    w = v_others - v_ego[None, :]
    speed = np.hypot(w[:, 0], w[:, 1])
    inside = shapely.intersects_xy(hull, 0.0, 0.0)
    rays = shapely.linestrings(np.stack([np.zeros_like(w), w * horizon], axis=1))
    hit = shapely.intersection(rays, hull)
    dist = shapely.distance(shapely.points(np.zeros((n, 2))), hit)
    with np.errstate(divide="ignore", invalid="ignore"):
        ttc = np.where(np.isfinite(dist) & (speed > 1e-9), dist / speed, np.inf)
    return np.where(inside, 0.0, ttc)


def drac(v_ego: np.ndarray, v_other: np.ndarray, ttc: float) -> float:
    """Relative deceleration to avoid contact [m/s^2]: closing speed / (2 TTC); 0 when there
    is no conflict (TTC inf), inf when in contact (TTC 0)."""
    if not math.isfinite(ttc):
        return 0.0
    closing = float(np.hypot(*(np.asarray(v_other) - np.asarray(v_ego))))
    return math.inf if ttc <= 0.0 else closing / (2.0 * ttc)


def headway(
    cx, cy, heading, length, width, speed, ox, oy, oheading, olength, owidth
) -> tuple[float, int]:
    """(THW [s], index of the leader among the others, -1: none) of an ego (footprint centre,
    heading, size, speed) against others given as arrays."""
    if len(ox) == 0 or speed <= 0.1:
        return math.inf, -1
    c, s = math.cos(heading), math.sin(heading)
    dx, dy = ox - cx, oy - cy
    lon, lat = dx * c + dy * s, -dx * s + dy * c
    dpsi = np.abs(np.angle(np.exp(1j * (oheading - heading))))
    gap = lon - 0.5 * (length + olength)
    lead = (lon > 0) & (np.abs(lat) < 0.5 * (width + owidth)) & (dpsi < LEADER_MAX_ANGLE)
    if not lead.any():
        return math.inf, -1
    i = int(np.flatnonzero(lead)[np.argmin(gap[lead])])
    return max(float(gap[i]), 0.0) / speed, i


def decel_to_vru_path(
    fx, fy, heading, width, speed, vx, vy, vheading, vspeed, vwidth
) -> np.ndarray:
    """Deceleration the ego (front bumper (fx, fy), heading, width, speed) needs to stop before
    the path band of each VRU (position, heading, speed, width) [m/s^2]; 0 for VRUs that stand,
    walk parallel, walk away from the ego's path, or whose path is behind the front."""
    out = np.zeros(len(vx))
    if len(vx) == 0 or speed <= 0.0:
        return out
    c, s = math.cos(heading), math.sin(heading)
    dx, dy = vx - fx, vy - fy
    lon, lat = dx * c + dy * s, -dx * s + dy * c
    rel = vheading - heading
    sin_a = np.sin(rel)
    lat_rate = vspeed * sin_a
    towards = (np.abs(lat) < 0.5 * (width + vwidth)) | (lat * lat_rate < 0)
    ok = (vspeed > VRU_MIN_SPEED) & (np.abs(sin_a) > VRU_MIN_SIN) & towards
    with np.errstate(divide="ignore", invalid="ignore"):
        # where the VRU's line crosses the ego's centreline, ahead of the front
        cross = lon - lat * np.cos(rel) / sin_a
        stop = cross - 0.5 * vwidth / np.abs(sin_a)
        a = speed**2 / (2.0 * stop)
    ok &= (stop > 0) & (stop < VRU_PATH_RANGE)
    out[ok] = a[ok]
    return out


def pet_of_intervals(mine: list[tuple[float, float]], theirs: list[tuple[float, float]]) -> float:
    """Smallest post-encroachment time between two road users' occupancy intervals [t_in, t_out]
    of one area [s] (0 when they occupy it at once; inf without intervals)."""
    best = math.inf
    for a0, a1 in mine:
        for b0, b1 in theirs:
            if b0 <= a1 and a0 <= b1:
                return 0.0
            best = min(best, b0 - a1 if b0 > a1 else a0 - b1)
    return best


CROSSING_CELL = 2.0
"""A zebra crossing is cut into cells this long along its centreline [m]: a car and a
pedestrian on different halves of the stripes do not conflict (PET 0 on the whole crossing)."""


def crossing_cells(lane_id: str, centreline, polygon) -> list[tuple[str, shapely.Geometry]]:
    """The cells of one crossing, (f"{lane_id}#{i}", polygon), in walking order."""
    from shapely.ops import substring

    n = max(int(math.ceil(centreline.length / CROSSING_CELL)), 1)
    step = centreline.length / n
    out = []
    for i in range(n):
        piece = substring(centreline, i * step, (i + 1) * step)
        cell = polygon.intersection(piece.buffer(50.0, cap_style="flat"))
        if not cell.is_empty and cell.area > 0.0:
            out.append((f"{lane_id}#{i}", cell))
    return out


def conflict_areas(network) -> list[tuple[str, shapely.Geometry]]:
    """Conflict areas of a road network: its zebra crossings and the overlaps (> 1 m^2) of the
    junction-internal lanes of different incoming lanes of one junction (crossing and merging
    paths). (id, polygon) pairs, in a fixed order."""
    if network is None:
        return []
    lanes = sorted(network.lanes.values(), key=lambda ln: ln.id)
    areas = []
    for ln in lanes:
        if ln.function == "crossing":
            areas += crossing_cells(ln.id, ln.centerline, ln.polygon)
    internal = [ln for ln in lanes if ln.function == "internal"]
    if internal:
        tree = STRtree([ln.polygon for ln in internal])
        a_idx, b_idx = tree.query([ln.polygon for ln in internal], predicate="intersects")
        for i, j in zip(a_idx.tolist(), b_idx.tolist()):
            a, b = internal[i], internal[j]
            if i >= j or a.id.split("_")[0] != b.id.split("_")[0] or a.edge_id == b.edge_id:
                continue
            ca, cb = a.centerline.coords, b.centerline.coords
            if math.dist(ca[0], cb[0]) < 0.5:  # same start: a fork, not a conflict
                continue
            zone = a.polygon.intersection(b.polygon)
            if zone.area > 1.0:
                areas.append((f"{a.id}|{b.id}", zone))
    return areas


@dataclass
class Occupancy:
    """Who occupied each conflict area when: (area, road user) -> [t_in, t_out] intervals."""

    areas: list[tuple[str, shapely.Geometry]]
    dt: float = 0.05
    intervals: dict[tuple[int, str], list[list[float]]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._tree = STRtree([g for _, g in self.areas]) if self.areas else None

    def observe(self, t: float, ids: list[str], polys: np.ndarray) -> None:
        """Record which of `ids` (footprints `polys`) occupy an area at time t."""
        if self._tree is None or not len(ids):
            return
        user_idx, area_idx = self._tree.query(polys, predicate="intersects")
        for u, a in zip(user_idx.tolist(), area_idx.tolist()):
            ivs = self.intervals.setdefault((a, ids[u]), [])
            if ivs and t - ivs[-1][1] <= 1.5 * self.dt:
                ivs[-1][1] = t
            elif not ivs or ivs[-1][1] != t:
                ivs.append([t, t])

    def pet(self, user: str) -> tuple[float, str, str]:
        """(smallest PET of `user` against any other road user [s], area id, other id)."""
        best = (math.inf, "", "")
        by_area: dict[int, list[tuple[str, list]]] = {}
        for (a, u), ivs in self.intervals.items():
            by_area.setdefault(a, []).append((u, ivs))
        for a, users in sorted(by_area.items()):
            mine = [tuple(iv) for u, ivs in users if u == user for iv in ivs]
            if not mine:
                continue
            for u, ivs in sorted(users, key=lambda x: x[0]):
                if u == user:
                    continue
                p = pet_of_intervals(mine, [tuple(iv) for iv in ivs])
                if p < best[0]:
                    best = (p, self.areas[a][0], u)
        return best


@dataclass(frozen=True)
class Criticality:
    """One ego's criticality at one instant."""

    ttc: float
    """Smallest TTC to any road user or static obstacle [s] (inf: none within the horizon)."""
    ttc_other: str
    """Id of that road user or obstacle ("" none)."""
    thw: float
    """Time headway to the leader [s] (inf: no leader)."""
    drac: float
    """Relative deceleration to avoid the TTC conflict [m/s^2] (0: none)."""
    decel_vru: float
    """Deceleration needed to stop before the path of a VRU [m/s^2] (0: none)."""


AUDIT_PERIOD = 0.5
"""Predictions for the chance-constraint audit are made every this long [s] ..."""
AUDIT_TAUS = (0.5, 1.0, 1.5, 2.0)
"""... and checked this far ahead [s] (multiples of the audit period)."""
AUDIT_RANGE = 60.0
"""Road users within this centre distance of an ego are audited [m]."""


@dataclass
class PredictionAudit:
    """Constant-velocity predictions of the road users near each ego, made every AUDIT_PERIOD
    from ground truth (what an in-process planner's request holds), and where each road user
    really was AUDIT_TAUS later. `samples[ego]` rows: (tau [s], distance to the ego at the
    prediction [m], moving (speed > 0.2 m/s), unit heading cx, cy, error ex, ey = realised -
    predicted [m], unit direction ax, ay from the prediction to the ego's footprint centre at
    t + tau)."""

    pending: dict[float, list] = field(default_factory=dict)
    samples: dict[str, list[tuple[float, ...]]] = field(default_factory=dict)

    def observe(self, ego: str, t: float, cx: float, cy: float, snap) -> None:
        a = snap.actors
        due = self.pending.pop(round(t, 6), [])
        if due and a.ids:
            where = {i: k for k, i in enumerate(a.ids)}
            rest = []
            for row in due:
                if row[0] != ego:
                    rest.append(row)
                    continue
                _, oid, tau, dist, moving, hx, hy, px, py = row
                k = where.get(oid)
                if k is None:
                    continue
                d = np.array([cx - px, cy - py])
                n = float(np.hypot(*d))
                ax, ay = (d / n) if n > 1e-9 else (1.0, 0.0)
                self.samples.setdefault(ego, []).append(
                    (tau, dist, moving, hx, hy, float(a.x[k] - px), float(a.y[k] - py), ax, ay)
                )
            if rest:
                self.pending.setdefault(round(t, 6), []).extend(rest)
        k_step = t / AUDIT_PERIOD
        if not a.ids or abs(k_step - round(k_step)) > 1e-6:
            return
        dist = np.hypot(a.x - cx, a.y - cy)
        for k in np.flatnonzero(dist < AUDIT_RANGE).tolist():
            if a.ids[k] == ego:
                continue
            h = float(a.heading[k])
            vx, vy = float(a.speed[k]) * math.cos(h), float(a.speed[k]) * math.sin(h)
            for tau in AUDIT_TAUS:
                self.pending.setdefault(round(t + tau, 6), []).append(
                    (ego, a.ids[k], tau, float(dist[k]), float(a.speed[k]) > 0.2,
                     math.cos(h), math.sin(h), float(a.x[k]) + vx * tau, float(a.y[k]) + vy * tau)
                )  # fmt: skip


CHI2_2_95 = 5.991464547107979
"""chi-squared quantile, 2 degrees of freedom, p = 0.95 (eq. 5.11; planners.mpcc)."""


def audit_mpcc(samples, pos_var: float, pos_var_per_m: float, p: float = 0.95) -> dict:
    """The MPCC's kept-clear region (eq. 5.11): the predicted centre's disc of radius
    sqrt(chi2_2(p) var), var = pos_var + pos_var_per_m * distance [m^2]; the share of realised
    positions outside it against the declared 1 - p."""
    if not samples:
        return {"declared_risk": round(1.0 - p, 12), "samples": 0, "outside_rate": None}
    s = np.asarray(samples, dtype=float)
    var = pos_var + pos_var_per_m * s[:, 1]
    out = np.hypot(s[:, 5], s[:, 6]) > np.sqrt(CHI2_2_95 * var)
    return {
        "declared_risk": round(1.0 - p, 12),
        "samples": int(len(s)),
        "outside_rate": float(out.mean()),
    }


def audit_ca_mpc(
    samples,
    epsilon: float,
    sigma_speed: float,
    sigma_along: float,
    sigma_max: float,
    sigma_along_max: float,
    sigma_pos_min: float,
) -> dict:
    """The CA-MPC's chance constraint (eq. 2.7): along the unit normal a from the prediction to
    the car, the obstacle stays within erfinv(1 - 2 epsilon) sqrt(2 a' Sigma a) of its
    predicted centre with probability 1 - epsilon, Sigma the constant-velocity prediction's
    covariance (`planners.ca_mpc.predict`, from a track of variance sigma_pos_min^2). The share
    of realised positions beyond that bound towards the car against the declared epsilon."""
    from scipy.special import erfinv

    if not samples:
        return {"declared_risk": epsilon, "samples": 0, "outside_rate": None}
    s = np.asarray(samples, dtype=float)
    tau, moving, c, sn, ex, ey, ax, ay = (s[:, i] for i in (0, 2, 3, 4, 5, 6, 7, 8))
    cross = np.minimum((sigma_speed * tau) ** 2, sigma_max**2)
    along = np.where(moving > 0, np.minimum((sigma_along * tau) ** 2, sigma_along_max**2), cross)
    c = np.where(moving > 0, c, 1.0)
    sn = np.where(moving > 0, sn, 0.0)
    v0 = sigma_pos_min**2
    sxx = v0 + along * c * c + cross * sn * sn
    syy = v0 + along * sn * sn + cross * c * c
    sxy = (along - cross) * c * sn
    quad = ax * ax * sxx + 2 * ax * ay * sxy + ay * ay * syy
    bound = float(erfinv(1.0 - 2.0 * epsilon)) * np.sqrt(2.0 * quad)
    out = ax * ex + ay * ey > bound
    return {"declared_risk": epsilon, "samples": int(len(s)), "outside_rate": float(out.mean())}


def chance_audit(planner: str, options: dict, samples) -> dict | None:
    """The chance-constraint audit of an ego's planner from its `PredictionAudit` samples:
    {"planner", "declared_risk", "samples", "outside", "outside_rate"}; None for planners that
    declare no risk. The settings are the planner's defaults with the ego's planner options."""
    if planner == "mpcc":
        from planners.mpcc_settings import MpccSettings

        s = _settings(MpccSettings, options)
        out = audit_mpcc(samples, s.pos_var, s.pos_var_per_m)
    elif planner in ("ca-mpc", "t-mpc"):
        from planners.ca_mpc.settings import CaMpcSettings

        s = _settings(CaMpcSettings, options)
        out = audit_ca_mpc(
            samples, s.epsilon, s.sigma_speed, s.sigma_along, s.sigma_max,
            s.sigma_along_max, s.sigma_pos_min,
        )  # fmt: skip
    else:
        return None
    n, rate = out["samples"], out["outside_rate"]
    return {"planner": planner, **out, "outside": 0 if rate is None else int(round(rate * n))}


def _settings(cls, options: dict):
    import dataclasses

    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: v for k, v in (options or {}).items() if k in names})
