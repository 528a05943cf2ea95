"""EXP1 local planner (planners.ca_mpc): the chance-constraint back-off, the path spline, the
model, and the planner on synthetic requests (no SUMO)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from exp1_helpers import arc_reference, closed_loop, ego_state
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import erfinv

from planners.ca_mpc import model, spline
from planners.ca_mpc.chance import backoff, collision_probability_bound, erfinv_factor
from planners.ca_mpc.planner import CaMpcPlanner
from planners.ca_mpc.settings import (
    CaMpcSettings,
    CaMpcWeights,
    WeightsFileError,
    load_weights,
    weights_toml,
)
from planners.registry import PlannerOptionError, make_planner
from v2x.plan import ObjectClass, TrajectoryStatus


# -- eq. 2.7 -------------------------------------------------------------------------------------
def test_backoff_known_values():
    # a = x axis, Sigma = diag(0.25, 1): a' Sigma a = 0.25
    assert backoff((1.0, 0.0), (0.25, 0.0, 1.0), 0.05) == pytest.approx(
        erfinv(0.9) * math.sqrt(0.5)
    )
    assert erfinv_factor(0.05) == pytest.approx(1.1630871536766743, rel=1e-12)
    # a diagonal normal sees the correlation
    a = (math.sqrt(0.5), math.sqrt(0.5))
    quad = 0.5 * 1.0 + 2 * 0.5 * 0.3 + 0.5 * 2.0
    assert backoff(a, (1.0, 0.3, 2.0), 0.1) == pytest.approx(erfinv(0.8) * math.sqrt(2 * quad))
    assert backoff((1.0, 0.0), (0.0, 0.0, 0.0), 0.05) == 0.0


@settings(max_examples=60, deadline=None)
@given(
    theta=st.floats(-math.pi, math.pi),
    sxx=st.floats(0.01, 4.0),
    syy=st.floats(0.01, 4.0),
    rho=st.floats(-0.9, 0.9),
    eps=st.floats(0.001, 0.45),
)
def test_backoff_bounds_the_collision_probability_by_epsilon(theta, sxx, syy, rho, eps):
    """With the margin equal to the back-off, the Gaussian puts exactly eps beyond it."""
    sxy = rho * math.sqrt(sxx * syy)
    a = (math.cos(theta), math.sin(theta))
    b = backoff(a, (sxx, sxy, syy), eps)
    assert b == pytest.approx(
        erfinv(1 - 2 * eps)
        * math.sqrt(2 * (a[0] ** 2 * sxx + 2 * a[0] * a[1] * sxy + a[1] ** 2 * syy))
    )
    assert collision_probability_bound(b, a, (sxx, sxy, syy)) == pytest.approx(eps, rel=1e-9)
    # the same expression on CasADi symbols
    assert float(backoff(a, (sxx, sxy, syy), eps, sqrt=ca.sqrt)) == pytest.approx(b)


# -- the path window ------------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(
    values=st.lists(st.floats(-50, 50), min_size=6, max_size=6),
    slopes=st.lists(st.floats(-2, 2), min_size=6, max_size=6),
)
def test_hermite_segments_meet_values_and_slopes(values, slopes):
    knots = np.array([0.0, 7.0, 15.0, 22.0, 30.0, 41.0])
    c = spline.hermite(np.array(values), np.array(slopes), knots)
    for i in range(5):
        h = knots[i + 1] - knots[i]
        assert spline.evaluate(knots, c, knots[i]) == pytest.approx(values[i], abs=1e-9)
        assert spline.evaluate(knots, c, knots[i + 1] - 1e-12) == pytest.approx(
            values[i + 1], abs=1e-6
        )
        assert spline._dpoly(c[i], 0.0) == pytest.approx(slopes[i])
        assert spline._dpoly(c[i], h) == pytest.approx(slopes[i + 1], abs=1e-9)
    s = ca.SX.sym("s")
    f = ca.Function("f", [s], [spline.evaluate(knots, c, s, 1, "linear", ca)])
    for q in (-3.0, 3.0, 14.9, 29.0, 50.0):
        assert float(f(q)) == pytest.approx(float(spline.evaluate(knots, c, q, 1, "linear")))


def test_window_of_an_arc_has_its_curvature_and_contouring_error():
    ref = arc_reference(40.0)
    w = spline.fit_window(
        ref.s, ref.x, ref.y, ref.heading, ref.b_left, ref.b_right, ref.speed_limit, 10.0, 60.0, 5
    )
    ss = np.linspace(12.0, 68.0, 30)
    # a point 0.5 m left of the arc (towards its centre)
    px = 40.0 * np.sin(ss / 40.0) - 0.5 * np.sin(ss / 40.0)
    py = 40.0 * (1 - np.cos(ss / 40.0)) + 0.5 * np.cos(ss / 40.0)
    _, _, psi, kappa, e_c = model.path_frame(w.knots, w.coeffs, ss, px, py)
    assert np.allclose(psi, ss / 40.0, atol=2e-3)
    assert np.allclose(kappa, 1 / 40.0, atol=1.5e-3)
    assert np.allclose(e_c, 0.5, atol=5e-3)


# -- eq. 2.2 ------------------------------------------------------------------------------------
def test_model_circles_at_the_kinematic_radius_and_progress_follows_the_path():
    ref = arc_reference(None)
    w = spline.fit_window(
        ref.s, ref.x, ref.y, ref.heading, ref.b_left, ref.b_right, ref.speed_limit, 0.0, 100.0, 5
    )
    l_r, wb, delta, v = 1.651, 2.701, 0.1, 5.0
    beta = math.atan(l_r / wb * math.tan(delta))
    radius = wb / (math.cos(beta) * math.tan(delta))
    x0 = [0.0, 0.0, 0.0, v, 0.0, delta, 0.0]
    # yaw rate v / l_r sin(beta) = v / R: after a quarter of the circle's period, psi = pi / 2
    t_q = (math.pi / 2) * radius / v
    n = 200
    states = model.rollout(x0, np.zeros((n, 2)), t_q / n, 1, l_r, wb, w.knots, w.coeffs)
    assert states[-1, 2] == pytest.approx(math.pi / 2, abs=1e-6)
    # the reference point moves on a circle about the instantaneous centre
    cx, cy = -radius * math.sin(beta), radius * math.cos(beta)
    r = np.hypot(states[:, 0] - cx, states[:, 1] - cy)
    assert np.allclose(r, radius, atol=1e-6)
    # straight driving: s advances by v t exactly (x - axis path)
    states = model.rollout(
        [0, 0.3, 0, v, 0, 0, 0], np.zeros((20, 2)), 0.1, 2, l_r, wb, w.knots, w.coeffs
    )
    assert np.allclose(states[:, 6], states[:, 0], atol=1e-9)


# -- settings ----------------------------------------------------------------------------------
def test_weights_file_round_trip_and_errors(tmp_path):
    w = CaMpcWeights(q_s=0.3, q_c=0.02)
    f = tmp_path / "w.toml"
    f.write_text(weights_toml(w, "tuned"))
    assert load_weights(f) == w
    f.write_text("[weights]\nq_zz = 1.0\n")
    with pytest.raises(WeightsFileError, match="q_zz"):
        load_weights(f)
    with pytest.raises(WeightsFileError, match="does not exist"):
        load_weights(tmp_path / "nope.toml")
    with pytest.raises(PlannerOptionError, match="solver"):
        make_planner("ca-mpc", {"solver": "simplex"})
    with pytest.raises(PlannerOptionError, match="horizon_steps"):
        make_planner("ca-mpc", {"horizon_steps": 3.5})


# -- the planner ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ca_mpc():
    """At the request's target speed (`v_ref_from_target`, as urban-vru runs it), not Table 1's
    2.5 m/s: these cases drive at 5-8 m/s."""
    return CaMpcPlanner(CaMpcSettings(v_ref_from_target=True))


@pytest.mark.slow
def test_tracks_a_curved_lane_at_the_reference_speed(ca_mpc):
    """No obstacles: on a 40 m arc at 8 m/s (a_lat 1.6 m/s^2, below the curve-speed limit) the
    car keeps the speed and stays within 0.2 m of the centre line."""
    ca_mpc.reset()
    ref = arc_reference(40.0)
    ego = ego_state(0.0, 0.0, 0.0, 8.0)
    reqs, trajs, egos = closed_loop(ca_mpc, ref, ego, 8.0, 40)
    assert all(t.status is TrajectoryStatus.OK for t in trajs)
    for e in egos[10:]:
        r = math.hypot(e.x, e.y - 40.0)
        assert abs(40.0 - r) < 0.2
        assert e.speed == pytest.approx(8.0, abs=0.25)
    # the plan respects the model: curvature tan(delta) cos(beta) / L ~ 1 / R in the bend
    assert np.median(trajs[-1].curvature) == pytest.approx(1 / 40.0, rel=0.1)


@pytest.mark.slow
def test_stops_at_the_end_of_the_route(ca_mpc):
    ca_mpc.reset()
    ref = arc_reference(None, length=80.0)
    ref = type(ref)(
        s=ref.s,
        x=ref.x,
        y=ref.y,
        heading=ref.heading,
        curvature=ref.curvature,
        b_left=ref.b_left,
        b_right=ref.b_right,
        speed_limit=ref.speed_limit,
        route_length=30.0,
    )
    _, trajs, egos = closed_loop(ca_mpc, ref, ego_state(0.0, 0.0, 0.0, 5.0), 5.0, 90)
    stop = 30.0 - 1.95 - ca_mpc.settings.stop_margin
    assert egos[-1].speed < 0.5
    assert egos[-1].x == pytest.approx(stop, abs=1.0)
    assert max(e.x for e in egos) < stop + 0.6  # the progress bound: never past the stop point


@pytest.mark.slow
def test_keeps_its_chance_constraint_to_a_crossing_pedestrian(ca_mpc):
    """A pedestrian crosses 30 m ahead: the car slows and the clearance stays above the discs'
    radius (no collision), from what the CPMs say (no ground truth)."""
    ca_mpc.reset()
    ref = arc_reference(None)
    ped = lambda t: [(7, ObjectClass.PEDESTRIAN, 30.0, -4.0 + 1.3 * t, 0.0, 1.3, 0.3, 0.6)]
    _, trajs, egos = closed_loop(
        ca_mpc, ref, ego_state(0.0, 0.0, 0.0, 8.0), 8.0, 60, objects_at=ped
    )
    t = 0.1 * np.arange(len(egos))
    px, py = 30.0, -4.0 + 1.3 * t
    # front disc to pedestrian
    gap = np.hypot([e.x - px for e in egos], np.array([e.y for e in egos]) - py)
    assert np.min(gap) > 1.0
    # while the pedestrian is in the car's lane band, the car is wholly behind it: it passes
    # behind (or yields), never ahead through it
    ex = np.array([e.x for e in egos])
    in_band = np.abs(py) < 0.5 * 1.85 + 0.3
    assert np.all(ex[in_band] + 1.95 < px - 0.3)
    assert min(e.speed for e in egos) < 7.0  # it slowed down for it (from 8 m/s)
