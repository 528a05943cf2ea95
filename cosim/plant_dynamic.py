"""The dynamic plant (D4.2 section 5): the blended dynamic/kinematic single-track model with extended Fiala tyres
(`planners.vehicle`, D4.2 eqs. 5.1-5.10), the same CasADi functions the MPCC predicts with, and
the `[plant]` scenario table that selects it.

The plant takes the same commands as `KinematicPlant` (acceleration [m/s^2], road-wheel angle
[rad]). The acceleration command becomes a longitudinal force F_x = m a + F_drag(v_x), capped by
the tyres' friction (mu m g: an ABS-like limit) and by the force rate `max_jerk * m`; the
road-wheel angle moves towards its command at most at `max_steer_rate`. Both actuators enter
the model as its rate inputs (delta_dot, F_x_dot), held over the step and integrated with RK4
(`substeps` per step). A feed-through controller (`cosim.control_feedthrough`) that commands the
MPCC's planned delta and F_x one step ahead therefore reproduces the planned inputs exactly.
The plant never reverses: at v_x <= 0 it stops (v = r = 0) and holds.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from planners.models import VehicleParams
from planners.vehicle import SingleTrackModel, SingleTrackParams, TyreParams
from planners.vehicle.params import G
from planners.vehicle.single_track import drag_force

from .plant import KinematicPlant, PlantState


@dataclass(frozen=True)
class PlantSettings:
    """The `[plant]` table of scenario.toml: the ego's vehicle model and tracking controller."""

    model: Literal["kinematic", "dynamic"] = "kinematic"
    """"kinematic": eq. 3.9 with actuator limits (`cosim.plant`); "dynamic": the section 5
    single-track model with Fiala tyres and the scenario's friction."""
    controller: Literal["pid", "feed-through"] = "pid"
    """"pid": the seed's speed and lateral PIDs; "feed-through": apply the trajectory's planned
    control inputs (`controls` steer and fx) directly, the PIDs only for trajectories without."""
    planner_friction: float | None = None
    """Friction the planners are told (PlanRequest.friction) [-]; unset: the scenario's
    friction. A value different from [scenario] friction is the mu-mismatch variant."""
    max_jerk: float = 25.0
    """Longitudinal force rate limit of the dynamic plant, per unit mass [m/s^3]."""

    def __post_init__(self) -> None:
        if self.planner_friction is not None and not 0.0 < self.planner_friction <= 1.5:
            raise ValueError(f"planner_friction must be in (0, 1.5], got {self.planner_friction}")
        if not self.max_jerk > 0.0:
            raise ValueError(f"max_jerk must be > 0, got {self.max_jerk}")


@functools.lru_cache(maxsize=8)
def ego_model(params: VehicleParams) -> SingleTrackModel:
    """The single-track model of an ego with these axle distances (Table 3 and 4 otherwise),
    built once per parameter set and shared by its plant and its feed-through controller."""
    return SingleTrackModel(SingleTrackParams(l_f=params.l_f, l_r=params.l_r), TyreParams())


class DynamicPlant:
    """Single-track plant with tyres; the interface of `KinematicPlant`.

    :param params: geometry and actuator limits (bumper positions, steering limits)
    :param state: initial pose and speed (v_y = r = 0, F_x balancing the drag)
    :param substeps: RK4 sub-steps per `step`
    :param friction: tyre-road friction mu [-]
    :param model: the single-track model (Table 3 / Table 4 parameters by default)
    :param max_jerk: force-rate limit per unit mass [m/s^3]
    """

    def __init__(
        self,
        params: VehicleParams,
        state: PlantState,
        substeps: int = 4,
        friction: float = 1.0,
        model: SingleTrackModel | None = None,
        max_jerk: float = 25.0,
    ) -> None:
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        self.params = params
        self.model = model or ego_model(params)
        self.substeps = substeps
        self.friction = friction
        self.max_jerk = max_jerk
        self._step = self.model.step(substeps)
        mp = self.model.params
        fx0 = float(drag_force(state.v, mp)) if state.v > 0.0 else 0.0
        self.x = np.array([state.x, state.y, state.psi, state.v, 0.0, 0.0, 0.0, state.delta, fx0])
        """Full model state [X, Y, phi, v_x, v_y, r, theta, delta, F_x]."""
        self.state = state
        self.yaw_rate = 0.0
        self.lateral_accel = 0.0
        """Lateral acceleration at the CoG, v_y_dot + v_x r [m/s^2]."""
        self.beta = 0.0
        """Sideslip angle atan2(v_y, v_x) [rad]."""
        self._sync(0.0)

    @property
    def max_decel(self) -> float:
        return min(self.params.max_decel, self.friction * G)

    @property
    def lateral_speed(self) -> float:
        """v_y [m/s]."""
        return float(self.x[4])

    def drag(self, vx: float) -> float:
        """F_x,drag at v_x [N]."""
        return float(drag_force(vx, self.model.params))

    def step(self, accel_cmd: float, steer_cmd: float, dt: float) -> PlantState:
        """Advance by dt [s] under the commanded acceleration [m/s^2] and road-wheel angle [rad]."""
        p, mp, x = self.params, self.model.params, self.x
        vx, delta, fx = float(x[3]), float(x[7]), float(x[8])
        steer = min(max(steer_cmd, -p.max_steer), p.max_steer)
        d_rate = min(max((steer - delta) / dt, -p.max_steer_rate), p.max_steer_rate)
        f_cap = self.friction * mp.m * G
        fx_cmd = mp.m * min(accel_cmd, p.max_accel) + self.drag(self.state.v)
        fx_cmd = min(max(fx_cmd, -min(f_cap, mp.m * p.max_decel)), f_cap)
        if vx <= 0.05 and fx_cmd < self.drag(vx):  # at rest: the brake holds
            fx_cmd = min(fx_cmd, 0.0)
        jerk = self.max_jerk * mp.m
        f_rate = min(max((fx_cmd - fx) / dt, -jerk), jerk)
        x_new = np.array(self._step(x, [d_rate, f_rate], self.friction, dt)).ravel()
        if x_new[3] <= 0.0 or (vx <= 0.05 and fx_cmd <= 0.0 and x_new[3] < 0.05):
            x_new[3] = x_new[4] = x_new[5] = 0.0  # stopped: no reversing, no creeping
            x_new[0:3] = x[0:3]
        self.x = x_new
        self._sync(dt)
        return self.state

    def _sync(self, dt: float) -> None:
        x = self.x
        out = self.model.outputs(x, [0.0, 0.0], self.friction)
        self.yaw_rate = float(x[5])
        self.lateral_accel = float(out[8])
        self.beta = float(out[9]) if x[3] > 0.1 else 0.0
        v = math.hypot(x[3], x[4])
        a = (float(x[8]) - self.drag(float(x[3]))) / self.model.params.m
        self.state = PlantState(
            x=float(x[0]),
            y=float(x[1]),
            psi=float(x[2]),
            v=v,
            delta=float(x[7]),
            a=a if v > 0.0 else 0.0,
        )

    front_bumper = KinematicPlant.front_bumper
    footprint_centre = KinematicPlant.footprint_centre


def make_plant(
    settings: PlantSettings,
    params: VehicleParams,
    state: PlantState,
    substeps: int,
    friction: float,
):
    """The plant `settings.model` names."""
    if settings.model == "dynamic":
        return DynamicPlant(
            params, state, substeps=substeps, friction=friction, max_jerk=settings.max_jerk
        )
    return KinematicPlant(params, state, substeps=substeps, friction=friction)
