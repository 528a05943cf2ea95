"""The pedestrian crossings a route passes over, as arc-length intervals along its reference path.

A SUMO crossing (an edge of function ``crossing``, a zebra where pedestrians have priority) is a
lane whose surface is its centreline buffered by half its width (`hdmap.network.Lane.polygon`).
The route's centreline enters that surface at ``s_in`` and leaves it at ``s_out``; a planner
that yields to pedestrians stops its front bumper before ``s_in``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry import LineString, Point, Polygon

from .network import RoadNetwork
from .refpath import ReferencePath


@dataclass(frozen=True)
class RouteCrossing:
    """One crossing on a route."""

    lane_id: str
    """SUMO id of the crossing's lane, e.g. ``":C_c3_0"``."""
    s_in: float
    """Arc length along the route where its centreline enters the crossing's surface [m]."""
    s_out: float
    """... and where it leaves it [m]."""
    polygon: Polygon
    """The crossing's surface [m], net coordinates."""

    def outline(self) -> tuple[np.ndarray, np.ndarray]:
        """x and y of the surface's exterior vertices, without the closing repeat [m] (a surface
        in several parts, as a self-overlapping OSM crossing shape gives: its convex hull)."""
        poly = self.polygon
        if poly.geom_type != "Polygon":
            poly = poly.convex_hull
        if poly.is_empty or poly.geom_type != "Polygon":
            return np.empty(0), np.empty(0)
        xy = np.asarray(poly.exterior.coords, dtype=float)[:-1]
        return xy[:, 0], xy[:, 1]


def route_crossings(
    network: RoadNetwork, path: ReferencePath, ds: float = 0.25
) -> tuple[RouteCrossing, ...]:
    """The crossings whose surface the path's centreline (sampled every `ds` metres) passes
    over, in route order (a route over the same crossing twice lists it twice).

    :param network: the road network the path was built on
    :param path: the route's reference path
    :param ds: sampling step of the centreline [m], > 0
    """
    if not ds > 0.0:
        raise ValueError(f"ds must be > 0, got {ds}")
    s = np.append(np.arange(0.0, path.length, ds), path.length)
    x, y = (np.asarray(v, dtype=float) for v in path.position(s))
    line = LineString(np.column_stack([x, y]))
    out: list[RouteCrossing] = []
    for lane in network.lanes.values():
        if lane.function != "crossing" or not line.intersects(lane.polygon):
            continue
        inside = np.array([lane.polygon.covers(Point(px, py)) for px, py in zip(x, y)])
        if not inside.any():
            continue
        # one interval per run of samples inside the surface, widened to the exact edge
        idx = np.flatnonzero(inside)
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        for run in runs:
            s_in = _edge(line, lane.polygon, s, max(run[0] - 1, 0), run[0])
            s_out = _edge(line, lane.polygon, s, min(run[-1] + 1, s.size - 1), run[-1])
            out.append(RouteCrossing(lane_id=lane.id, s_in=s_in, s_out=s_out, polygon=lane.polygon))
    return tuple(sorted(out, key=lambda c: (c.s_in, c.lane_id)))


def _edge(line: LineString, polygon: Polygon, s: np.ndarray, outside: int, inside: int) -> float:
    """Arc length of the surface's edge between sample `outside` and sample `inside`
    (bisection on the centreline; the sample itself at the path's ends)."""
    if outside == inside:
        return float(s[inside])
    lo, hi = float(s[outside]), float(s[inside])
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        p = line.interpolate(mid - s[0])
        if polygon.covers(p):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)
