"""One ego vehicle of a run (`EgoAgent`): its spec, reference path, plant, controller, planner
link and the trajectory it follows, and how its arc length is tracked along the path."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdmap.crossings import route_crossings
from hdmap.network import RoadNetwork
from hdmap.polyline import project_on_polyline
from hdmap.refpath import ReferencePath
from v2x.cam_service import StationState
from v2x.plan import Crossing, Trajectory

from .control import TrackingController
from .control_feedthrough import FeedThroughController
from .links import PlannerLink
from .planner_stats import ReportedStats
from .plant import KinematicPlant
from .plant_dynamic import DynamicPlant
from .scenario import EgoSpec

TRACK_DS = 0.5
"""Sample spacing of the reference polyline the ego's arc length is tracked on [m]."""


@dataclass
class EgoAgent:
    """One ego vehicle: its plan, plant, controller and planner link."""

    spec: EgoSpec
    ref: ReferencePath
    link: PlannerLink | None
    controller: TrackingController | FeedThroughController
    plant: KinematicPlant | DynamicPlant | None = None
    trajectory: Trajectory | None = None
    last_valid: Trajectory | None = None
    on_fallback: bool = False
    seq: int = 0
    status: str = "waiting"
    """"waiting" to depart, "active", or "done" (reached its goal)."""
    s: float = 0.0
    """Arc length of the ego along its reference path [m]."""
    d: float = 0.0
    """Lateral offset of the ego from its reference path [m]."""
    t_depart: float | None = None
    t_goal: float | None = None
    prev_accel: float = 0.0
    dense: tuple = ()
    """(s, x, y) of the reference sampled every TRACK_DS metres, for tracking the ego's s."""
    route: tuple[str, ...] | None = None
    """The ego's current route (edge ids); it may change at run time."""
    crossings: tuple = ()
    """The pedestrian crossings on the route (`v2x.plan.Crossing`), in route order."""
    reported: ReportedStats | None = None
    """The planner's own figures from its answers' `Trajectory.cycle` (None: it sent none)."""

    def set_path(self, network: RoadNetwork, ref: ReferencePath, route: tuple[str, ...]) -> None:
        """Plan on `ref` along `route` from now on."""
        self.ref, self.route = ref, tuple(route)
        self.dense = dense_path(ref)
        self.crossings = path_crossings(network, ref)

    def station_state(self, t: float, project) -> StationState:
        """The ego as a V2X station at time t; `project(x, y)` gives (latitude, longitude)."""
        st, plant = self.plant.state, self.plant
        lat, lon = project(st.x, st.y)
        return StationState(
            t=t,
            x=st.x,
            y=st.y,
            latitude=lat,
            longitude=lon,
            heading=st.psi,
            speed=st.v,
            accel=st.a,
            yaw_rate=plant.yaw_rate,
            curvature=plant.yaw_rate / st.v if st.v > 0.1 else 0.0,
            length=plant.params.length,
            width=plant.params.width,
        )

    def track(self, x: float, y: float) -> tuple[float, float]:
        """Arc length and lateral offset of (x, y) near the ego's last s (robust on loops)."""
        ss, xs, ys = self.dense
        i0 = max(int((self.s - 5.0) / TRACK_DS), 0)
        i1 = min(int((self.s + 30.0) / TRACK_DS) + 2, ss.size)
        (s,), (d,) = project_on_polyline(xs[i0:i1], ys[i0:i1], ss[i0:i1], [x], [y])
        return float(s), float(d)


def dense_path(ref: ReferencePath) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s, x, y) of a reference path every TRACK_DS metres."""
    ss = np.append(np.arange(0.0, ref.length, TRACK_DS), ref.length)
    xs, ys = ref.position(ss)
    return ss, np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)


def path_crossings(network: RoadNetwork, ref: ReferencePath) -> tuple[Crossing, ...]:
    """The route's pedestrian crossings as wire `Crossing`s."""
    out = []
    for c in route_crossings(network, ref):
        x, y = c.outline()
        out.append(Crossing(s_in=c.s_in, s_out=c.s_out, x=x, y=y))
    return tuple(out)
