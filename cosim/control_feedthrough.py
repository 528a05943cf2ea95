"""Feed-through control for planners that plan the control inputs themselves (D4.2 section 5's
MPCC).

A trajectory whose `controls` carry "steer" [rad] and "fx" [N] is applied as planned: the
road-wheel angle and the longitudinal force the planner wants one step ahead (t + dt) are
commanded, which the dynamic plant reaches with its rate inputs over the step. The force goes to
the plant as the acceleration (F_x - F_drag(v_x)) / m, which the plant turns back into the same
force. Trajectories without those controls (the co-simulator's fallback stop, or another
planner) are tracked by the seed's PID controllers, which keep running underneath so that a
switch between the two is bumpless in their errors.
"""

from __future__ import annotations

import numpy as np

from planners.models import VehicleParams
from planners.vehicle import SingleTrackModel
from planners.vehicle.single_track import drag_force
from v2x.plan import Trajectory

from .control import ControlSettings, TrackingController
from .plant import PlantState
from .plant_dynamic import PlantSettings, ego_model


class FeedThroughController:
    """Applies a trajectory's planned inputs; PID tracking for trajectories without them.

    :param params: vehicle geometry and limits
    :param settings: the PID settings used underneath
    :param model: the plant's single-track model (its mass and drag turn F_x into acceleration)
    """

    def __init__(
        self, params: VehicleParams, settings: ControlSettings, model: SingleTrackModel
    ) -> None:
        self.pid = TrackingController(params, settings)
        self.model = model

    def reset(self) -> None:
        self.pid.reset()

    def command(self, traj: Trajectory, state: PlantState, t: float, dt: float):
        """(acceleration [m/s^2], road-wheel angle [rad], TrackingErrors) for the next step."""
        accel, steer, err = self.pid.command(traj, state, t, dt)
        c = traj.controls
        if "steer" in c and "fx" in c and traj.t[0] - 1e-9 <= t <= traj.t[-1]:
            ta = min(t + dt, float(traj.t[-1]))
            steer = float(np.interp(ta, traj.t, c["steer"]))
            fx = float(np.interp(ta, traj.t, c["fx"]))
            mp = self.model.params
            accel = (fx - float(drag_force(state.v, mp))) / mp.m
        return accel, steer, err


def make_controller(plant: PlantSettings, params: VehicleParams, settings: ControlSettings):
    """The tracking controller `plant.controller` names."""
    if plant.controller == "feed-through":
        return FeedThroughController(params, settings, ego_model(params))
    return TrackingController(params, settings)
