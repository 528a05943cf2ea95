"""The planning seam: what the co-simulator asks a planner (`PlanRequest`) and what it gets back
(`Trajectory`).

Both are frozen dataclasses in SI units with arrays stored read-only. They are wire types: the
`WIRE_VERSION` goes with every encoded message (codecs live beside them in `v2x`). Angles are
mathematical: radians, counter-clockwise from the net's +x axis (east). Positions are in the SUMO
network's Cartesian frame [m]; a vehicle's position is its reference point (the centre of gravity
for egos, the footprint centre for other road users).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .messages import Delivery

WIRE_VERSION = 1
"""Version of the PlanRequest / Trajectory wire format."""


def _frozen_array(values, name: str) -> np.ndarray:
    arr = np.array(values, dtype=np.float64, copy=True).reshape(-1)
    arr.setflags(write=False)
    return arr


class ObjectClass(str, Enum):
    """Class of a road user or object, as a perception system reports it."""

    VEHICLE = "vehicle"
    PEDESTRIAN = "pedestrian"
    CYCLIST = "cyclist"
    STATIC = "static"
    """A static obstacle (bollard, occluder, parked object)."""

    @property
    def is_vru(self) -> bool:
        """Vulnerable road user: pedestrian or cyclist."""
        return self in (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST)


@dataclass(frozen=True)
class EgoState:
    """State of the ego vehicle at the request time."""

    x: float
    """Reference-point (centre of gravity) x [m]."""
    y: float
    """Reference-point y [m]."""
    heading: float
    """Yaw angle [rad]."""
    speed: float
    """Speed of the reference point [m/s]."""
    accel: float
    """Longitudinal acceleration [m/s^2]."""
    steer: float
    """Road-wheel steering angle [rad], positive to the left."""
    length: float
    """Vehicle length [m]."""
    width: float
    """Vehicle width [m]."""
    wheelbase: float
    """Wheelbase L [m]."""
    rear_to_cog: float
    """Distance from the rear axle to the reference point l_r [m]."""
    cog_to_front: float
    """Distance from the reference point to the front bumper [m]."""
    yaw_rate: float = 0.0
    """Yaw rate [rad/s] (optional, for planners with a dynamic vehicle model)."""
    lateral_speed: float = 0.0
    """Lateral velocity of the reference point in the vehicle frame v_y [m/s], positive to the
    left (0 for a kinematic plant); `speed` is the magnitude of (v_x, v_y)."""


@dataclass(frozen=True)
class ObjectState:
    """Another road user or a static object, as the ego knows it."""

    id: str
    cls: ObjectClass
    x: float
    """Footprint centre x [m]."""
    y: float
    """Footprint centre y [m]."""
    heading: float
    """[rad]."""
    speed: float
    """[m/s] along the heading."""
    accel: float
    """[m/s^2] along the heading."""
    length: float
    """[m]."""
    width: float
    """[m]."""
    pos_var: float = 0.0
    """Position variance of each axis [m^2] (0 for ground truth)."""


@dataclass(frozen=True, eq=False)
class Crossing:
    """A pedestrian crossing (a zebra: pedestrians have priority) that the route passes over."""

    s_in: float
    """Arc length along the route where the route's centreline enters the crossing [m]."""
    s_out: float
    """... and where it leaves it [m]."""
    x: np.ndarray
    """Outline of the crossing's surface, x of its vertices (not repeating the first) [m]."""
    y: np.ndarray
    """... y [m]."""

    def __post_init__(self) -> None:
        x, y = _frozen_array(self.x, "x"), _frozen_array(self.y, "y")
        if x.size != y.size or x.size < 3:
            raise ValueError(
                f"Crossing outline needs 3 or more (x, y) vertices, got {x.size} x and {y.size} y"
            )
        if not self.s_out >= self.s_in:
            raise ValueError(f"Crossing s_out {self.s_out} is before s_in {self.s_in}")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)


@dataclass(frozen=True, eq=False)
class ReferenceWindow:
    """A stretch of the ego's reference path (route centreline) around the ego.

    Sampled at equal arc-length steps; the arrays have one entry per sample.
    """

    s: np.ndarray
    """Arc length along the whole route [m]."""
    x: np.ndarray
    """[m]."""
    y: np.ndarray
    """[m]."""
    heading: np.ndarray
    """[rad], unwrapped along s."""
    curvature: np.ndarray
    """[1/m], positive turning left."""
    b_left: np.ndarray
    """Lateral distance to the left edge of the drivable corridor [m]."""
    b_right: np.ndarray
    """Lateral distance to the right edge of the drivable corridor [m]."""
    speed_limit: np.ndarray
    """[m/s]."""
    route_length: float = float("inf")
    """Length of the whole route [m]; the goal lies at s = route_length."""
    crossings: tuple[Crossing, ...] = ()
    """Pedestrian crossings the route passes over that overlap this window, in route order
    (optional: a co-simulator without the map's crossings sends none)."""

    def __post_init__(self) -> None:
        n = None
        for name in ("s", "x", "y", "heading", "curvature", "b_left", "b_right", "speed_limit"):
            arr = _frozen_array(getattr(self, name), name)
            if n is None:
                n = arr.size
            elif arr.size != n:
                raise ValueError(f"ReferenceWindow.{name} has {arr.size} samples, s has {n}")
            object.__setattr__(self, name, arr)
        if n is None or n < 2:
            raise ValueError("ReferenceWindow needs at least 2 samples")
        object.__setattr__(self, "crossings", tuple(self.crossings))


@dataclass(frozen=True, eq=False)
class PlanRequest:
    """What the co-simulator sends a planner every planner period."""

    run: str
    """Run id (part of the key expressions)."""
    ego_id: str
    seq: int
    """Sequence number of this request for this ego, from 0."""
    t: float
    """Simulation time of the request [s]."""
    ego: EgoState
    target_speed: float
    """Desired cruise speed [m/s]."""
    reference: ReferenceWindow
    objects: tuple[ObjectState, ...] = ()
    map_version: int = 0
    """Version of the HD map the reference was taken from."""
    friction: float = 1.0
    """Believed tyre-road friction coefficient [-]."""
    v2x: "tuple[Delivery, ...]" = ()
    """V2X messages this ego received through the channel since its previous request."""
    version: int = WIRE_VERSION


class TrajectoryStatus(str, Enum):
    OK = "ok"
    """Solved; the trajectory is meant to be followed."""
    DEGRADED = "degraded"
    """A usable trajectory from a fallback inside the planner (e.g. solver not converged)."""
    FAILED = "failed"
    """No usable trajectory; the co-simulator falls back."""


@dataclass(frozen=True)
class PlannerCycle:
    """What a planner's own counters noted in the cycle that made a trajectory: their
    increments, taken by the caller of `plan()` (`planners.base.cycle_of`), so that a run's
    metrics read the same planner figures in process and from a planner process."""

    events: tuple[str, ...] = ()
    """Outcomes the planner noted, in order ("emergency-braking", "vru-hold", "standing-hold",
    "pull-away", "vru-guard", ...)."""
    solver_times: tuple[float, ...] = ()
    """Wall clock of each solve of the cycle [s]: the solver's share of the planner time."""
    statuses: dict[str, int] = field(default_factory=dict)
    """Solver return status -> count, this cycle."""
    chosen: dict[str, int] = field(default_factory=dict)
    """T-MPC: executed homotopy class -> count, this cycle."""


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Time-stamped samples of the planned motion of the ego's reference point."""

    t: np.ndarray
    """Simulation time of each sample [s], strictly increasing."""
    x: np.ndarray
    """[m]."""
    y: np.ndarray
    """[m]."""
    heading: np.ndarray
    """[rad]."""
    speed: np.ndarray
    """[m/s]."""
    accel: np.ndarray
    """Longitudinal acceleration [m/s^2]."""
    curvature: np.ndarray
    """Path curvature [1/m]."""
    planner_id: str = ""
    solve_time: float = 0.0
    """Planner time of this trajectory [s]: the wall time of the whole `plan()`, from receiving
    the request to returning the trajectory, set by the caller of `plan()` (`cosim.links`,
    `planners.server`); a planner's own figure is overwritten there."""
    status: TrajectoryStatus = TrajectoryStatus.OK
    ego_id: str = ""
    seq: int = -1
    """Sequence number of the request this answers."""
    controls: dict[str, np.ndarray] = field(default_factory=dict)
    """Optional control inputs per sample, e.g. {"steer": [rad], "accel": [m/s^2]}."""
    cycle: PlannerCycle | None = None
    """The planner's own counters' increments in this cycle (None: a planner that keeps none).
    Optional on the wire: a trajectory without it decodes as before."""
    version: int = WIRE_VERSION

    def __post_init__(self) -> None:
        n = None
        for name in ("t", "x", "y", "heading", "speed", "accel", "curvature"):
            arr = _frozen_array(getattr(self, name), name)
            if n is None:
                n = arr.size
            elif arr.size != n:
                raise ValueError(f"Trajectory.{name} has {arr.size} samples, t has {n}")
            object.__setattr__(self, name, arr)
        controls = {k: _frozen_array(v, k) for k, v in self.controls.items()}
        for k, v in controls.items():
            if v.size != n:
                raise ValueError(f"Trajectory.controls[{k!r}] has {v.size} samples, t has {n}")
        object.__setattr__(self, "controls", controls)

    @property
    def duration(self) -> float:
        """Time span covered [s]."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    def shifted(self, t0: float) -> "Trajectory":
        """The part of this trajectory from time t0 on (the first sample interpolated at t0)."""
        keep = self.t > t0
        fields = {}
        for name in ("x", "y", "heading", "speed", "accel", "curvature"):
            arr = getattr(self, name)
            first = np.interp(t0, self.t, arr)
            fields[name] = np.concatenate(([first], arr[keep]))
        controls = {
            k: np.concatenate(([np.interp(t0, self.t, v)], v[keep]))
            for k, v in self.controls.items()
        }
        return Trajectory(
            t=np.concatenate(([t0], self.t[keep])),
            controls=controls,
            planner_id=self.planner_id,
            solve_time=self.solve_time,
            status=self.status,
            ego_id=self.ego_id,
            seq=self.seq,
            **fields,
        )
