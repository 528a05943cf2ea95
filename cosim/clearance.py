"""Clearances of an ego to everything around it, and geometric collisions (footprint overlaps).

Exact polygon distances (shapely) are computed only for the candidates that bounding circles
cannot rule out (`geometry.candidate_mask`), so the cost stays flat with traffic. An overlap
starts a collision episode, reported once, that ends when the footprints separate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from . import criticality as crit
from .area_filter import NearAreas
from .chance_audit import ChanceAudit
from .geometry import bounding_radius, candidate_mask, clearances, rectangles, static_geometries
from .world import StaticObject, WorldSnapshot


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


class ClearanceMonitor:
    """Measures clearances per ego and step; built once per run over the static objects."""

    def __init__(
        self,
        statics: tuple[StaticObject, ...],
        areas=(),
        dt: float = 0.05,
        planners=None,
        vru_margin: float = crit.VRU_CONFLICT_MARGIN,
    ) -> None:
        """:param areas: conflict areas for PET, (id, polygon) (`criticality.conflict_areas`)
        :param dt: the step [s] (occupancy samples closer than 1.5 dt are one interval)
        :param planners: ego id -> (planner, options), for the chance-constraint audit
        :param vru_margin: the predicted PET under which a VRU is in conflict for `decel_vru`
            ([sim] vru_conflict_margin) [s]"""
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
        self.occupancy = crit.Occupancy(list(areas), dt)
        self._near_areas = NearAreas(g for _, g in areas)
        self._occupancy_t: float | None = None
        self.audit = ChanceAudit(dict(planners or {}))
        """The planners' beliefs against realised positions (`cosim.chance_audit`)."""
        self.vru_closest: dict[str, dict[str, tuple[float, float]]] = {}
        """ego -> VRU id -> (smallest footprint clearance [m], time [s])."""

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
            k = np.flatnonzero(self._near_areas(a.x, a.y, bounding_radius(a.length, a.width)))
            self.occupancy.observe(
                t, [a.ids[i] for i in k.tolist()],
                rectangles(a.x[k], a.y[k], a.heading[k], a.length[k], a.width[k]),
            )  # fmt: skip
        poly = rectangles(cx, cy, heading, length, width)
        self.occupancy.observe(t, [ego], poly)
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
