"""The vehicle footprint: a length x width rectangle [m] around its centre, which lies
`cog_to_centre` ahead of the reference point (the centre of gravity) along the heading.

One definition of the corners for the planners (the MPCC's road-corridor rows) and the
co-simulator (`cosim.geometry.rectangles`: clearances and collisions). Corner order everywhere:
counter-clockwise from front-left (front-left, rear-left, rear-right, front-right), which is a
valid exterior ring for shapely once closed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

CORNERS = np.array([[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]])
"""Corners in units of (length, width) from the footprint centre, (forward, left), counter-
clockwise from front-left."""
_CLOSED = np.vstack((CORNERS, CORNERS[:1]))


def cog_to_centre(cog_to_front: float, length: float) -> float:
    """Reference point (centre of gravity) to the footprint centre, forward positive [m], from
    the reference point to front bumper distance and the length [m]."""
    return cog_to_front - 0.5 * length


def corner_offsets(
    length: float, width: float, cog_to_centre: float = 0.0
) -> tuple[tuple[float, float], ...]:
    """Body-frame (forward, left) offsets [m] of the four corners from the reference point,
    counter-clockwise from front-left."""
    return tuple(
        (cog_to_centre + float(fx) * length, float(fy) * width) for fx, fy in CORNERS.tolist()
    )


def footprint_corners(
    cx: ArrayLike,
    cy: ArrayLike,
    heading: ArrayLike,
    length: ArrayLike,
    width: ArrayLike,
    closed: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World corners (px, py) [m], each of shape (n, 4) -- (n, 5) with the first corner repeated
    when `closed` -- of n footprints with centres (cx, cy) [m], headings [rad] and sizes [m]
    (scalars broadcast)."""
    cx, cy, heading, length, width = (
        np.atleast_1d(np.asarray(a, dtype=float)) for a in (cx, cy, heading, length, width)
    )
    unit = _CLOSED if closed else CORNERS
    c, s = np.cos(heading), np.sin(heading)
    lx = unit[None, :, 0] * length[:, None]
    ly = unit[None, :, 1] * width[:, None]
    px = cx[:, None] + lx * c[:, None] - ly * s[:, None]
    py = cy[:, None] + lx * s[:, None] + ly * c[:, None]
    return px, py
