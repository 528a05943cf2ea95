"""Vehicle models shared by the planners and the co-simulator's plant.

The kinematic single-track (Ackermann) model of D4.2 eq. 3.9, written once as a pure function
`f(x, u, p)` on floats (for the plant, which steps it at 20 Hz with RK4 sub-steps and where a
CasADi call would cost more than the arithmetic) and once as a CasADi `Function` (for the
optimisation-based planners). A test checks that both agree.

Reading of eq. 3.9: the seed prints beta = arctan(l_r delta / L), the small-angle form of the
exact slip angle of the reference point, beta = arctan(l_r tan(delta) / L). We use the exact form.
The exact beta exceeds the small-angle one by about delta^2 / 3 of it (the l_r / L terms cancel
to that order): with Table 3's axles (l_r = 1.651 m, L = 2.701 m) by 1.34 % at |delta| = 0.2 rad,
and by 0.5 % at |delta| = 0.12 rad (tests/test_fidelity.py computes both).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .vehicle.footprint import cog_to_centre

STATE_NAMES = ("x", "y", "psi", "v")
"""Kinematic state: reference-point position [m], yaw [rad], speed [m/s]."""
INPUT_NAMES = ("a", "delta")
"""Kinematic inputs: longitudinal acceleration [m/s^2], road-wheel angle [rad]."""


@dataclass(frozen=True)
class VehicleParams:
    """Geometry and limits of a passenger car.

    Defaults: the axle distances of D4.2 Table 3 (l_f = 1.050 m, l_r = 1.651 m) and the outer
    dimensions of the Tesla Model 3 that EXP2 uses.
    """

    length: float = 4.69
    """Overall length [m]."""
    width: float = 1.85
    """Overall width [m]."""
    l_f: float = 1.050
    """Front axle to centre of gravity [m] (Table 3)."""
    l_r: float = 1.651
    """Rear axle to centre of gravity [m] (Table 3)."""
    front_overhang: float = 0.90
    """Front axle to front bumper [m]."""
    max_steer: float = 0.60
    """Largest road-wheel angle [rad]."""
    max_steer_rate: float = 0.70
    """Largest road-wheel angle rate [rad/s]."""
    max_accel: float = 3.0
    """Acceleration at full throttle [m/s^2]."""
    max_decel: float = 8.0
    """Deceleration at full brake on a dry road [m/s^2] (limited further by mu g)."""
    accel_lag: float = 0.15
    """Time constant of the first-order powertrain/brake response [s]; 0 = instantaneous."""

    @property
    def wheelbase(self) -> float:
        """L = l_f + l_r [m]."""
        return self.l_f + self.l_r

    @property
    def rear_overhang(self) -> float:
        """Rear axle to rear bumper [m]."""
        return self.length - self.wheelbase - self.front_overhang

    @property
    def cog_to_front(self) -> float:
        """Centre of gravity to front bumper [m]."""
        return self.l_f + self.front_overhang

    @property
    def cog_to_centre(self) -> float:
        """Centre of gravity to the footprint centre, forward positive [m]."""
        return cog_to_centre(self.cog_to_front, self.length)


def slip_angle(delta: float, p: VehicleParams) -> float:
    """beta = atan(l_r tan(delta) / L) [rad]: direction of the reference point's velocity."""
    return math.atan(p.l_r * math.tan(delta) / p.wheelbase)


def kinematic_rhs(
    state: tuple[float, float, float, float], u: tuple[float, float], p: VehicleParams
) -> tuple[float, float, float, float]:
    """Time derivative of (x, y, psi, v) under (a, delta), eq. 3.9."""
    _, _, psi, v = state
    a, delta = u
    beta = slip_angle(delta, p)
    return (
        v * math.cos(psi + beta),
        v * math.sin(psi + beta),
        v * math.cos(beta) * math.tan(delta) / p.wheelbase,
        a,
    )


def rk4_step(state, u, p: VehicleParams, dt: float):
    """One classical Runge-Kutta step of `kinematic_rhs` with u held constant."""
    k1 = kinematic_rhs(state, u, p)
    s2 = tuple(si + 0.5 * dt * ki for si, ki in zip(state, k1))
    k2 = kinematic_rhs(s2, u, p)
    s3 = tuple(si + 0.5 * dt * ki for si, ki in zip(state, k2))
    k3 = kinematic_rhs(s3, u, p)
    s4 = tuple(si + dt * ki for si, ki in zip(state, k3))
    k4 = kinematic_rhs(s4, u, p)
    return tuple(
        si + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d) for si, a, b, c, d in zip(state, k1, k2, k3, k4)
    )


def turn_radius(delta: float, p: VehicleParams) -> float:
    """Radius of the circle the reference point drives at constant delta != 0 [m]."""
    beta = slip_angle(delta, p)
    return p.wheelbase / (math.cos(beta) * math.tan(delta))


def kinematic_casadi(p: VehicleParams):
    """The same model as a CasADi Function `f(x[4], u[2]) -> xdot[4]`."""
    import casadi as ca

    x = ca.SX.sym("x", 4)
    u = ca.SX.sym("u", 2)
    beta = ca.atan(p.l_r * ca.tan(u[1]) / p.wheelbase)
    xdot = ca.vertcat(
        x[3] * ca.cos(x[2] + beta),
        x[3] * ca.sin(x[2] + beta),
        x[3] * ca.cos(beta) * ca.tan(u[1]) / p.wheelbase,
        u[0],
    )
    return ca.Function("kinematic_bicycle", [x, u], [xdot], ["x", "u"], ["xdot"])
