"""EXP8 vehicle models: the extended Fiala tyre (eqs. 5.6-5.10), the dynamic and kinematic
single-track models and their blend (5.1-5.5), against closed forms and finite differences."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.vehicle import SingleTrackModel, SingleTrackParams, TyreParams
from planners.vehicle.params import G
from planners.vehicle.single_track import drag_force
from planners.vehicle.tyre import tyre_function

TP = TyreParams()
FIALA = tyre_function(TP)
_a, _fx, _fz, _mu = (ca.SX.sym(n) for n in ("a", "fx", "fz", "mu"))
DFDA = ca.Function("dfda", [_a, _fx, _fz, _mu], [ca.jacobian(FIALA(_a, _fx, _fz, _mu)[0], _a)])
MODEL = SingleTrackModel()

loads = st.floats(3000.0, 12000.0)
frictions = st.floats(0.2, 1.2)
shares = st.floats(-0.9, 0.9)


def fy(alpha, fx, fz, mu):
    return float(FIALA(alpha, fx, fz, mu)[0])


@settings(max_examples=60, deadline=None)
@given(fz=loads, mu=frictions, share=shares)
def test_fiala_meets_the_peak_with_zero_slope_at_the_threshold(fz, mu, share):
    fx = share * mu * fz
    _, c_ym, a_thr, f_max = (float(v) for v in FIALA(0.1, fx, fz, mu))
    assert math.tan(a_thr) == pytest.approx(3.0 * f_max / c_ym, rel=1e-12)  # eq. 5.9 as tan
    assert fy(a_thr, fx, fz, mu) == pytest.approx(-f_max, rel=1e-9)
    h = 1e-6 * a_thr
    left = (fy(a_thr, fx, fz, mu) - fy(a_thr - h, fx, fz, mu)) / h
    right = (fy(a_thr + h, fx, fz, mu) - fy(a_thr, fx, fz, mu)) / h
    scale = c_ym  # the slope at alpha = 0 is -C_ym
    assert abs(left) < 1e-4 * scale and abs(right) < 1e-4 * scale
    # just inside and outside, the value is continuous
    assert fy(a_thr * (1 - 1e-9), fx, fz, mu) == pytest.approx(
        fy(a_thr * (1 + 1e-9), fx, fz, mu), rel=1e-7
    )


@settings(max_examples=60, deadline=None)
@given(alpha=st.floats(-1.4, 1.4), fz=loads, mu=frictions, share=shares)
def test_fiala_is_odd_and_never_beyond_the_friction_circle(alpha, fz, mu, share):
    fx = share * mu * fz
    f = fy(alpha, fx, fz, mu)
    assert fy(-alpha, fx, fz, mu) == pytest.approx(-f, abs=1e-9 * mu * fz)
    f_max = math.sqrt((mu * fz) ** 2 - fx**2)
    assert abs(f) <= f_max * (1 + 1e-12) <= mu * fz * (1 + 1e-12)
    assert f * alpha <= 0.0  # never pushes in the direction of the slip


def test_fiala_slope_at_zero_is_the_combined_stiffness_and_the_cubic_below_the_peak():
    fz, mu, fx = 9000.0, 0.5, 800.0
    _, c_ym, a_thr, f_max = (float(v) for v in FIALA(0.0, fx, fz, mu))
    assert float(DFDA(0.0, fx, fz, mu)) == pytest.approx(-c_ym, rel=1e-9)
    for a in np.linspace(0.05, 0.95, 7) * a_thr:  # the classic Fiala cubic, eq. 5.6 branch 1
        t = math.tan(a)
        cubic = -c_ym * t + c_ym**2 * t * abs(t) / (3 * f_max) - c_ym**3 * t**3 / (27 * f_max**2)
        assert fy(a, fx, fz, mu) == pytest.approx(cubic, rel=1e-10)


@pytest.mark.parametrize("zeta", [0.0, 0.5, 0.8, 0.95, 0.99])
def test_saturated_slope_is_negative_for_zeta_in_0_1(zeta):
    tp = TyreParams(zeta=zeta, zeta_slide=min(0.7, zeta * 0.7))
    f = tyre_function(tp)
    fz, mu, fx = 9000.0, 0.5, 0.0
    a_thr = float(f(0.1, fx, fz, mu)[2])
    # past the peak; for zeta = 0 the printed branch reaches zero force at twice the threshold
    end = math.atan(2 * math.tan(a_thr)) if zeta == 0.0 else 1.2
    alphas = np.linspace(1.001 * a_thr, end * 0.999, 200)
    a_s, fx_s = ca.SX.sym("a"), ca.SX.sym("fx")
    slope = ca.Function("s", [a_s, fx_s], [ca.jacobian(f(a_s, fx_s, fz, mu)[0], a_s)])
    # F_y < 0 for alpha > 0: |F_y| falls past the peak <=> dF_y/dalpha > 0 there
    assert all(float(slope(a, fx)) > 0.0 for a in alphas)
    mags = np.array([abs(float(f(a, fx, fz, mu)[0])) for a in alphas])
    assert np.all(np.diff(mags) <= 0.0) and mags[-1] < mags[0]
    # the printed second branch holds up to twice the threshold slip (u = 2) ...
    c_ym, f_max = float(f(0.1, fx, fz, mu)[1]), float(f(0.1, fx, fz, mu)[3])
    for a in np.linspace(1.05, 1.95, 5) * a_thr:
        t = math.tan(a)
        printed = (
            2 * c_ym * (zeta - 1) * t / 3
            - c_ym**2 * (zeta - 1) * t * abs(t) / (9 * f_max)
            - f_max * zeta
        )
        if math.tan(a) <= 2 * math.tan(a_thr):
            assert float(f(a, fx, fz, mu)[0]) == pytest.approx(printed, rel=1e-9)


def test_cornering_stiffness_law_eq_5_7_and_the_combined_slip_reading_of_eq_5_8():
    from planners.vehicle.tyre import combined_stiffness, cornering_stiffness

    fz0, c1, c2 = TP.fz0, TP.c1, TP.c2
    for fz in (2000.0, 4300.0, 9000.0):
        per_tyre = c1 * fz0 * math.sin(2 * math.atan(fz / 2 / (c2 * fz0)))
        assert float(cornering_stiffness(fz, TP)) == pytest.approx(2 * per_tyre, rel=1e-12)
    # peak of the stiffness over load at F_z = c2 F_z0 per tyre
    assert float(cornering_stiffness(2 * c2 * fz0, TP)) == pytest.approx(2 * c1 * fz0, rel=1e-12)
    fz, mu = 9000.0, 0.5
    c0 = float(cornering_stiffness(fz, TP))
    fxs = np.linspace(0.0, 0.99 * mu * fz, 50)
    cs = np.array([float(combined_stiffness(f, fz, mu, TP)) for f in fxs])
    assert cs[0] == pytest.approx(c0, rel=1e-12)
    assert np.all(np.diff(cs) < 0.0)  # a longitudinal force lowers the cornering stiffness
    assert float(combined_stiffness(-1500.0, fz, mu, TP)) == pytest.approx(
        float(combined_stiffness(1500.0, fz, mu, TP)), rel=1e-12
    )
    q = 0.9
    closed = 0.5 * mu * fz * (1 - q) + (1 - q**TP.c3) ** (1 / TP.c3) * (c0 - 0.5 * mu * fz)
    assert float(combined_stiffness(q * mu * fz, fz, mu, TP)) == pytest.approx(closed, rel=1e-12)
    assert cs[-1] < 0.5 * c0  # and it tends to 0 as |F_x| -> mu F_z


def _x(vx, vy=0.0, r=0.0, delta=0.0, fx=0.0, phi=0.3):
    return np.array([1.0, 2.0, phi, vx, vy, r, 0.0, delta, fx])


@pytest.mark.parametrize("vx", [0.5, 2.0, 3.99])
def test_blend_is_kinematic_below_4_m_s(vx):
    x, u = _x(vx, vy=0.05, r=0.02, delta=0.05, fx=300.0), [0.1, 500.0]
    assert np.allclose(
        np.array(MODEL.f(x, u, 0.5)), np.array(MODEL.f_kin(x, u, 0.5)), rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("vx", [5.01, 8.0, 20.0])
def test_blend_is_dynamic_above_5_m_s(vx):
    x, u = _x(vx, vy=0.1, r=0.05, delta=0.04, fx=-800.0), [-0.1, 200.0]
    assert np.allclose(
        np.array(MODEL.f(x, u, 0.5)), np.array(MODEL.f_dyn(x, u, 0.5)), rtol=0, atol=1e-12
    )


def test_blend_is_linear_between():
    x, u = _x(4.25, vy=0.1, r=0.05, delta=0.04, fx=100.0), [0.05, 0.0]
    mix = 0.25 * np.array(MODEL.f_dyn(x, u, 0.5)) + 0.75 * np.array(MODEL.f_kin(x, u, 0.5))
    assert np.allclose(np.array(MODEL.f(x, u, 0.5)), mix, rtol=0, atol=1e-12)


def test_kinematic_model_keeps_v_y_and_r_on_the_steady_state_of_eq_5_3():
    p = MODEL.params
    F = MODEL.step(4)
    vx, delta = 3.0, 0.1
    x = _x(
        vx, vy=p.l_r * delta * vx / p.wheelbase, r=delta * vx / p.wheelbase, delta=delta, fx=400.0
    )
    for _ in range(40):  # below 4 m/s the blend is the kinematic model
        x = np.array(F(x, [0.05, 0.0], 0.5, 0.02)).ravel()
        r_tar = x[7] * x[3] / p.wheelbase
        assert x[5] == pytest.approx(r_tar, rel=1e-9)
        assert x[4] == pytest.approx(p.l_r * r_tar, rel=1e-9)


def test_steady_state_yaw_rate_matches_the_linear_bicycle_model():
    """Under a small constant steer the yaw rate settles at v delta / (L + K v^2) with the
    understeer gradient K = m (l_r / C_f - l_f / C_r) / L of the tyres' linear stiffness."""
    p = MODEL.params
    F = MODEL.step(4)
    vx0, delta = 15.0, 0.0005  # small: the Fiala secant stiffness is within 0.3 % of C_ym
    fx = float(drag_force(vx0, p))
    x = _x(vx0, delta=delta, fx=fx, phi=0.0)
    for _ in range(300):  # 3 s
        x = np.array(F(x, [0.0, 0.0], 0.8, 0.01)).ravel()
    out = MODEL.outputs(x, [0.0, 0.0], 0.8)
    fz_f, fz_r = float(out[4]), float(out[5])
    from planners.vehicle.tyre import combined_stiffness

    c_f = float(combined_stiffness(p.front_share * fx, fz_f, 0.8, MODEL.tyres))
    c_r = float(combined_stiffness((1 - p.front_share) * fx, fz_r, 0.8, MODEL.tyres))
    L, vx = p.wheelbase, x[3]
    K = p.m * (p.l_r / c_f - p.l_f / c_r) / L
    assert x[5] == pytest.approx(vx * delta / (L + K * vx**2), rel=0.005)
    # and the sideslip of the linear model: v_y / v_x -> (l_r - m l_f v^2 / (C_r L)) r / v_x
    vy_lin = (p.l_r - p.m * p.l_f * vx**2 / (c_r * L)) * x[5]
    assert x[4] == pytest.approx(vy_lin, rel=0.03)


def test_the_dynamic_model_conserves_the_speed_without_forces_and_turns_with_the_yaw_rate():
    p = SingleTrackParams(c_d0=0.0, c_d1=0.0, h_cg=0.0)
    m = SingleTrackModel(p)
    F = m.step(4)
    x = np.array([0.0, 0.0, 0.0, 12.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(100):
        x = np.array(F(x, [0.0, 0.0], 0.5, 0.01)).ravel()
    assert x[0] == pytest.approx(12.0, rel=1e-9) and x[6] == pytest.approx(12.0, rel=1e-9)
    assert x[3] == pytest.approx(12.0, rel=1e-12) and abs(x[1]) < 1e-12


def test_load_transfer_moves_load_to_the_front_when_braking():
    p = MODEL.params
    out_b = MODEL.outputs(_x(10.0, fx=-5000.0), [0, 0], 0.5)
    out_0 = MODEL.outputs(_x(10.0, fx=0.0), [0, 0], 0.5)
    front0, rear0 = p.static_loads()
    assert float(out_0[4]) == pytest.approx(front0) and float(out_0[5]) == pytest.approx(rear0)
    dz = 5000.0 * p.h_cg / p.wheelbase
    assert float(out_b[4]) == pytest.approx(front0 + dz) and float(out_b[5]) == pytest.approx(
        rear0 - dz
    )
    assert float(out_b[4] + out_b[5]) == pytest.approx(p.m * G)
