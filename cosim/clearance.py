"""Clearances of an ego to everything around it, and geometric collisions (footprint overlaps).

Exact polygon distances (shapely) are computed only for the candidates that bounding circles
cannot rule out (`geometry.candidate_mask`), so the cost stays flat with traffic. An overlap
starts a collision episode, reported once, that ends when the footprints separate.

`ClearanceMonitor.assess_all` gives the clearances and criticality of all active egos in one
call (issue 17; `assess` of one): the road users' footprints (corners, polygons), bounding radii
and velocities are built once per snapshot and shared by every ego, the clearance, TTC, DRAC,
decel_vru and occupancy code; the range tests of every ego-road user pair are arrays, and the
exact geometry runs once over all egos' candidate pairs. The results are bit for bit those of
`measure` then `criticality` per ego, which stay as the reference (`LEGACY`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from planners.vehicle.footprint import footprint_corners

from . import criticality as crit
from .area_filter import NearAreas
from .chance_audit import ChanceAudit
from .geometry import (
    bounding_radius,
    candidate_mask,
    clearances,
    clearances_pairs,
    rectangles,
    static_geometries,
)
from .world import StaticObject, WorldSnapshot

LEGACY = False
"""True: `cosim.cycle` measures each ego with `measure` then `criticality`, every footprint and
mask built again per ego and per call (the code before `assess`; the reference tests and
bench_scale compare with)."""


@dataclass(frozen=True)
class Clearance:
    """What one ego's footprint is near at one instant."""

    nearest: float
    """Clearance to the nearest road user or static obstacle [m] (inf: none)."""
    nearest_id: str
    vru: float
    """Clearance to the nearest pedestrian or cyclist [m] (inf: none)."""
    new_overlaps: tuple[tuple[str, str], ...]
    """(id, "road user" | "static obstacle") of each overlap that started now."""


def _hull_corners(geom) -> np.ndarray:
    """The corners of a geometry's convex hull, in order (k, 2): what `ttc_footprints` takes of
    a static object (a degenerate hull, a segment or a point, gives its 2 or 1 points)."""
    hull = shapely.convex_hull(geom)
    if hull.geom_type == "Polygon":
        return np.asarray(hull.exterior.coords)[:-1]
    return np.asarray(hull.coords)


class _Shared:
    """The road users of one snapshot as every ego's measures need them, built once: closed
    footprint rings (n, 5, 2) by `footprint_corners` (the first 4 corners are `corners`', the
    ring is `rectangles`'), bounding radii, velocities, and the polygons, each built the first
    time a measure asks for it."""

    __slots__ = ("snap", "ring", "radius", "v", "_polys", "_built")

    def __init__(self, snap: WorldSnapshot) -> None:
        a = snap.actors
        self.snap = snap
        px, py = footprint_corners(a.x, a.y, a.heading, a.length, a.width, closed=True)
        self.ring = np.stack([px, py], axis=-1)
        self.radius = bounding_radius(a.length, a.width)
        self.v = np.stack([a.speed * np.cos(a.heading), a.speed * np.sin(a.heading)], axis=-1)
        self._polys = np.empty(len(a.ids), dtype=object)
        self._built = np.zeros(len(a.ids), dtype=bool)

    def polys(self, k: np.ndarray) -> np.ndarray:
        """The footprint polygons of road users `k` (indices; repeats allowed)."""
        missing = np.unique(k[~self._built[k]])
        if missing.size:
            self._polys[missing] = shapely.polygons(self.ring[missing])
            self._built[missing] = True
        return self._polys[k]


class ClearanceMonitor:
    """Measures clearances per ego and step; built once per run over the static objects."""

    def __init__(
        self,
        statics: tuple[StaticObject, ...],
        areas=(),
        dt: float = 0.05,
        planners=None,
        vru_margin: float = crit.VRU_CONFLICT_MARGIN,
        watch=None,
    ) -> None:
        """:param areas: conflict areas for PET, (id, polygon) (`criticality.conflict_areas`)
        :param dt: the step [s] (occupancy samples closer than 1.5 dt are one interval)
        :param planners: ego id -> (planner, options), for the chance-constraint audit
        :param vru_margin: the predicted PET under which a VRU is in conflict for `decel_vru`
            ([sim] vru_conflict_margin) [s]
        :param watch: indices of the areas every road user is observed in for PET (None: all;
            `criticality.route_watch`: those along the egos' routes); the egos in all"""
        self.statics = statics
        self.vru_margin = vru_margin
        self._geoms = static_geometries(statics)
        self._xy = (np.array([o.x for o in statics]), np.array([o.y for o in statics]))
        self._radius = np.array(
            [
                max(math.hypot(px - o.x, py - o.y) for px, py in o.shape) if o.shape else o.radius
                for o in statics
            ]
        )
        self._overlaps: set[tuple[str, str, bool]] = set()
        verts = [_hull_corners(g) for g in self._geoms]
        k = max((len(v) for v in verts), default=0)
        self._static_verts = np.array(
            [np.vstack([v, np.repeat(v[-1:], k - len(v), axis=0)]) for v in verts]
        ).reshape(len(verts), k, 2)
        self.occupancy = crit.Occupancy(list(areas), dt, watch)
        self._near_areas = NearAreas(self.occupancy.watched_geometries())
        self._near_version = self.occupancy.version
        self._occupancy_t: float | None = None
        self.audit = ChanceAudit(dict(planners or {}))
        """The planners' beliefs against realised positions (`cosim.chance_audit`)."""
        self.vru_closest: dict[str, dict[str, tuple[float, float]]] = {}
        """ego -> VRU id -> (smallest footprint clearance [m], time [s])."""
        self._shared: _Shared | None = None

    def _of(self, snap: WorldSnapshot) -> _Shared:
        """The snapshot's shared footprints (built on its first ego)."""
        if self._shared is None or self._shared.snap is not snap:
            self._shared = _Shared(snap)
        return self._shared

    def _observe_all(self, t: float, a, polys) -> None:
        """Every road user once per step into the conflict-area occupancy (the egos as SUMO
        places them; each ego's own footprint adds to the same intervals); `polys(k)` gives
        the footprints of road users k."""
        if self._occupancy_t != t and a.ids:
            self._occupancy_t = t
            k = np.flatnonzero(self._near(a.x, a.y, bounding_radius(a.length, a.width)))
            self.occupancy.observe(t, [a.ids[i] for i in k.tolist()], polys(k))

    def _near(self, x, y, r) -> np.ndarray:
        """`NearAreas` of the watched areas (rebuilt when an ego's entry watches one more)."""
        if self._near_version != self.occupancy.version:
            self._near_areas = NearAreas(self.occupancy.watched_geometries())
            self._near_version = self.occupancy.version
        return self._near_areas(x, y, r)

    def assess(
        self,
        ego: str,
        t: float,
        cx: float,
        cy: float,
        heading: float,
        speed: float,
        length: float,
        width: float,
        front: tuple[float, float],
        snap: WorldSnapshot,
    ) -> tuple[Clearance, crit.Criticality]:
        """`measure` and `criticality` of one ego-step at once (the same arguments, the same
        results and records, bit for bit), from the snapshot's shared footprints."""
        ((clear, k),) = self.assess_all(
            t, [(ego, cx, cy, heading, speed, length, width, front)], snap
        )
        return clear, k

    def assess_all(self, t: float, egos, snap: WorldSnapshot):
        """`assess` of several egos at time t in one pass: `egos` holds (ego, cx, cy, heading,
        speed, length, width, front) each; one (Clearance, Criticality) per ego, in order.
        Every ego-road user pair's distance, bounding-circle and TTC range test is one array
        operation over all egos; the exact geometry (clearances, TTC) runs once over the
        candidate pairs of all egos. The same values and records as one `measure` then
        `criticality` per ego, in order."""
        a = snap.actors
        n, E = len(a.ids), len(egos)
        if E == 0:
            return []
        names = [e[0] for e in egos]
        cx, cy, hd, sp, ln, wd = (np.array([e[q] for e in egos], dtype=float) for q in range(1, 7))
        ring = np.stack(footprint_corners(cx, cy, hd, ln, wd, closed=True), axis=-1)
        poly = shapely.polygons(ring)
        mine = ring[:, :4]
        r_ego = bounding_radius(ln, wd)
        v_ego = np.array([[e[4] * math.cos(e[3]), e[4] * math.sin(e[3])] for e in egos])
        nearest = [math.inf] * E
        nearest_id = [""] * E
        vru_clear = [math.inf] * E
        started: list[list[tuple[str, str]]] = [[] for _ in range(E)]
        ttc, other, rel = [math.inf] * E, [""] * E, [np.zeros(2) for _ in range(E)]
        thw, decel_vru = [math.inf] * E, [0.0] * E
        if n:
            sh = self._of(snap)
            self._observe_all(t, a, sh.polys)
        self.occupancy.observe(t, names, poly, everywhere=True)
        for e in egos:
            self.audit.observe_ego(e[0], t, e[1], e[2], snap)
        others = np.ones((E, n), dtype=bool)
        for q, name in enumerate(names):
            try:
                others[q, a.ids.index(name)] = False
            except ValueError:
                pass
        if n:
            centre = np.hypot(a.x[None, :] - cx[:, None], a.y[None, :] - cy[:, None])
            lower = centre - r_ego[:, None] - sh.radius[None, :]
            is_vru = a.is_vru
            # clearances: the bounding-circle candidates, all road users then the VRUs
            for vru_only in (False, True):
                sel = others & is_vru[None, :] if vru_only else others
                has = sel.any(axis=1)
                bound = np.maximum(np.where(sel, centre, np.inf).min(axis=1), 0.0)
                pe, pi = np.nonzero(sel & (lower <= bound[:, None]))
                dist = clearances_pairs(sh.polys(pi), poly[pe])
                cut = np.searchsorted(pe, np.arange(E + 1))
                for q in np.flatnonzero(has).tolist():
                    d, near = dist[cut[q] : cut[q + 1]], pi[cut[q] : cut[q + 1]]
                    m = int(np.argmin(d))
                    if vru_only:
                        vru_clear[q] = float(d[m])
                    else:
                        nearest[q], nearest_id[q] = float(d[m]), a.ids[near[m]]
                        ids = [a.ids[i] for i in near]
                        started[q] += self._episodes(names[q], ids, d, static=False)
            # TTC: the pairs that can close their gap within the horizon
            v = sh.v
            w = np.hypot(v[None, :, 0] - v_ego[:, None, 0], v[None, :, 1] - v_ego[:, None, 1])
            pe, pi = np.nonzero(others & (lower <= w * crit.TTC_HORIZON))
            tt = crit.ttc_pairs(mine[pe], v_ego[pe], sh.ring[pi, :4], v[pi])
            cut = np.searchsorted(pe, np.arange(E + 1))
            for q in range(E):
                if cut[q] < cut[q + 1]:
                    seg = tt[cut[q] : cut[q + 1]]
                    m = int(np.argmin(seg))
                    if math.isfinite(seg[m]):
                        j = pi[cut[q] + m]
                        ttc[q], other[q], rel[q] = float(seg[m]), a.ids[j], v[j]
            close_e, close_i = [], []
            for q, (_, x, y, heading, speed, length, width, front) in enumerate(egos):
                idx = np.flatnonzero(others[q])
                thw[q], _ = crit.headway(
                    x, y, heading, length, width, speed,
                    a.x[idx], a.y[idx], a.heading[idx], a.length[idx], a.width[idx],
                )  # fmt: skip
                vru = np.flatnonzero(others[q] & is_vru)
                if vru.size:
                    decel_vru[q] = float(
                        crit.decel_to_vru_path(
                            front[0], front[1], heading, width, length, speed,
                            a.x[vru], a.y[vru], a.heading[vru], a.speed[vru], a.width[vru],
                            self.vru_margin,
                        ).max()
                    )  # fmt: skip
                    close = vru[centre[q, vru] < crit.CLOSEST_RANGE]
                    close_e += [q] * close.size
                    close_i.append(close)
            if close_e:
                ci = np.concatenate(close_i)
                d = clearances_pairs(sh.polys(ci), poly[np.array(close_e)])
                for q, i, di in zip(close_e, ci.tolist(), d.tolist()):
                    book = self.vru_closest.setdefault(names[q], {})
                    if a.ids[i] not in book or di < book[a.ids[i]][0]:
                        book[a.ids[i]] = (di, t)
        if self._geoms.size:
            centre = np.hypot(
                self._xy[0][None, :] - cx[:, None], self._xy[1][None, :] - cy[:, None]
            )
            lower = centre - r_ego[:, None] - self._radius[None, :]
            bound = np.maximum(centre.min(axis=1), 0.0)
            pe, pi = np.nonzero(lower <= bound[:, None])
            dist = clearances_pairs(self._geoms[pi], poly[pe])
            cut = np.searchsorted(pe, np.arange(E + 1))
            for q in range(E):
                d, near = dist[cut[q] : cut[q + 1]], pi[cut[q] : cut[q + 1]]
                m = int(np.argmin(d))
                if d[m] < nearest[q]:
                    nearest[q], nearest_id[q] = float(d[m]), self.statics[near[m]].id
                ids = [self.statics[i].id for i in near]
                started[q] += self._episodes(names[q], ids, d, static=True)
            if self._static_verts.size:
                moving = (sp > 0.0)[:, None]
                pe, pi = np.nonzero(moving & (lower <= (sp * crit.TTC_HORIZON)[:, None]))
                tt = crit.ttc_pairs(
                    mine[pe], v_ego[pe], self._static_verts[pi], np.zeros((pi.size, 2))
                )
                cut = np.searchsorted(pe, np.arange(E + 1))
                for q in range(E):
                    if cut[q] < cut[q + 1]:
                        seg = tt[cut[q] : cut[q + 1]]
                        m = int(np.argmin(seg))
                        if seg[m] < ttc[q]:
                            j = pi[cut[q] + m]
                            ttc[q], other[q], rel[q] = (
                                float(seg[m]),
                                self.statics[j].id,
                                np.zeros(2),
                            )
        return [
            (
                Clearance(
                    nearest=nearest[q],
                    nearest_id=nearest_id[q],
                    vru=vru_clear[q],
                    new_overlaps=tuple(started[q]),
                ),
                crit.Criticality(
                    ttc=ttc[q],
                    ttc_other=other[q],
                    thw=thw[q],
                    drac=crit.drac(v_ego[q], rel[q], ttc[q]),
                    decel_vru=decel_vru[q],
                ),
            )
            for q in range(E)
        ]

    def criticality(
        self,
        ego: str,
        t: float,
        cx: float,
        cy: float,
        heading: float,
        speed: float,
        length: float,
        width: float,
        front: tuple[float, float],
        snap: WorldSnapshot,
    ) -> crit.Criticality:
        """TTC, THW, DRAC and the deceleration to stop before a VRU's path of the ego footprint
        (centre [m], heading [rad], speed [m/s] along it, size [m], front bumper [m]) in `snap`;
        records the conflict-area occupancy (PET) and the closest approach to each VRU."""
        a = snap.actors
        if self._occupancy_t != t and a.ids:
            self._occupancy_t = t
            # every road user once per step (the egos as SUMO places them; each ego's own
            # footprint below adds to the same intervals)
            k = np.flatnonzero(self._near(a.x, a.y, bounding_radius(a.length, a.width)))
            self.occupancy.observe(
                t, [a.ids[i] for i in k.tolist()],
                rectangles(a.x[k], a.y[k], a.heading[k], a.length[k], a.width[k]),
            )  # fmt: skip
        poly = rectangles(cx, cy, heading, length, width)
        self.occupancy.observe(t, [ego], poly, everywhere=True)
        self.audit.observe_ego(ego, t, cx, cy, snap)
        mine = crit.corners(cx, cy, heading, length, width)[0]
        v_ego = np.array([speed * math.cos(heading), speed * math.sin(heading)])
        r_ego = float(bounding_radius(length, width))
        ttc, other, rel = math.inf, "", np.zeros(2)
        thw, decel_vru = math.inf, 0.0
        if a.ids:
            sel = np.array([i != ego for i in a.ids])
            idx = np.flatnonzero(sel)
            v = np.stack([a.speed * np.cos(a.heading), a.speed * np.sin(a.heading)], axis=-1)
            w = np.hypot(*(v[idx] - v_ego).T)
            centre = np.hypot(a.x[idx] - cx, a.y[idx] - cy)
            r = bounding_radius(a.length[idx], a.width[idx])
            near = idx[centre - r_ego - r <= w * crit.TTC_HORIZON]
            if near.size:
                tt = crit.ttc_footprints(
                    mine,
                    v_ego,
                    crit.corners(
                        a.x[near], a.y[near], a.heading[near], a.length[near], a.width[near]
                    ),
                    v[near],
                )
                j = int(np.argmin(tt))
                if math.isfinite(tt[j]):
                    ttc, other, rel = float(tt[j]), a.ids[near[j]], v[near[j]]
            thw, _ = crit.headway(
                cx, cy, heading, length, width, speed,
                a.x[idx], a.y[idx], a.heading[idx], a.length[idx], a.width[idx],
            )  # fmt: skip
            vru = idx[a.is_vru[idx]]
            if vru.size:
                decel_vru = float(
                    crit.decel_to_vru_path(
                        front[0], front[1], heading, width, length, speed,
                        a.x[vru], a.y[vru], a.heading[vru], a.speed[vru], a.width[vru],
                        self.vru_margin,
                    ).max()
                )  # fmt: skip
                close = vru[np.hypot(a.x[vru] - cx, a.y[vru] - cy) < crit.CLOSEST_RANGE]
                if close.size:
                    d = clearances(
                        poly[0],
                        rectangles(
                            a.x[close], a.y[close], a.heading[close], a.length[close],
                            a.width[close],
                        ),
                    )  # fmt: skip
                    book = self.vru_closest.setdefault(ego, {})
                    for i, di in zip(close.tolist(), d.tolist()):
                        if a.ids[i] not in book or di < book[a.ids[i]][0]:
                            book[a.ids[i]] = (di, t)
        if self._static_verts.size and speed > 0.0:
            centre = np.hypot(self._xy[0] - cx, self._xy[1] - cy)
            near = np.flatnonzero(centre - r_ego - self._radius <= speed * crit.TTC_HORIZON)
            if near.size:
                tt = crit.ttc_footprints(
                    mine, v_ego, self._static_verts[near], np.zeros((near.size, 2))
                )
                j = int(np.argmin(tt))
                if tt[j] < ttc:
                    ttc, other, rel = float(tt[j]), self.statics[near[j]].id, np.zeros(2)
        return crit.Criticality(
            ttc=ttc,
            ttc_other=other,
            thw=thw,
            drac=crit.drac(v_ego, rel, ttc),
            decel_vru=decel_vru,
        )

    def measure(
        self,
        ego: str,
        cx: float,
        cy: float,
        heading: float,
        length: float,
        width: float,
        snap: WorldSnapshot,
    ) -> Clearance:
        """Clearances of the ego footprint (centre [m], heading [rad], size [m]) in `snap`."""
        poly = rectangles(cx, cy, heading, length, width)[0]
        r_ego = float(bounding_radius(length, width))
        nearest, nearest_id, vru = math.inf, "", math.inf
        started: list[tuple[str, str]] = []
        a = snap.actors
        if a.ids:
            others = np.array([i != ego for i in a.ids])
            r_all = bounding_radius(a.length, a.width)
            for vru_only in (False, True):
                sel = others & a.is_vru if vru_only else others
                if not sel.any():
                    continue
                idx = np.flatnonzero(sel)
                near = idx[candidate_mask(cx, cy, r_ego, a.x[idx], a.y[idx], r_all[idx])]
                dist = clearances(
                    poly,
                    rectangles(
                        a.x[near], a.y[near], a.heading[near], a.length[near], a.width[near]
                    ),
                )
                j = int(np.argmin(dist))
                if vru_only:
                    vru = float(dist[j])
                else:
                    nearest, nearest_id = float(dist[j]), a.ids[near[j]]
                    started += self._episodes(ego, [a.ids[i] for i in near], dist, static=False)
        if self._geoms.size:
            near = np.flatnonzero(
                candidate_mask(cx, cy, r_ego, self._xy[0], self._xy[1], self._radius)
            )
            dist = clearances(poly, self._geoms[near])
            j = int(np.argmin(dist))
            if dist[j] < nearest:
                nearest, nearest_id = float(dist[j]), self.statics[near[j]].id
            started += self._episodes(ego, [self.statics[i].id for i in near], dist, static=True)
        return Clearance(
            nearest=nearest, nearest_id=nearest_id, vru=vru, new_overlaps=tuple(started)
        )

    def _episodes(self, ego: str, ids, dist: np.ndarray, static: bool) -> list[tuple[str, str]]:
        """Overlaps that started now. `ids` must hold every object that can overlap the ego
        (the bounding-circle candidates): one missing from them does not overlap."""
        kind = "static obstacle" if static else "road user"
        now = {ids[i] for i in np.flatnonzero(dist <= 0.0)}
        started = [(o, kind) for o in sorted(now) if (ego, o, static) not in self._overlaps]
        self._overlaps = {p for p in self._overlaps if p[0] != ego or p[2] != static}
        self._overlaps |= {(ego, o, static) for o in now}
        return started
