"""The EXP1 planner's vectorised rollouts (`planners/ca_mpc/rollout.py`) compute what the
Python loops they replace computed: `sample_rollout` is `model.rollout`, `StageRollout` is the
problem's stage function applied stage after stage."""

from __future__ import annotations

import math

import numpy as np
import pytest
from exp1_helpers import arc_reference, ego_state, request
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.ca_mpc import model, spline
from planners.ca_mpc.cycle import prepare
from planners.ca_mpc.problem import LocalSolver
from planners.ca_mpc.rollout import sample_rollout
from planners.ca_mpc.settings import CaMpcSettings, CaMpcWeights

L_R, WB = 1.651, 2.701


def _window(radius):
    ref = arc_reference(radius)
    return spline.fit_window(
        ref.s, ref.x, ref.y, ref.heading, ref.b_left, ref.b_right, ref.speed_limit, -2.0, 80.0, 5
    )


WINDOWS = {r: _window(r) for r in (None, 25.0, 60.0)}


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(
    radius=st.sampled_from([None, 25.0, 60.0]),
    seed=st.integers(0, 2**31),
    n=st.integers(1, 40),
    substeps=st.integers(1, 3),
    dt=st.floats(0.05, 0.3),
)
def test_sample_rollout_is_the_float_model(radius, seed, n, substeps, dt):
    rng = np.random.default_rng(seed)
    w = WINDOWS[radius]
    x0 = np.array(
        [
            rng.uniform(-1, 5),
            rng.uniform(-1, 1),
            rng.uniform(-0.3, 0.3),
            rng.uniform(0, 14),
            rng.uniform(-3, 2),
            rng.uniform(-0.4, 0.4),
            rng.uniform(0, 10),
        ]
    )
    inputs = np.column_stack([rng.normal(0, 1.5, n), rng.normal(0, 0.2, n), rng.uniform(0, 0.1, n)])
    ref = model.rollout(x0, inputs[:, :2], dt, substeps, L_R, WB, w.knots, w.coeffs)
    got = sample_rollout(x0, inputs, dt, substeps, L_R, WB, w.knots, w.coeffs)
    assert got.shape == (n * substeps + 1, model.NX)
    assert np.allclose(got, ref, rtol=1e-12, atol=1e-9)


def test_sample_rollout_circles_at_the_kinematic_radius():
    """Constant steering, no jerk: the reference point stays on the kinematic circle."""
    delta, v = 0.1, 5.0
    beta = math.atan(L_R / WB * math.tan(delta))
    radius = WB / (math.cos(beta) * math.tan(delta))
    t_q = (math.pi / 2) * radius / v
    w = WINDOWS[None]
    states = sample_rollout(
        [0.0, 0.0, 0.0, v, 0.0, delta, 0.0],
        np.zeros((100, 2)),
        t_q / 100,
        2,
        L_R,
        WB,
        w.knots,
        w.coeffs,
    )
    assert states[-1, 2] == pytest.approx(math.pi / 2, abs=1e-6)
    r = np.hypot(states[:, 0] + radius * math.sin(beta), states[:, 1] - radius * math.cos(beta))
    assert np.allclose(r, radius, atol=1e-6)


@pytest.fixture(scope="module")
def solver():
    return LocalSolver(CaMpcSettings())


@pytest.mark.slow
@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_stage_rollout_is_the_stage_function_stage_after_stage(solver, seed):
    rng = np.random.default_rng(seed)
    req = request(0.0, ego_state(0.0, 0.3, 0.0, 8.0), arc_reference(40.0), 8.0)
    cyc = prepare(req, solver.cfg, CaMpcWeights(), solver.layout, [], None)
    n = solver.cfg.horizon_steps
    us = np.column_stack([rng.normal(0, 1.0, n), rng.normal(0, 0.1, n), rng.uniform(0, 0.1, n)])
    xs = [cyc.x_init]
    for k in range(n):
        xs.append(np.asarray(solver._step(xs[-1], us[k], cyc.params)).ravel())
    w = solver.layout.join(np.zeros((n + 1, model.NX)), us)
    got, got_us = solver.layout.split(solver.rollout(w, cyc.params, cyc.x_init))
    assert np.allclose(got, np.array(xs), rtol=1e-12, atol=1e-9)
    assert np.array_equal(got_us, us)


@pytest.mark.slow
@settings(max_examples=30, deadline=None)
@given(
    radius=st.sampled_from([None, 25.0, 60.0]),
    s=st.floats(-10.0, 100.0),
    extend=st.sampled_from(["hold", "linear"]),
)
def test_selected_segment_spline_is_the_per_segment_one(radius, s, extend):
    """The CasADi spline (segment selected first, one polynomial) gives the float values of
    every channel and derivative, before the first knot, inside and past the last one."""
    import casadi as ca

    w = WINDOWS[radius]
    sym = ca.SX.sym("s")
    for name in spline.CHANNELS:
        exprs = spline.evaluate_many(
            list(w.knots), [list(r) for r in w.coeffs[name]], sym, (0, 1, 2), extend, ca
        )
        got = np.asarray(ca.Function("f", [sym], [ca.vertcat(*exprs)])(s)).ravel()
        ref = [float(spline.evaluate(w.knots, w.coeffs[name], s, d, extend)) for d in (0, 1, 2)]
        assert np.allclose(got, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31), scale=st.sampled_from([1.0, 1e200]))
def test_compiled_rollout_rows_are_the_nlps_rows_at_the_rollout(solver, seed, scale):
    """The stage-wise (compiled) rows along a rollout are the NLP's constraint rows at
    join(rollout, inputs), non-finite where those are (an overflowing rollout)."""
    rng = np.random.default_rng(seed)
    req = request(0.0, ego_state(0.0, 0.3, 0.0, 8.0), arc_reference(40.0), 8.0)
    cyc = prepare(req, solver.cfg, CaMpcWeights(), solver.layout, [], None)
    n = solver.cfg.horizon_steps
    us = np.column_stack(
        [rng.normal(0, 1.0, n) * scale, rng.normal(0, 0.1, n), rng.uniform(0, 0.1, n)]
    )
    got = solver._rollout.rows(cyc.x_init, us, cyc.params)
    w = solver.rollout(solver.layout.join(np.zeros((n + 1, model.NX)), us), cyc.params, cyc.x_init)
    ref = np.asarray(solver._rows(w, cyc.params)).ravel()
    assert solver._rollout.compiled == solver.compiled
    fin = np.isfinite(ref)
    assert np.array_equal(np.isfinite(got), fin)
    assert np.allclose(got[fin], ref[fin], rtol=1e-12, atol=1e-9)
