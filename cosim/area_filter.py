"""Which road users can touch a conflict area at all: an exact pre-filter of
`criticality.Occupancy.observe` (issue 17), so that the footprints of the cars far from every
area are never built.

A footprint lies inside its bounding circle (centre, radius r); it meets an area only if the
centre lies within the area's bounding box grown by r. A raster of `CELL` m cells marks every
cell that meets a box grown by `MARGIN`: a road user whose centre's cell is unmarked and whose
r <= MARGIN cannot touch any area. Road users with r > MARGIN, or a position that is not
finite, are always kept.
"""

from __future__ import annotations

import numpy as np
import shapely

CELL = 4.0
"""Raster cell [m]."""
MARGIN = 8.0
"""Bounding radius the raster allows for [m] (a 15 m bus has 7.6 m)."""


class NearAreas:
    """The raster of a set of area geometries; call it with centres and bounding radii."""

    def __init__(self, geoms) -> None:
        g = np.asarray(list(geoms), dtype=object)
        self.empty = g.size == 0
        if self.empty:
            return
        b = shapely.bounds(g).reshape(-1, 4)
        self.x0 = float(b[:, 0].min()) - MARGIN - CELL
        self.y0 = float(b[:, 1].min()) - MARGIN - CELL
        nx = int((b[:, 2].max() + MARGIN - self.x0) // CELL) + 2
        ny = int((b[:, 3].max() + MARGIN - self.y0) // CELL) + 2
        self.mask = np.zeros((nx, ny), dtype=bool)
        i0 = ((b[:, 0] - MARGIN - self.x0) // CELL).astype(int)
        i1 = ((b[:, 2] + MARGIN - self.x0) // CELL).astype(int)
        j0 = ((b[:, 1] - MARGIN - self.y0) // CELL).astype(int)
        j1 = ((b[:, 3] + MARGIN - self.y0) // CELL).astype(int)
        for a, c, d, e in zip(i0.tolist(), i1.tolist(), j0.tolist(), j1.tolist()):
            self.mask[a : c + 1, d : e + 1] = True

    def __call__(self, x: np.ndarray, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        """bool per road user: it may touch an area (centres x, y [m], bounding radii r [m])."""
        n = len(x)
        if self.empty:
            return np.zeros(n, dtype=bool)
        fx = (np.asarray(x, dtype=float) - self.x0) / CELL
        fy = (np.asarray(y, dtype=float) - self.y0) / CELL
        nx, ny = self.mask.shape
        ok = np.isfinite(fx) & np.isfinite(fy)
        i = np.where(ok, fx, -1.0).astype(int)
        j = np.where(ok, fy, -1.0).astype(int)
        inside = ok & (fx >= 0) & (i < nx) & (fy >= 0) & (j < ny)
        hit = np.zeros(n, dtype=bool)
        hit[inside] = self.mask[i[inside], j[inside]]
        return hit | ~ok | (np.asarray(r) > MARGIN)
