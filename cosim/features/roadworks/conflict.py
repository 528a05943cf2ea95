"""The merge area at the roadworks taper, conflict areas for PET (`cosim.criticality`).

Traffic in the closed lane merges into the open lane beside the taper-in: the stretch of road
from the first bollard to the first one on the closure line (the bollards' median lateral
offset), one lane wide on the open side of that line. Built in the Frenet frame of a path
along the road (the ego's reference path), so that it follows a curved road too, and cut into
MERGE_CELL long cells along it: two cars in the 30 m stretch at once, one behind the other, do
not conflict; PET is the time between one leaving a cell and the next entering it (for a car
following at the same speed v with a centre gap g, (g - its length) / v).
"""

from __future__ import annotations

import numpy as np
import shapely

TAPER_TOLERANCE = 0.3
"""A bollard this close to the closure line's lateral offset ends the taper [m]."""
NEAR_PATH = 6.0
"""Bollards further than this from the path are not its closure's [m]."""
MERGE_CELL = 5.0
"""The merge area is cut into cells about this long along the road [m]."""


def taper_merge_area(path, bollards, lane_width: float) -> shapely.Polygon | None:
    """The merge area beside the taper-in of the bollards (x, y) [m] along `path` (a
    `ReferencePath` in driving direction), `lane_width` [m] wide on the side the closure leaves
    open; None without a taper (fewer than 3 bollards near the path, or no lateral change)."""
    xy = np.asarray(bollards, dtype=float).reshape(-1, 2)
    if len(xy) < 3:
        return None
    s, d = path.project(xy[:, 0], xy[:, 1])
    near = np.abs(d) < NEAR_PATH
    s, d = s[near], d[near]
    if s.size < 3:
        return None
    order = np.argsort(s)
    s, d = s[order], d[order]
    line = float(np.median(d))
    on = np.flatnonzero(np.abs(d - line) < TAPER_TOLERANCE)
    if on.size == 0 or on[0] == 0:
        return None  # the closure starts on its line: no taper to merge along
    s0, s1 = float(s[0]), float(s[on[0]])
    side = 1.0 if d[0] < line else -1.0  # the open side: away from where the taper starts
    grid = np.linspace(s0, s1, max(int(np.ceil(s1 - s0)), 1) + 1)
    rx, ry = path.to_xy(grid, np.full_like(grid, line))
    lx, ly = path.to_xy(grid, np.full_like(grid, line + side * lane_width))
    ring = np.concatenate([np.stack([rx, ry], 1), np.stack([lx, ly], 1)[::-1]])
    poly = shapely.Polygon(ring)
    return poly if poly.is_valid and poly.area > 0.0 else shapely.make_valid(poly)


def taper_merge_cells(path, bollards, lane_width: float) -> list[shapely.Geometry]:
    """`taper_merge_area` cut into cells of about MERGE_CELL along `path`, in driving order."""
    area = taper_merge_area(path, bollards, lane_width)
    if area is None:
        return []
    xy = np.asarray(area.exterior.coords)
    s, _ = path.project(xy[:, 0], xy[:, 1])
    s0, s1 = float(s.min()), float(s.max())
    n = max(int(round((s1 - s0) / MERGE_CELL)), 1)
    cuts = np.linspace(s0, s1, n + 1)
    reach = 2.0 * lane_width + NEAR_PATH
    cells = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        grid = np.linspace(a, b, 8)
        rx, ry = path.to_xy(grid, np.full_like(grid, -reach))
        lx, ly = path.to_xy(grid, np.full_like(grid, reach))
        band = shapely.Polygon(np.concatenate([np.stack([rx, ry], 1), np.stack([lx, ly], 1)[::-1]]))
        cell = area.intersection(band)
        if not cell.is_empty and cell.area > 0.0:
            cells.append(cell)
    return cells
