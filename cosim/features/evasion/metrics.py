"""EXP8 metrics (metrics.json `run.evasion.<ego>`): collision, minimum distance to the VRU,
maximum lateral acceleration against mu g and the peak friction use sqrt(a_lon^2 + a_lat^2) /
(mu g), maximum sideslip angle and yaw rate, road departure, and the planner's solve times.

Road departure is measured against the carriageway: the union of the surfaces of every lane a
passenger car may use (both directions, junction-internal lanes included; footpaths and
crossings are not road). It is the largest distance by which a corner of the ego's footprint
left that surface [m]; 0 when it never did.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.ops import unary_union

from planners.vehicle.footprint import cog_to_centre, footprint_corners
from planners.vehicle.params import G

from ...metrics import answer_solve_times

if TYPE_CHECKING:  # pandas only in annotations: the plug-in imports light, for the CLI
    import pandas as pd

DEPARTURE_TOLERANCE = 0.05
"""A corner this far off the carriageway [m] or less does not count as a road departure
(the default of `[evasion] departure_tolerance`)."""


def carriageway(network):
    """The union of every passenger-car lane's surface (shapely geometry)."""
    return unary_union(
        [
            ln.polygon
            for ln in network.lanes.values()
            if ln.allows("passenger") and ln.function in ("normal", "internal")
        ]
    )


def _corners(rows: pd.DataFrame, params) -> np.ndarray:
    """Footprint corners of the ego in every row, shape (n * 4, 2) [m]."""
    x, y, h = (rows[c].to_numpy(dtype=float) for c in ("x", "y", "heading"))
    off = cog_to_centre(params.cog_to_front, params.length)
    px, py = footprint_corners(
        x + off * np.cos(h), y + off * np.sin(h), h, params.length, params.width
    )
    return np.column_stack([px.ravel(), py.ravel()])


def evasion_ego_metrics(
    rows: pd.DataFrame,
    base: dict,
    friction: float,
    params,
    road,
    tolerance: float,
    solves: int | None = None,
) -> dict:
    """EXP8 figures of one ego from its log rows and its general metrics `base`; `solves`: the
    solver calls its planner reported (None: the answers in the log, told apart by their wall
    clock, which is not deterministic)."""
    a_lat = np.abs(rows["a_lat"].to_numpy(dtype=float))
    beta = np.abs(rows["beta"].to_numpy(dtype=float))
    yaw = np.abs(rows["yaw_rate"].to_numpy(dtype=float))
    a_lat_max = float(a_lat.max()) if a_lat.size else None
    out = {
        "friction": friction,
        "collisions": base["collisions"],
        "min_dist_vru": base["min_dist_vru"],
        "a_lat_max": a_lat_max,
        "a_lat_max_over_mu_g": a_lat_max / (friction * G) if a_lat_max is not None else None,
        "friction_use_max": (
            float(np.max(np.hypot(rows["a_lon"].to_numpy(float), a_lat)) / (friction * G))
            if a_lat.size
            else None
        ),
        "sideslip_max": float(beta.max()) if beta.size else None,
        "yaw_rate_max": float(yaw.max()) if yaw.size else None,
    }
    if len(rows):
        pts = _corners(rows, params)
        off = shapely.distance(road, shapely.points(pts))
        worst = float(np.max(off))
        out["road_departure_max"] = worst
        out["road_departure"] = worst > tolerance
    else:
        out["road_departure_max"], out["road_departure"] = None, False
    st = answer_solve_times(rows)
    if st.size:
        out["solve_time_median"] = float(np.median(st))
        out["solve_time_p99"] = float(np.percentile(st, 99))
        out["solve_time_max"] = float(st.max())
        out["solves"] = int(st.size) if solves is None else solves
    else:
        out["solve_time_median"] = out["solve_time_p99"] = out["solve_time_max"] = None
        out["solves"] = 0 if solves is None else solves
    return out


def _solver_calls(result, eid: str) -> int | None:
    """The solver calls the ego's planner reported (in process or from its process alike)."""
    ego = result.egos.get(eid)
    reported = getattr(ego, "reported", None)
    return len(reported.solve_times) if reported is not None else None


def evasion_metrics(result, egos: dict, tolerance: float = DEPARTURE_TOLERANCE) -> dict:
    """{ego id: EXP8 figures} for a run; `egos` are the run's general per-ego metrics."""
    road = carriageway(result.network)
    friction = result.scenario.info.friction
    params = result.scenario.vehicle
    return {
        eid: evasion_ego_metrics(
            result.log[result.log["ego"] == eid],
            egos[eid],
            friction,
            params,
            road,
            tolerance,
            _solver_calls(result, eid),
        )
        for eid in egos
    }
