"""Criticality measures of an ego against the road users around it, from footprints.

- TTC (time to collision): every road user keeps its speed along its current heading (no
  rotation); the two footprints A, B first touch at the smallest t >= 0 with
  (v_B - v_A) t in the Minkowski difference A - B (a convex polygon of up to 8 corners). That is
  a ray cast from the origin, done for all candidates at once with shapely.
- THW (time headway): the footprint gap to the leader (the nearest road user ahead whose heading
  is within 45 degrees and whose footprint overlaps the ego's lateral band) over the ego's speed.
- DRAC (deceleration rate to avoid a crash): the relative deceleration that brings the closing
  speed |v_B - v_A| to zero in the distance left to contact, |v_B - v_A| / (2 TTC).
- Deceleration to stop before a VRU's path (a required deceleration, DST with safety time 0):
  v^2 / (2 d) with d the ego front's distance along its heading to the zone where a moving
  pedestrian's or cyclist's path strip cuts the ego's, for VRUs in conflict in time too (their
  predicted post-encroachment time with the ego under VRU_CONFLICT_MARGIN), bounded by
  DECEL_UNAVOIDABLE (1 g: cannot stop before the path).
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

LEGACY = False
"""True: `headway` tests the heading of every road user and `Occupancy.observe` queries its
tree with the intersects predicate (the code before issue 17's loop-cost work; the reference
the tests and bench_scale compare with)."""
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
VRU_CONFLICT_MARGIN = 1.5
"""Time margin of a VRU conflict [s]: a VRU counts for `decel_to_vru_path` when its predicted
post-encroachment time with the ego (constant velocities) is below this. 1.5 s is the usual
PET threshold of a serious conflict and the default TTC threshold here; it also absorbs the
error of a constant-velocity walker (1.5 s at 1.3 m/s ~ 2 m, a half lane)."""
DECEL_UNAVOIDABLE = 9.81
"""Largest reported deceleration to stop before a VRU's path [m/s^2], 1 g: more than a
passenger car brakes (tyres on dry asphalt: mu ~ 1; emergency braking from ~6 m/s^2), so a value
at this bound means "cannot stop before the path" (unavoidable by braking), not a figure to
read (v^2 / (2 d) grows without bound as d -> 0)."""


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
    `others` (n, k, 2: k corners each, in order around a convex outline; a repeated corner is
    allowed) moving at `v_others` (n, 2): 0 where they overlap now, inf where they do not touch
    within `horizon`.

    The separating-axis test swept in time: two convex outlines overlap exactly when their
    projections overlap on the normal of every edge of either. On a normal n the other's
    projection moves at u = (v_other - v_ego) . n, so it overlaps the ego's in one interval of
    time (all of it, or none, when u = 0); the outlines are in contact in the intersection of
    those intervals, and the TTC is its start, clipped at 0, if it starts within the horizon.
    The same first contact as the ray from the origin along the relative velocity into the
    Minkowski difference ego - other (`ttc_footprints_hull`, the definition the tests compare
    with), in array operations only."""
    n = len(others)
    if n == 0:
        return np.empty(0)
    ego = np.broadcast_to(np.asarray(ego, dtype=float), (n, 4, 2))  # one ego for every pair
    v = np.broadcast_to(np.asarray(v_ego, dtype=float), (n, 2))
    return ttc_pairs(ego, v, others, v_others, horizon)


def ttc_pairs(
    egos: np.ndarray,
    v_egos: np.ndarray,
    others: np.ndarray,
    v_others: np.ndarray,
    horizon=TTC_HORIZON,
) -> np.ndarray:
    """`ttc_footprints` of n pairs at once, each its own ego: ego footprint `egos[m]` (n, 4, 2)
    moving at `v_egos[m]` (n, 2) against `others[m]` (n, k, 2) moving at `v_others[m]`; the
    same arithmetic element by element, so the same TTC bit for bit as one `ttc_footprints`
    call per ego (several egos' candidates in one call)."""
    n = len(others)
    if n == 0:
        return np.empty(0)
    ego = np.asarray(egos, dtype=float)
    others = np.asarray(others, dtype=float)
    k = others.shape[1]
    # every edge's normal (unnormalised), the ego's 4 then the other's k: axes (n, 4 + k, 2)
    edges = np.empty((n, 4 + k, 2))
    edges[:, :4] = ego[:, [1, 2, 3, 0]] - ego
    edges[:, 4:-1] = others[:, 1:] - others[:, :-1]
    edges[:, -1] = others[:, 0] - others[:, -1]
    nx, ny = edges[..., 1], -edges[..., 0]
    pe = nx[..., None] * ego[:, None, :, 0] + ny[..., None] * ego[:, None, :, 1]
    po = nx[..., None] * others[:, None, :, 0] + ny[..., None] * others[:, None, :, 1]
    w = np.asarray(v_others, dtype=float) - np.asarray(v_egos, dtype=float)
    return _first_contact(nx, ny, pe, po, w, horizon)


def _first_contact(nx, ny, pe, po, w, horizon) -> np.ndarray:
    """The swept separating-axis test of `ttc_footprints` from the axes (n, A), both outlines'
    projections on them (n, A, corners) and the relative velocities w (n, 2)."""
    u = nx * w[:, 0:1] + ny * w[:, 1:2]  # (n, A): how fast the other's projection moves
    lo_gap = pe.min(axis=2) - po.max(axis=2)  # its shift must lie in [lo_gap, hi_gap]
    hi_gap = pe.max(axis=2) - po.min(axis=2)
    still = u == 0.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t1, t2 = lo_gap / u, hi_gap / u
    t_lo, t_hi = np.minimum(t1, t2), np.maximum(t1, t2)
    if still.any():  # a projection that does not move: always overlapping, or never
        apart = still & ((lo_gap > 0.0) | (hi_gap < 0.0))
        t_lo[still], t_hi[still] = -np.inf, np.inf
        t_lo[apart], t_hi[apart] = np.inf, -np.inf
    enter, leave = t_lo.max(axis=1), t_hi.min(axis=1)
    touch = (enter <= leave) & (leave >= 0.0) & (enter <= horizon)
    return np.where(touch, np.maximum(enter, 0.0), np.inf)


def ttc_footprints_hull(ego, v_ego, others, v_others, horizon=TTC_HORIZON) -> np.ndarray:
    """`ttc_footprints` by geometry (shapely): the ray from the origin along the relative
    velocity (for `horizon`) into the convex hull of the corner differences ego - other (the
    Minkowski difference), its first point's distance over the relative speed. The reference
    the array version is tested against (and the code before it)."""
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
    with np.errstate(divide="ignore", invalid="ignore"):  # an empty hit: distance nan
        dist = shapely.distance(shapely.points(np.zeros((n, 2))), hit)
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
    if not LEGACY:  # the heading test only for the road users ahead in the band
        k = np.flatnonzero((lon > 0) & (np.abs(lat) < 0.5 * (width + owidth)))
        if k.size:
            k = k[np.abs(np.angle(np.exp(1j * (_at(oheading, k) - heading)))) < LEADER_MAX_ANGLE]
        if not k.size:
            return math.inf, -1
        gap = lon[k] - 0.5 * (length + _at(olength, k))
        m = int(np.argmin(gap))
        return max(float(gap[m]), 0.0) / speed, int(k[m])
    dpsi = np.abs(np.angle(np.exp(1j * (oheading - heading))))
    gap = lon - 0.5 * (length + olength)
    lead = (lon > 0) & (np.abs(lat) < 0.5 * (width + owidth)) & (dpsi < LEADER_MAX_ANGLE)
    if not lead.any():
        return math.inf, -1
    i = int(np.flatnonzero(lead)[np.argmin(gap[lead])])
    return max(float(gap[i]), 0.0) / speed, i


def _at(v, k: np.ndarray):
    """v[k] of a per-road-user array; a scalar (the same for all) as it is."""
    v = np.asarray(v, dtype=float)
    return v[k] if v.ndim else v


def decel_to_vru_path(
    fx, fy, heading, width, length, speed, vx, vy, vheading, vspeed, vwidth,
    margin=VRU_CONFLICT_MARGIN,
) -> np.ndarray:  # fmt: skip
    """Deceleration the ego (front bumper (fx, fy), heading, width, length, speed) needs to stop
    before the conflict zone of each VRU (position, heading, speed, width) [m/s^2], for VRUs in
    conflict with it in space and time; min(v^2 / (2 d), DECEL_UNAVOIDABLE).

    In the ego's frame (front at the origin, x along the heading) a VRU at (lon, lat) walks at
    angle a to the ego's heading, laterally at w = vspeed sin a. Its path strip (its width) cuts
    the ego's strip (the ego's width) in a parallelogram, the conflict zone, from
    d = c - vwidth / (2 |sin a|) - width |cot a| / 2 to d_far = c + (the same), with
    c = lon - lat cot a where its path crosses the ego's centreline. The ego at its current
    speed v occupies the zone in [d / v, (d_far + length) / v]; the VRU is in the ego's band
    |y| <= (width + vwidth) / 2 in [t_in, t_out]. The VRU counts when the zone is ahead of the
    front (0 < d < VRU_PATH_RANGE) and the two occupancies overlap or miss each other by less
    than `margin` (a predicted PET below it):
    t_in < (d_far + length) / v + margin and t_out > d / v - margin; then the result is
    v^2 / (2 d), bounded by DECEL_UNAVOIDABLE (a value at the bound: stopping before the zone
    is not possible). A VRU inside the band ahead of the front has t_in = 0.

    0 for VRUs that stand (speed <= VRU_MIN_SPEED), walk parallel (|sin a| <= VRU_MIN_SIN),
    walk away from the ego's path (outside the band, moving away: t_out <= 0), whose zone is
    behind the front or beyond VRU_PATH_RANGE, that will have left the band more than `margin`
    before the ego reaches the zone, or that reach it more than `margin` after the ego has
    left it; 0 at speed 0."""
    out = np.zeros(len(vx))
    if len(vx) == 0 or speed <= 0.0:
        return out
    c, s = math.cos(heading), math.sin(heading)
    dx, dy = vx - fx, vy - fy
    lon, lat = dx * c + dy * s, -dx * s + dy * c
    rel = vheading - heading
    sin_a, cos_a = np.sin(rel), np.cos(rel)
    w = vspeed * sin_a
    ok = (vspeed > VRU_MIN_SPEED) & (np.abs(sin_a) > VRU_MIN_SIN)
    half = 0.5 * (width + vwidth)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        cross = lon - lat * cos_a / sin_a
        depth = 0.5 * vwidth / np.abs(sin_a) + 0.5 * width * np.abs(cos_a / sin_a)
        near, far = cross - depth, cross + depth
        t1, t2 = (-half - lat) / w, (half - lat) / w
        t_in = np.maximum(np.minimum(t1, t2), 0.0)
        t_out = np.maximum(t1, t2)
        a = speed**2 / (2.0 * near)
        ok &= (near > 0) & (near < VRU_PATH_RANGE) & (t_out > 0)
        ok &= (t_in < (far + length) / speed + margin) & (t_out > near / speed - margin)
    out[ok] = np.minimum(a[ok], DECEL_UNAVOIDABLE)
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


WATCH_MARGIN = 15.0
"""`route_watch`: how far beyond its route's lanes and junctions an ego's footprint may reach
[m] (a car's half diagonal, a lane change and an evasive swerve to spare)."""


WATCH_ALL = False
"""`route_watch` gives None, every area watched for every road user (as before issue 17's
route watch; the same PET): bench_scale's baseline."""


def route_watch(areas, network, routes, margin: float = WATCH_MARGIN) -> np.ndarray | None:
    """Indices of the conflict `areas` within `margin` of the outline of any of the egos'
    `routes` (edge id sequences; `RoadNetwork.route_outline`): the areas whose occupancy PET
    can need. None (every area) without a network or a route."""
    if WATCH_ALL or network is None or not areas or not routes:
        return None
    outline = shapely.union_all([network.route_outline(r) for r in routes])
    near = shapely.dwithin(np.array([g for _, g in areas], dtype=object), outline, margin)
    return np.flatnonzero(near)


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
    """Who occupied each conflict area when: (area, road user) -> [t_in, t_out] intervals.

    `watched` (indices into `areas`; None: all) are the areas every road user is observed in;
    an ego (`observe(..., everywhere=True)`) is observed in all of them. PET is an ego's
    measure, so only the areas an ego can reach need the others' history: `route_watch` picks
    those along the egos' routes. An ego that enters an area outside them makes it watched from
    then on (`late`: area -> the time), as do the areas along a route given at run time
    (`watch`): PET there lacks the others' earlier occupancy, and `late_entries` counts such
    areas per road user."""

    areas: list[tuple[str, shapely.Geometry]]
    dt: float = 0.05
    watched: np.ndarray | None = None
    intervals: dict[tuple[int, str], list[list[float]]] = field(default_factory=dict)
    late: dict[int, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._tree = STRtree([g for _, g in self.areas]) if self.areas else None
        self._is_watched = np.ones(len(self.areas), dtype=bool)
        if self.watched is not None:
            self._is_watched[:] = False
            self._is_watched[np.asarray(self.watched, dtype=int)] = True
        self.version = 0
        """Counts the changes of the watched areas (`watched_geometries` to filter by)."""
        self._watch_tree()

    def _watch_tree(self) -> None:
        """The tree of the watched areas and its indices into `areas` (None: no area)."""
        idx = np.flatnonzero(self._is_watched)
        self._watched_idx = idx
        if idx.size == len(self.areas):
            self._wtree = self._tree
        else:
            self._wtree = STRtree([self.areas[i][1] for i in idx.tolist()]) if idx.size else None
        self.version += 1

    def watch(self, indices, t: float) -> None:
        """Watch the areas `indices` from time t (those not watched yet become `late`)."""
        new = sorted({int(a) for a in indices if not self._is_watched[a]})
        if new:
            for a in new:
                self._is_watched[a] = True
                self.late[a] = t
            self._watch_tree()

    def watched_geometries(self) -> list[shapely.Geometry]:
        """The geometries of the areas every road user is observed in."""
        return [self.areas[i][1] for i in self._watched_idx.tolist()]

    def observe(
        self, t: float, ids: list[str], polys: np.ndarray, everywhere: bool = False
    ) -> None:
        """Record which of `ids` (footprints `polys`) occupy an area at time t: the watched areas,
        or with `everywhere` (an ego) all of them, an unwatched one it enters watched from t."""
        if self._tree is None or not len(ids):
            return
        if everywhere:
            user_idx, area_idx = self._tree.query(polys, predicate="intersects")
            self.watch(area_idx.tolist(), t)
        elif self._wtree is None:
            return
        else:
            user_idx, area_idx = self._wtree.query(polys, predicate="intersects")
            if self._wtree is not self._tree:
                area_idx = self._watched_idx[area_idx]
        for u, a in zip(user_idx.tolist(), area_idx.tolist()):
            ivs = self.intervals.setdefault((a, ids[u]), [])
            if ivs and t - ivs[-1][1] <= 1.5 * self.dt:
                ivs[-1][1] = t
            elif not ivs or ivs[-1][1] != t:
                ivs.append([t, t])

    def late_entries(self, user: str) -> int:
        """How many of the areas `user` occupied were watched only from an ego's late entry."""
        return sum(1 for a in self.late if (a, user) in self.intervals)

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
