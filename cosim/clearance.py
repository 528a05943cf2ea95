"""Clearances of an ego to everything around it, and geometric collisions (footprint overlaps).

Exact polygon distances (shapely) are computed only for the candidates that bounding circles
cannot rule out (`geometry.candidate_mask`), so the cost stays flat with traffic. An overlap
starts a collision episode, reported once, that ends when the footprints separate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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


class ClearanceMonitor:
    """Measures clearances per ego and step; built once per run over the static objects."""

    def __init__(self, statics: tuple[StaticObject, ...]) -> None:
        self.statics = statics
        self._geoms = static_geometries(statics)
        self._xy = (np.array([o.x for o in statics]), np.array([o.y for o in statics]))
        self._radius = np.array(
            [
                max(math.hypot(px - o.x, py - o.y) for px, py in o.shape) if o.shape else o.radius
                for o in statics
            ]
        )
        self._overlaps: set[tuple[str, str, bool]] = set()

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
