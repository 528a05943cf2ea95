"""The kinematic plant against closed-form motion (D4.2 eq. 3.9)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.plant import KinematicPlant, PlantState
from planners.models import VehicleParams, kinematic_casadi, kinematic_rhs, slip_angle, turn_radius

P = VehicleParams(accel_lag=0.0)  # closed forms assume an instantaneous actuator


def drive(plant, accel, steer, seconds, dt=0.05):
    for _ in range(int(round(seconds / dt))):
        plant.step(accel, steer, dt)
    return plant.state


def test_straight_line_constant_speed():
    plant = KinematicPlant(P, PlantState(x=1.0, y=2.0, psi=0.3, v=8.3))
    s = drive(plant, 0.0, 0.0, 2.0)
    assert s.x == pytest.approx(1.0 + 16.6 * math.cos(0.3))
    assert s.y == pytest.approx(2.0 + 16.6 * math.sin(0.3))
    assert s.psi == pytest.approx(0.3)
    assert s.v == pytest.approx(8.3)


def test_uniform_acceleration_from_rest():
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.0, psi=0.0, v=0.0))
    s = drive(plant, 2.0, 0.0, 3.0)
    assert s.v == pytest.approx(6.0)
    assert s.x == pytest.approx(0.5 * 2.0 * 9.0)


def test_braking_stops_without_reversing():
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.0, psi=0.0, v=10.0))
    s = drive(plant, -5.0, 0.0, 4.0)
    assert s.v == 0.0
    assert s.x == pytest.approx(10.0**2 / (2 * 5.0), rel=1e-6)


def test_actuator_lag_is_first_order():
    p = VehicleParams(accel_lag=0.2)
    plant = KinematicPlant(p, PlantState(x=0.0, y=0.0, psi=0.0, v=5.0))
    for _ in range(4):  # 0.2 s
        plant.step(-2.0, 0.0, 0.05)
    assert plant.state.a == pytest.approx(-2.0 * (1.0 - math.exp(-1.0)), rel=1e-9)


def test_friction_limits_braking():
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.0, psi=0.0, v=10.0), friction=0.5)
    plant.step(-8.0, 0.0, 0.05)
    assert plant.state.a == pytest.approx(-0.5 * 9.81)


@pytest.mark.parametrize("delta", [0.05, 0.15, -0.3])
def test_constant_radius_circle(delta):
    v, T = 8.3, 5.0
    psi0 = 0.4
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.0, psi=psi0, v=v, delta=delta))
    s = drive(plant, 0.0, delta, T)
    R = turn_radius(delta, P)
    beta = slip_angle(delta, P)
    # the reference point moves on a circle of radius R with course psi + beta
    cx, cy = -R * math.sin(psi0 + beta), R * math.cos(psi0 + beta)
    phi = v * T / R
    ex = cx + R * math.sin(psi0 + beta + phi)
    ey = cy - R * math.cos(psi0 + beta + phi)
    assert s.x == pytest.approx(ex, abs=1e-6)
    assert s.y == pytest.approx(ey, abs=1e-6)
    assert s.psi == pytest.approx(psi0 + phi, abs=1e-9)
    assert plant.lateral_accel == pytest.approx(v * v / R, rel=1e-6)


def test_steering_rate_and_angle_limits():
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.0, psi=0.0, v=5.0))
    plant.step(0.0, 1.0, 0.05)
    assert plant.state.delta == pytest.approx(P.max_steer_rate * 0.05)
    drive(plant, 0.0, 1.0, 3.0)
    assert plant.state.delta == pytest.approx(P.max_steer)


@settings(max_examples=50, deadline=None)
@given(
    psi=st.floats(-3.0, 3.0),
    v=st.floats(0.0, 30.0),
    a=st.floats(-5.0, 3.0),
    delta=st.floats(-0.5, 0.5),
)
def test_casadi_model_agrees_with_float_model(psi, v, a, delta):
    f = kinematic_casadi(P)
    x = (1.0, -2.0, psi, v)
    got = np.array(f(x, (a, delta))).ravel()
    assert got == pytest.approx(np.array(kinematic_rhs(x, (a, delta), P)), abs=1e-9)


def test_bumper_geometry():
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.0, psi=math.pi / 2, v=0.0))
    fx, fy = plant.front_bumper()
    assert fx == pytest.approx(0.0, abs=1e-12)
    assert fy == pytest.approx(P.l_f + P.front_overhang)
    assert P.rear_overhang > 0.0
