"""Ego tracking controllers, as in D4.2's set-up of section 3.1.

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
from v2x.angles import wrap_angle  # re-exported: cosim.control.wrap_angle
from v2x.plan import Trajectory

from .plant import PlantState

LEGACY = False
"""True: the closest trajectory point by `hdmap.polyline.closest_on_polyline` on every call
(the code before the per-trajectory segment cache; the reference tests compare with)."""
STANDSTILL_SPEED = 0.01
"""A speed set-point at or below this means "stand still" [m/s]."""
HOLD_SPEED = 0.5
"""Below this speed a standstill set-point holds the brake [m/s] ..."""
HOLD_DECEL = 2.0
"""... at this deceleration [m/s^2] (the plant stops exactly at zero, never reverses)."""
HOLD_PREVIEW = 0.5
"""The brake is held only while the trajectory stays at standstill this far ahead [s]. A plan
that pulls away from a stop starts at zero speed and reaches a few centimetres per second only
after a few tenths of a second; judged at the current instant alone, every re-plan would read
"stand still" and the car would never leave (a re-plan comes every 0.1 s)."""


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
    d_filter: float = 0.0
    """Time constant of the first-order low-pass on the derivative [s]; 0 = unfiltered."""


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
    accel_feedforward: bool = True
    """Add the trajectory's planned acceleration to the speed PID's output. The seed's loop is
    PID only; without the feed-forward the PID lags every planned braking by the time it
    takes the speed error to build up."""
    derivative_filter: float = 0.2
    """Low-pass time constant of both derivative terms [s]. The seed gives none; unfiltered,
    Kd / dt at 20 Hz (10 rad/m laterally) turns centimetre re-planning steps into steering
    chatter at the rate limit and the speed loop into a period-2 oscillation."""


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
        self._deriv = 0.0
        self._last: float | None = None

    def __call__(self, error: float, dt: float, previous: float | None = None) -> float:
        """Output for `error` after `dt` [s]; `previous`, if given, is the error one step ago
        measured against the same set-point as `error` (no derivative kick when the set-point
        is replaced)."""
        g = self.gains
        last = self._last if previous is None else previous
        raw = 0.0 if last is None else (error - last) / dt
        if self._last is None or g.d_filter <= 0.0:
            self._deriv = raw
        else:
            self._deriv += (raw - self._deriv) * dt / (g.d_filter + dt)
        deriv = self._deriv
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


def _stays_stopped(traj: Trajectory, t: float) -> bool:
    """The trajectory's speed stays at or below STANDSTILL_SPEED from t to t + HOLD_PREVIEW."""
    if float(np.interp(t, traj.t, traj.speed)) > STANDSTILL_SPEED:
        return False
    ahead = (traj.t > t) & (traj.t <= t + HOLD_PREVIEW)
    end = float(np.interp(t + HOLD_PREVIEW, traj.t, traj.speed))
    return end <= STANDSTILL_SPEED and not bool(np.any(traj.speed[ahead] > STANDSTILL_SPEED))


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
        self.speed_pid = Pid(
            PidGains(
                settings.speed_kp,
                settings.speed_ki,
                settings.speed_kd,
                d_filter=settings.derivative_filter,
            ),
            limit=1.0,
        )
        self.lat_pid = Pid(
            PidGains(
                settings.lat_kp,
                settings.lat_ki,
                settings.lat_kd,
                i_limit=params.max_steer,
                d_filter=settings.derivative_filter,
            ),
            limit=params.max_steer,
        )
        self.reset()

    def reset(self) -> None:
        self.speed_pid.reset()
        self.lat_pid.reset()
        self._prev: tuple[float, PlantState] | None = None
        self._prev_traj: Trajectory | None = None
        self._seg_traj: Trajectory | None = None
        self._seg: tuple = ()

    def _errors(self, traj: Trajectory, state: PlantState, t: float) -> tuple[float, float, float]:
        """(speed error [m/s], lateral error of the control point [m], heading error [rad])."""
        p, c = self.params, self.settings
        v_ref = float(np.interp(t, traj.t, traj.speed))
        ahead = c.control_point - p.l_r
        cx, cy = state.x + ahead * math.cos(state.psi), state.y + ahead * math.sin(state.psi)
        i, frac = (
            closest_on_polyline(traj.x, traj.y, cx, cy)[:2]
            if LEGACY
            else self._closest(traj, cx, cy)
        )
        if traj.heading.size > 1:
            h0, h1 = traj.heading[i], traj.heading[i + 1]
            href = h0 + frac * wrap_angle(h1 - h0)
            j = min(i + 1, traj.x.size - 1)
            px = traj.x[i] + frac * (traj.x[j] - traj.x[i])
            py = traj.y[i] + frac * (traj.y[j] - traj.y[i])
        else:
            href, px, py = traj.heading[0], traj.x[0], traj.y[0]
        # Lateral error along the trajectory's normal at the closest point: well defined past
        # the trajectory's end and on the zero-length segments of a standing trajectory.
        e_lat = -(cx - px) * math.sin(href) + (cy - py) * math.cos(href)
        return v_ref, e_lat, wrap_angle(state.psi - href)

    def _closest(self, traj: Trajectory, px: float, py: float) -> tuple[int, float]:
        """(segment, fraction) of `closest_on_polyline` on the trajectory, its segments'
        differences and squared lengths computed once per trajectory (the same arithmetic)."""
        xs, ys = traj.x, traj.y
        if xs.size == 1:
            return 0, 0.0
        if self._seg_traj is not traj:
            dx, dy = np.diff(xs), np.diff(ys)
            self._seg = (xs[:-1], ys[:-1], dx, dy, np.maximum(dx * dx + dy * dy, 1e-12))
            self._seg_traj = traj
        x0, y0, dx, dy, seg2 = self._seg
        u = np.clip(((px - x0) * dx + (py - y0) * dy) / seg2, 0.0, 1.0)
        d2 = (px - (x0 + u * dx)) ** 2 + (py - (y0 + u * dy)) ** 2
        i = int(np.argmin(d2))
        return i, float(u[i])

    def command(self, traj: Trajectory, state: PlantState, t: float, dt: float):
        """Commands for the next step.

        The derivative terms compare this step's errors with the previous step's state
        measured against the same trajectory, so a re-planned trajectory does not kick them.

        :returns: (acceleration [m/s^2], road-wheel angle [rad], TrackingErrors)
        """
        p = self.params
        v_ref, e_lat, e_ang = self._errors(traj, state, t)
        prev_speed_err = prev_lat_err = None
        if self._prev is not None and traj is not self._prev_traj:
            pv_ref, prev_lat_err, _ = self._errors(traj, self._prev[1], self._prev[0])
            prev_speed_err = pv_ref - self._prev[1].v
        self._prev, self._prev_traj = (t, state), traj
        if state.v <= HOLD_SPEED and _stays_stopped(traj, t):
            # standstill: hold the brake instead of letting the PID creep around zero
            self.speed_pid.reset()
            accel = -min(p.max_decel, HOLD_DECEL)
        else:
            u = self.speed_pid(v_ref - state.v, dt, prev_speed_err)
            accel = u * p.max_accel if u >= 0.0 else u * p.max_decel
            if self.settings.accel_feedforward:
                # the acceleration the plan holds over the coming step (its middle): at t
                # alone, a jerk-limited plan that starts from the measured acceleration, as an
                # MPC's does, would only ever be followed at a fraction of its jerk
                accel += float(np.interp(t + 0.5 * dt, traj.t, traj.accel))
        steer = -self.lat_pid(e_lat, dt, prev_lat_err)
        return accel, steer, TrackingErrors(e_lat=e_lat, e_ang=e_ang, v_ref=v_ref)
