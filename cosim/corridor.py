"""Where an ego's footprint lay against a corridor: one definition of a boundary violation for
every feature (e.g. against the reference path's corridor, or against the boundaries of a map
version in use).

A step violates a boundary when a corner of the footprint (`planners.vehicle.footprint`, the
rectangle around the footprint centre, heading included) lies beyond it by more than
`BOUNDARY_TOLERANCE`; the excess is the largest such distance [m], measured across the road
frame (the reference path's Frenet frame) at the corner's own arc length.
"""

from __future__ import annotations

import numpy as np

from planners.vehicle.footprint import cog_to_centre, footprint_corners

BOUNDARY_TOLERANCE = 0.01
"""A footprint corner this close beyond a boundary does not count [m]."""


def footprint_frenet(road, x, y, psi, vehicle) -> tuple[np.ndarray, np.ndarray]:
    """(s, d) of the four footprint corners of reference-point poses (x, y, psi) in the frame of
    the reference path `road`, each of shape (n, 4) [m]."""
    x, y, psi = (np.asarray(a, dtype=float) for a in (x, y, psi))
    off = cog_to_centre(vehicle.cog_to_front, vehicle.length)
    px, py = footprint_corners(
        x + off * np.cos(psi), y + off * np.sin(psi), psi, vehicle.length, vehicle.width
    )
    cs, cd = road.project(px.ravel(), py.ravel())
    return np.asarray(cs).reshape(px.shape), np.asarray(cd).reshape(px.shape)


def corridor_excess(road, x, y, psi, vehicle) -> np.ndarray:
    """Per pose, how far the footprint reached beyond the corridor b_left(s), b_right(s) of
    `road` (negative: inside by that much) [m]."""
    cs, cd = footprint_frenet(road, x, y, psi, vehicle)
    b_l, b_r = road.bounds(np.clip(cs.ravel(), 0.0, road.length))
    b_l, b_r = np.asarray(b_l).reshape(cs.shape), np.asarray(b_r).reshape(cs.shape)
    return np.maximum(cd - b_l, -cd - b_r).max(axis=1)


def violations(excess: np.ndarray, tolerance: float = BOUNDARY_TOLERANCE) -> tuple[int, float]:
    """(steps beyond the tolerance, the largest excess, at least 0) of per-step excesses [m]."""
    excess = np.asarray(excess, dtype=float)
    if excess.size == 0:
        return 0, 0.0
    return int(np.sum(excess > tolerance)), float(max(np.max(excess), 0.0))
