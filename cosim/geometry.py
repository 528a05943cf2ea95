"""Footprints and clearances between the ego and the other road users (shapely 2, vectorised)."""

from __future__ import annotations

import numpy as np
import shapely

from planners.vehicle.footprint import footprint_corners


def rectangles(cx, cy, heading, length, width) -> np.ndarray:
    """Oriented rectangles around centres (cx, cy) as an array of shapely Polygons (one per
    entry) [m]; corners by `planners.vehicle.footprint`."""
    px, py = footprint_corners(cx, cy, heading, length, width, closed=True)
    return shapely.polygons(np.stack([px, py], axis=-1))


def static_geometries(statics) -> np.ndarray:
    """Shapely geometries of static objects: discs for bollards, polygons for the rest."""
    out = []
    for o in statics:
        if o.shape:
            out.append(shapely.Polygon(o.shape))
        else:
            out.append(shapely.Point(o.x, o.y).buffer(max(o.radius, 0.05), quad_segs=4))
    return np.array(out, dtype=object)


def clearances(ego_poly, geoms: np.ndarray) -> np.ndarray:
    """Distance between the ego footprint and each geometry [m]; 0 where they overlap."""
    if geoms.size == 0:
        return np.empty(0)
    return shapely.distance(geoms, ego_poly)


def clearances_pairs(geoms: np.ndarray, ego_polys: np.ndarray) -> np.ndarray:
    """`clearances` of pairs: the distance between geometry m and ego footprint m [m]."""
    if geoms.size == 0:
        return np.empty(0)
    return shapely.distance(geoms, ego_polys)


def candidate_mask(
    ex: float, ey: float, ego_radius: float, xs: np.ndarray, ys: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """Objects whose exact clearance can matter for the minimum, from bounding circles.

    The clearance to an object lies in [centre distance - both radii, centre distance]; only
    objects whose lower bound is below the smallest upper bound can be the nearest, and only
    objects whose lower bound is <= 0 can overlap.
    """
    if xs.size == 0:
        return np.zeros(0, dtype=bool)
    centre = np.hypot(xs - ex, ys - ey)
    lower = centre - ego_radius - radii
    return lower <= max(float(centre.min()), 0.0)


def bounding_radius(length, width):
    """Radius of the circle around a length x width rectangle's centre [m]."""
    return 0.5 * np.hypot(length, width)
