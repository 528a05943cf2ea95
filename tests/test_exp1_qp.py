"""Issue 22, the CA-MPC's QP: the nlpsol called through its zero-copy buffer gives what the dict
call gives, bit for bit, with the stats of the one call; a previous solution whose multipliers
diverged (a QP hpipm could not solve) warm-starts the primal variables only; hpipm's options,
the new ones and, with `problem.QP_LEGACY`, the old ones."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from exp1_helpers import arc_reference, ego_state, request

from planners.ca_mpc import problem
from planners.ca_mpc.cycle import prepare
from planners.ca_mpc.local import LAM_WARM_MAX, LocalPlan, LocalPlanner, cold_start
from planners.ca_mpc.problem import LocalSolver
from planners.ca_mpc.settings import CaMpcSettings, CaMpcWeights


@pytest.fixture(scope="module")
def solvers():
    """The same problem twice: called through the buffer (the default) and as before (dict
    call, `legacy`)."""
    cfg = CaMpcSettings(v_ref_from_target=True)
    new, old = LocalSolver(cfg), LocalSolver(cfg)
    old.legacy = True
    return new, old


def _cycle(solver, t=0.0, x=0.0, speed=8.0, radius=40.0):
    req = request(t, ego_state(x, 0.3, 0.0, speed), arc_reference(radius), 8.0)
    return prepare(req, solver.cfg, CaMpcWeights(), solver.layout, [], None)


def _with_obstacle(solver, p, xy, r):
    lay = solver.layout
    p = p.copy()
    off = lay.n_common
    obs = p[off : off + lay.n_obs].reshape(solver.cfg.horizon_steps + 1, solver.cfg.n_obstacles, 6)
    obs[:, 0, :] = [xy[0], xy[1], r, 0.04, 0.0, 0.04]
    p[off : off + lay.n_obs] = obs.ravel()
    return p


def _same(a, b):
    for f in dataclasses.fields(a):
        if f.name in ("solve_time", "solve_cpu"):
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            assert va.tobytes() == vb.tobytes(), f.name
        else:
            assert va == vb, f.name


def test_buffered_call_is_the_dict_call_bit_for_bit(solvers):
    """A cold start, then three warm-started solves (multipliers passed on) past an obstacle:
    every field of every result identical, and the stats are the call's own (the buffer's
    counters add up over calls; at most sqp_iters QPs a solve)."""
    new, old = solvers
    cyc = _cycle(new)
    p = _with_obstacle(new, cyc.params, (14.0, 0.8), 1.0)
    w0 = cold_start(cyc, new.layout)
    res = {}
    for name, s in (("new", new), ("old", old)):
        out = [s.solve(p, cyc.x_init, w0, s_max=cyc.s_max)]
        for _ in range(3):
            r = out[-1]
            out.append(s.solve(p, cyc.x_init, r.w, r.lam_g, r.lam_x, cyc.s_max))
        res[name] = out
    for a, b in zip(res["new"], res["old"]):
        _same(a, b)
        assert np.all(np.isfinite(a.w))
    st = new._buf.stats()
    assert 1 <= st["n_call_QP"] <= new.cfg.sqp_iters
    assert 0.0 < st["t_proc_QP"] < 1.0


def test_diverged_multipliers_are_not_warm_started(solvers):
    """The warm start reuses the previous solution's multipliers when they are finite and at
    most LAM_WARM_MAX, else only its primal variables; before issue 22 (`qp_legacy`) always."""
    new, _ = solvers
    cyc = _cycle(new)
    res = new.solve(cyc.params, cyc.x_init, cold_start(cyc, new.layout), s_max=cyc.s_max)
    assert res.success
    xs, us = new.layout.split(res.w)
    local = LocalPlanner(new)

    def guess_with(lam_g, legacy=False):
        r = dataclasses.replace(res, lam_g=lam_g)
        local.previous = LocalPlan(states=xs, inputs=us, result=r, t=cyc.t)
        new.qp_legacy = legacy
        try:
            return local._guess(cyc)
        finally:
            new.qp_legacy = False

    w, lg, lx = guess_with(res.lam_g)
    assert lg is res.lam_g and lx is res.lam_x
    assert np.max(np.abs(res.lam_g)) <= LAM_WARM_MAX
    for bad in (1e40, np.nan, np.inf):
        diverged = res.lam_g.copy()
        diverged[100] = bad
        w2, lg2, lx2 = guess_with(diverged)
        assert lg2 is None and lx2 is None
        np.testing.assert_array_equal(w2, w)  # the primal warm start as before
        _, lg3, _ = guess_with(diverged, legacy=True)
        assert lg3 is diverged


def test_hpipm_options_new_and_before():
    cfg = CaMpcSettings()
    new = LocalSolver.__new__(LocalSolver)
    new.cfg, new.qp_legacy = cfg, False
    opts = new._solver_options([True])
    assert opts["qpsol"] == "hpipm"
    assert opts["qpsol_options"]["hpipm"] == problem.HPIPM_OPTIONS
    assert problem.HPIPM_OPTIONS["iter_max"] == 15
    new.qp_legacy = True
    assert new._solver_options([True])["qpsol_options"]["hpipm"]["iter_max"] == 30
    problem.QP_LEGACY = True
    try:
        s = LocalSolver(CaMpcSettings(horizon_steps=5))
    finally:
        problem.QP_LEGACY = False
    assert s.qp_legacy
    assert not LocalSolver(CaMpcSettings(horizon_steps=5)).qp_legacy
