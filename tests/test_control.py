"""Tracking controllers with the seed's gains on the kinematic plant (no SUMO)."""

import math

import numpy as np
import pytest

from cosim.control import ControlSettings, Pid, PidGains, TrackingController, wrap_angle
from cosim.plant import KinematicPlant, PlantState
from planners.models import VehicleParams
from v2x.plan import Trajectory

P = VehicleParams()


def straight(t0, v, y=0.0, heading=0.0, n=61):
    t = t0 + 0.1 * np.arange(n)
    s = v * (t - t0)
    return Trajectory(
        t=t,
        x=s * math.cos(heading) - 1000 * math.cos(heading),
        y=y + s * math.sin(heading),
        heading=np.full(n, heading),
        speed=np.full(n, v),
        accel=np.zeros(n),
        curvature=np.zeros(n),
    )


def long_straight(v):
    x = np.linspace(-100.0, 2000.0, 500)
    n = x.size
    return Trajectory(
        t=np.linspace(0.0, 300.0, n),
        x=x,
        y=np.zeros(n),
        heading=np.zeros(n),
        speed=np.full(n, v),
        accel=np.zeros(n),
        curvature=np.zeros(n),
    )


def test_pid_closed_form_terms():
    pid = Pid(PidGains(kp=2.0, ki=0.5, kd=0.1, i_limit=100.0))
    assert pid(1.0, 0.1) == pytest.approx(2.0 + 0.5 * 0.1)
    assert pid(2.0, 0.1) == pytest.approx(4.0 + 0.5 * 0.3 + 0.1 * 10.0)


def test_pid_integral_is_clamped():
    pid = Pid(PidGains(kp=0.0, ki=1.0, kd=0.0, i_limit=0.5))
    for _ in range(100):
        out = pid(1.0, 0.1)
    assert out == pytest.approx(0.5)


def test_wrap_angle():
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(-0.1) == pytest.approx(-0.1)


def test_lateral_pid_holds_a_straight_reference_at_8_3():
    """Seed gains: from 0.25 m off and 2 deg off, the ego stays within 0.3 m and converges."""
    traj = long_straight(8.3)
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.25, psi=math.radians(2.0), v=8.3))
    ctl = TrackingController(P, ControlSettings())
    worst, t, dt = 0.0, 0.0, 0.05
    for _ in range(int(30.0 / dt)):
        accel, steer, err = ctl.command(traj, plant.state, t, dt)
        plant.step(accel, steer, dt)
        t += dt
        worst = max(worst, abs(plant.state.y))
    assert worst < 0.3
    assert abs(plant.state.y) < 0.02
    assert plant.state.v == pytest.approx(8.3, abs=0.05)


def test_speed_pid_reaches_set_point():
    traj = long_straight(8.3)
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.0, psi=0.0, v=0.0))
    ctl = TrackingController(P, ControlSettings())
    t, dt = 0.0, 0.05
    for _ in range(int(20.0 / dt)):
        accel, steer, _ = ctl.command(traj, plant.state, t, dt)
        plant.step(accel, steer, dt)
        t += dt
    assert plant.state.v == pytest.approx(8.3, abs=0.05)


def test_lateral_error_sign():
    traj = long_straight(8.3)
    ctl = TrackingController(P, ControlSettings())
    _, steer, err = ctl.command(traj, PlantState(x=0.0, y=0.5, psi=0.0, v=8.3), 0.0, 0.05)
    assert err.e_lat == pytest.approx(0.5)
    assert steer < 0.0  # left of the path: steer right


def pull_away(t0, state, jerk=2.0, n=71):
    """A jerk-limited plan from the measured state: v(tau) = v0 + a0 tau + jerk tau^2 / 2 (from
    a stop: zero speed and acceleration at t0)."""
    tau = 0.1 * np.arange(n)
    a0 = max(state.a, 0.0)
    v = state.v + a0 * tau + jerk * tau**2 / 2.0
    x = state.x + state.v * tau + a0 * tau**2 / 2.0 + jerk * tau**3 / 6.0
    return Trajectory(
        t=t0 + tau,
        x=x,
        y=np.zeros(n),
        heading=np.zeros(n),
        speed=v,
        accel=a0 + jerk * tau,
        curvature=np.zeros(n),
    )


def test_replanned_pull_away_from_standstill_leaves():
    """Every re-plan (0.1 s) starts from the measured speed and acceleration, as an MPC's does;
    from a stop both are zero: the controller must not read the first instant's zero speed as
    "stand still", or no plan ever gets the car moving."""
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.0, psi=0.0, v=0.0))
    ctl = TrackingController(P, ControlSettings())
    t, dt = 0.0, 0.05
    for k in range(int(3.0 / dt)):
        if k % 2 == 0:
            traj = pull_away(t, plant.state)
        accel, steer, _ = ctl.command(traj, plant.state, t, dt)
        plant.step(accel, steer, dt)
        t += dt
    assert plant.state.v > 0.5


def test_a_standstill_plan_holds_the_brake():
    n = 71
    traj = Trajectory(
        t=0.1 * np.arange(n),
        x=np.zeros(n),
        y=np.zeros(n),
        heading=np.zeros(n),
        speed=np.zeros(n),
        accel=np.zeros(n),
        curvature=np.zeros(n),
    )
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.0, psi=0.0, v=0.3))
    ctl = TrackingController(P, ControlSettings())
    accel, _, _ = ctl.command(traj, plant.state, 0.0, 0.05)
    assert accel < 0.0
    for k in range(40):
        accel, steer, _ = ctl.command(traj, plant.state, 0.05 * k, 0.05)
        plant.step(accel, steer, 0.05)
    assert plant.state.v == 0.0 and abs(plant.state.x) < 0.1
