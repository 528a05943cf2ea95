"""Ego plant: the kinematic single-track model (D4.2 eq. 3.9) integrated with RK4 sub-steps.

The plant takes the tracking controller's commands (acceleration, road-wheel angle), applies the
actuator limits (steering angle and rate, throttle and brake, friction mu g on braking) and a
first-order acceleration response (`VehicleParams.accel_lag`), and
integrates the model over one simulation step. Everything is float arithmetic: at 20 Hz and a few
egos, Python floats beat numpy and CasADi calls for a 4-state model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planners.models import VehicleParams, rk4_step, slip_angle
from planners.vehicle.params import G


@dataclass
class PlantState:
    """Mutable ego state: reference point (centre of gravity) pose and speed, actuators."""

    x: float
    """[m]."""
    y: float
    """[m]."""
    psi: float
    """Yaw [rad]."""
    v: float
    """Speed [m/s], >= 0."""
    delta: float = 0.0
    """Road-wheel angle [rad]."""
    a: float = 0.0
    """Longitudinal acceleration applied over the last step [m/s^2]."""


class KinematicPlant:
    """Kinematic bicycle plant with actuator limits.

    :param params: vehicle geometry and limits
    :param state: initial state
    :param substeps: RK4 sub-steps per `step`
    :param friction: tyre-road friction coefficient mu [-]; braking is limited to mu g
    """

    def __init__(
        self, params: VehicleParams, state: PlantState, substeps: int = 4, friction: float = 1.0
    ) -> None:
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        self.params = params
        self.state = state
        self.substeps = substeps
        self.friction = friction
        self.yaw_rate = 0.0
        """Yaw rate over the last step [rad/s]."""

    @property
    def max_decel(self) -> float:
        """Deceleration limit [m/s^2]: the brake's, capped at mu g."""
        return min(self.params.max_decel, self.friction * G)

    def step(self, accel_cmd: float, steer_cmd: float, dt: float) -> PlantState:
        """Advance by dt [s] under the commanded acceleration [m/s^2] and road-wheel angle [rad]."""
        p, st = self.params, self.state
        max_dd = p.max_steer_rate * dt
        delta = min(max(steer_cmd, st.delta - max_dd, -p.max_steer), st.delta + max_dd, p.max_steer)
        a = min(max(accel_cmd, -self.max_decel), p.max_accel)
        if p.accel_lag > 0.0:  # first-order actuator response, exact over the step
            a = st.a + (a - st.a) * (1.0 - math.exp(-dt / p.accel_lag))
        if st.v <= 0.0 and a < 0.0:
            a = 0.0
        # Do not integrate through zero speed: shorten the acceleration to stop exactly.
        if a < 0.0 and st.v + a * dt < 0.0:
            a = -st.v / dt
        h = dt / self.substeps
        s = (st.x, st.y, st.psi, st.v)
        psi0 = st.psi
        for _ in range(self.substeps):
            s = rk4_step(s, (a, delta), p, h)
        self.yaw_rate = (s[2] - psi0) / dt
        self.state = PlantState(x=s[0], y=s[1], psi=s[2], v=max(s[3], 0.0), delta=delta, a=a)
        return self.state

    @property
    def lateral_accel(self) -> float:
        """Lateral (centripetal) acceleration of the reference point, v * yaw rate [m/s^2]."""
        return self.state.v * self.yaw_rate

    @property
    def lateral_speed(self) -> float:
        """Velocity of the reference point across the vehicle's axis, v sin(beta) [m/s]."""
        return self.state.v * math.sin(self.beta)

    @property
    def beta(self) -> float:
        """Slip angle of the reference point [rad]."""
        return slip_angle(self.state.delta, self.params)

    def front_bumper(self) -> tuple[float, float]:
        """Front-bumper centre [m]: the point SUMO's moveToXY places."""
        st, d = self.state, self.params.cog_to_front
        return st.x + d * math.cos(st.psi), st.y + d * math.sin(st.psi)

    def footprint_centre(self) -> tuple[float, float]:
        """Centre of the vehicle's rectangle [m]."""
        st, d = self.state, self.params.cog_to_centre
        return st.x + d * math.cos(st.psi), st.y + d * math.sin(st.psi)
