"""The sqp-hpipm solver of the EXP1 local planner: its SQP iterations really move the guess
(they used not to: with eigen-clip convexification every hpipm QP failed and the guess came
back unchanged), and its feasibility check, the inputs rolled out through the stage dynamics
and judged on the collision / road rows in metres."""

from __future__ import annotations

import numpy as np
import pytest
from exp1_helpers import arc_reference, ego_state, request

from planners.ca_mpc.cycle import prepare
from planners.ca_mpc.local import cold_start
from planners.ca_mpc.problem import LocalSolver
from planners.ca_mpc.settings import CaMpcSettings, CaMpcWeights


@pytest.fixture(scope="module")
def solvers():
    """At the request's target speed (8 m/s, `v_ref_from_target`): the reference is the current
    speed, as the cold-start case below assumes (Table 1's 2.5 m/s would brake from 8 m/s)."""
    return {
        it: LocalSolver(CaMpcSettings(solver="sqp-hpipm", sqp_iters=it, v_ref_from_target=True))
        for it in (1, 3)
    }


def _cycle(solver, speed=8.0, radius=None):
    ref = arc_reference(radius)
    req = request(0.0, ego_state(0.0, 0.3, 0.0, speed), ref, 8.0)
    return prepare(req, solver.cfg, CaMpcWeights(), solver.layout, [], None)


def test_default_is_sqp_hpipm_with_a_few_iterations():
    cfg = CaMpcSettings()
    assert cfg.solver == "sqp-hpipm" and cfg.sqp_iters >= 2
    with pytest.raises(ValueError, match="sqp_iters"):
        CaMpcSettings(sqp_iters=0)


@pytest.mark.slow
@pytest.mark.parametrize("radius", [None, 40.0])
def test_iterations_close_the_defects_of_a_cold_start(solvers, radius):
    """A cold start (the reference at the current speed: a guess with dynamics defects on a
    bend) is turned into a point whose states are its inputs' rollout: more SQP iterations,
    smaller defects, and after 3 they are below a centimetre."""
    defects = {}
    for it, solver in solvers.items():
        cyc = _cycle(solver, radius=radius)
        w0 = cold_start(cyc, solver.layout)
        res = solver.solve(cyc.params, cyc.x_init, w0, s_max=cyc.s_max)
        assert np.all(np.isfinite(res.w))
        assert not np.allclose(res.w, np.clip(w0, solver.lbx, solver.ubx))  # it moved
        roll = solver.rollout(res.w, cyc.params, cyc.x_init)
        defects[it] = float(np.max(np.abs(roll - res.w)))
        assert res.success and res.violation <= solver.cfg.feas_tol
    assert defects[3] < 1e-2
    assert defects[3] <= defects[1] + 1e-9


@pytest.mark.slow
def test_rollout_is_the_stage_dynamics(solvers):
    """rollout() re-integrates the inputs: applied to its own output it is a fixed point, and
    its first state is x_init."""
    solver = solvers[3]
    cyc = _cycle(solver)
    w = cold_start(cyc, solver.layout)
    r1 = solver.rollout(w, cyc.params, cyc.x_init)
    r2 = solver.rollout(r1, cyc.params, cyc.x_init)
    np.testing.assert_allclose(r1, r2, atol=1e-12)
    np.testing.assert_allclose(solver.layout.split(r1)[0][0], cyc.x_init)


def _with_obstacle(solver, cyc, xy, r):
    """The cycle's parameters with obstacle slot 0 standing at xy with radius r, no covariance."""
    lay = solver.layout
    p = cyc.params.copy()
    off = lay.n_spline + lay.n_vehicle + lay.n_weights
    obs = p[off : off + lay.n_obs].reshape(solver.cfg.horizon_steps + 1, solver.cfg.n_obstacles, 6)
    obs[:, 0, :] = [xy[0], xy[1], r, 0.0, 0.0, 0.0]
    p[off : off + lay.n_obs] = obs.ravel()
    return p


@pytest.mark.slow
@pytest.mark.parametrize("r", [0.8, 1.65])
def test_rollout_violation_measures_an_obstacle_overlap_in_metres(solvers, r):
    """A static obstacle of radius r on the path 20 m ahead: driving straight on through it
    (zero inputs, slack 0) violates its disc rows by r, up to the discs' spacing along the
    heading; a car standing still violates nothing; a solution judged feasible keeps every
    disc centre r (less slack and tolerance) from it, whether it stops or passes beside it."""
    solver = solvers[3]
    cyc = _cycle(solver, speed=8.0)
    p = _with_obstacle(solver, cyc, (20.0, 0.3), r)
    n = solver.cfg.horizon_steps
    through = cold_start(cyc, solver.layout)
    xs, us = solver.layout.split(through)
    through = solver.layout.join(xs, np.zeros_like(us))
    viol = solver.rollout_violation(through, p, cyc.x_init)
    assert (
        r - 0.9 <= viol <= r + 1e-3
    )  # 8 m/s x 0.2 s = 1.6 m between stages: a disc lands within 0.8 m
    standing = cyc.x_init.copy()
    standing[3] = 0.0
    w_stand = solver.layout.join(np.tile(standing, (n + 1, 1)), np.zeros_like(us))
    assert solver.rollout_violation(w_stand, p, standing) == 0.0
    res = solver.solve(p, cyc.x_init, cold_start(cyc, solver.layout), s_max=cyc.s_max)
    if res.success:
        xs_sol = solver.layout.split(solver.rollout(res.w, p, cyc.x_init))[0][1:n]
        for off in cyc.discs.offsets:
            cx = xs_sol[:, 0] + off * np.cos(xs_sol[:, 2])
            cy = xs_sol[:, 1] + off * np.sin(xs_sol[:, 2])
            gap = np.hypot(cx - 20.0, cy - 0.3)
            assert np.min(gap) >= r - solver.cfg.slack_max - solver.cfg.feas_tol - 1e-6
