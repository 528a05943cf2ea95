"""Ego tracking controllers, as in D4.2's EXP2 set-up (section 3.1).

- Longitudinal: a PID on the speed error gives a throttle/brake command in [-1, 1], mapped to
  the acceleration limits (full throttle = max_accel, full brake = max_decel).
- Lateral: a PID on the lateral error of a control point 2.5 m ahead of the rear axle, measured
  to the closest point of the trajectory, gives the road-wheel angle.

The seed's gains are the defaults. The integrators are clamped (anti-windup) so that a long
stand-still or a saturated actuator does not wind them up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hdmap.polyline import closest_on_polyline
from planners.models import VehicleParams
from v2x.plan import Trajectory

from .plant import PlantState


STANDSTILL_SPEED = 0.01
"""A speed set-point at or below this means "stand still" [m/s]."""
HOLD_SPEED = 0.5
"""Below this speed a standstill set-point holds the brake [m/s] ..."""
HOLD_DECEL = 2.0
"""... at this deceleration [m/s^2] (the plant stops exactly at zero, never reverses)."""


@dataclass(frozen=True)
class PidGains:
    kp: float
    """Proportional gain."""
    ki: float
    """Integral gain [1/s]."""
    kd: float
    """Derivative gain [s]."""
    i_limit: float = 1.0
    """Bound of the integral term's contribution (anti-windup), in output units."""


@dataclass(frozen=True)
class ControlSettings:
    """Tracking-controller settings (`[control]` in scenario.toml)."""

    speed_kp: float = 1.0
    """Longitudinal PID proportional gain [1/(m/s)] (seed: 1.0)."""
    speed_ki: float = 0.03
    """Longitudinal PID integral gain [1/m] (seed: 0.03)."""
    speed_kd: float = 0.05
    """Longitudinal PID derivative gain [s^2/m] (seed: 0.05)."""
    lat_kp: float = 1.0
    """Lateral PID proportional gain [rad/m] (seed: 1.0)."""
    lat_ki: float = 0.07
    """Lateral PID integral gain [rad/(m s)] (seed: 0.07)."""
    lat_kd: float = 0.5
    """Lateral PID derivative gain [rad s/m] (seed: 0.5)."""
    control_point: float = 2.5
    """Distance of the lateral control point ahead of the rear axle [m] (seed: 2.5)."""


class Pid:
    """Discrete PID with anti-windup; the derivative of the error by backward difference.

    Anti-windup by conditional integration: while the output is saturated at `limit` and the
    error drives it further, the integral holds; the integral term is also bounded by
    `gains.i_limit`.
    """

    def __init__(self, gains: PidGains, limit: float = math.inf) -> None:
        self.gains = gains
        self.limit = limit
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0
        self._last: float | None = None

    def __call__(self, error: float, dt: float) -> float:
        g = self.gains
        deriv = 0.0 if self._last is None else (error - self._last) / dt
        self._last = error
        integral = self._integral
        if g.ki > 0.0:
            lim = g.i_limit / g.ki
            integral = min(max(integral + error * dt, -lim), lim)
        out = g.kp * error + g.ki * integral + g.kd * deriv
        if abs(out) <= self.limit or (out > 0.0) != (error > 0.0):
            self._integral = integral
        else:
            out = g.kp * error + g.ki * self._integral + g.kd * deriv
        return min(max(out, -self.limit), self.limit)


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi) [rad]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class TrackingErrors:
    e_lat: float
    """Lateral error of the control point to the trajectory, positive left [m]."""
    e_ang: float
    """Heading error to the trajectory [rad]."""
    v_ref: float
    """Speed set-point [m/s]."""


class TrackingController:
    """Speed and lateral PID tracking of a `Trajectory`."""

    def __init__(self, params: VehicleParams, settings: ControlSettings) -> None:
        self.params = params
        self.settings = settings
        self.speed_pid = Pid(PidGains(settings.speed_kp, settings.speed_ki, settings.speed_kd), limit=1.0)
        self.lat_pid = Pid(PidGains(settings.lat_kp, settings.lat_ki, settings.lat_kd,
                                    i_limit=params.max_steer), limit=params.max_steer)

    def reset(self) -> None:
        self.speed_pid.reset()
        self.lat_pid.reset()

    def command(self, traj: Trajectory, state: PlantState, t: float, dt: float):
        """Commands for the next step.

        :returns: (acceleration [m/s^2], road-wheel angle [rad], TrackingErrors)
        """
        p, c = self.params, self.settings
        v_ref = float(np.interp(t, traj.t, traj.speed))
        if v_ref <= STANDSTILL_SPEED and state.v <= HOLD_SPEED:
            # standstill: hold the brake instead of letting the PID creep around zero
            self.speed_pid.reset()
            accel = -min(p.max_decel, HOLD_DECEL)
        else:
            u = self.speed_pid(v_ref - state.v, dt)
            accel = u * p.max_accel if u >= 0.0 else u * p.max_decel
        cos_p, sin_p = math.cos(state.psi), math.sin(state.psi)
        ahead = c.control_point - p.l_r
        cx, cy = state.x + ahead * cos_p, state.y + ahead * sin_p
        i, frac, e_lat = closest_on_polyline(traj.x, traj.y, cx, cy)
        if traj.heading.size > 1:
            h0, h1 = traj.heading[i], traj.heading[i + 1]
            href = h0 + frac * wrap_angle(h1 - h0)
        else:
            href = traj.heading[0]
        e_ang = wrap_angle(state.psi - href)
        steer = -self.lat_pid(e_lat, dt)
        return accel, steer, TrackingErrors(e_lat=e_lat, e_ang=e_ang, v_ref=v_ref)
