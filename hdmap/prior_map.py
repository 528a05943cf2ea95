"""The prior HD map of EXP4: the road as it was before the roadworks.

SUMO's network knows the closure (``disallow="all"`` on the closed lane, so that SUMO traffic
keeps off it), and :meth:`RoadNetwork.reference_path` plans around it. The ego's map must not:
in EXP4 the closure is learned at run time from the camera or a DENM (D4.2 section 4.2). The
prior map therefore ignores lane permissions: :func:`lane_keeping_path` follows lane
``lane_index`` of every edge of a route (the ego's lane, kept throughout), and its corridor
bounds are the whole carriageway of each edge (every lane counts as open).

Edges are joined by straight pieces from one lane's end to the next lane's start (the junction
geometry is not used): meant for the roads the EXP4 ODD describes (an open road with through
priority junctions), where consecutive lanes of the same index meet end to start.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .errors import RouteError
from .network import RoadNetwork
from .refpath import DEFAULT_SMOOTHING, ReferencePath


def lane_keeping_path(
    network: RoadNetwork,
    edges: Sequence[str],
    lane_index: int = 0,
    ds: float = 0.5,
    smoothing: float = DEFAULT_SMOOTHING,
) -> ReferencePath:
    """Reference path along lane `lane_index` (0 = rightmost; clipped to each edge's lanes) of
    every edge of `edges`, with bounds to the outer edges of the carriageway [m].

    :raises RouteError: an empty route, an unknown edge
    """
    if not edges:
        raise RouteError("empty route: give at least one edge")
    xs, ys, bl, br, vmax, plane, pedge = [], [], [], [], [], [], []
    for e in edges:
        try:
            lanes = network.edge_lanes(e)
        except Exception:
            raise RouteError(f"unknown edge '{e}'") from None
        if not lanes:
            raise RouteError(f"edge '{e}' has no lanes")
        i = min(max(lane_index, 0), len(lanes) - 1)
        lane = lanes[i]
        widths = np.array([ln.width for ln in lanes])
        right = float(widths[:i].sum() + 0.5 * widths[i])
        left = float(widths[i + 1 :].sum() + 0.5 * widths[i])
        pts = np.asarray(lane.centerline.coords, dtype=float)
        if xs and np.hypot(pts[0, 0] - xs[-1], pts[0, 1] - ys[-1]) < 1e-3:
            pts = pts[1:]
        for px, py in pts:
            xs.append(float(px))
            ys.append(float(py))
            bl.append(left)
            br.append(right)
            vmax.append(lane.speed)
            plane.append(lane.id)
            pedge.append(e)
    return ReferencePath.from_points(
        np.array(xs),
        np.array(ys),
        b_left=np.array(bl),
        b_right=np.array(br),
        speed_limit=np.array(vmax),
        edges=tuple(edges),
        smoothing=smoothing,
        ds=ds,
        point_lanes=plane,
        point_edges=pedge,
    )
