"""The MPCC's stage-wise NLP and compiled derivatives (`planners/stagewise.py`, shared with EXP1)
are CasADi's own of the inline NLP (the same values up to rounding), compiled or in the virtual machine; without a compiler the planner uses CasADi's own
derivatives and plans the same."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from test_mpcc import pedestrian, request

from planners import stagewise
from planners.mpcc import MpccPlanner, _StageLayout
from planners.mpcc_settings import MpccSolver


@pytest.fixture(scope="module")
def planner():
    """A planner that has planned one cycle round a pedestrian (obstacle rows active)."""
    pl = MpccPlanner()
    req = request(objects=(pedestrian(10.0 + 1.95 + 25.0, -1.0, speed=0.0),))
    pl.plan(req)
    return pl


def _own(pl):
    """CasADi's own f, grad f, g, jac g and Gauss-Newton Hessian of the inline NLP."""
    nlp, r = pl._nlp, pl._residuals
    w, p = nlp["x"], nlp["p"]
    jr = ca.jacobian(r, w)
    sigma = ca.SX.sym("sigma")
    return ca.Function(
        "own",
        [w, p, sigma],
        [
            nlp["f"],
            ca.gradient(nlp["f"], w),
            nlp["g"],
            ca.jacobian(nlp["g"], w),
            2.0 * sigma * ca.mtimes(jr.T, jr),
        ],
    )


def _points(pl, rng, count=3):
    """The last warm start and random points around it (scaled variables), with its p."""
    w0 = pl._warm / pl._scale
    yield w0, pl._last_p
    for _ in range(count):
        yield w0 + rng.normal(0.0, 0.05, w0.size) * (1.0 + np.abs(w0) * 0.01), pl._last_p


def _close(a, b, rtol=1e-9):
    a, b = np.asarray(ca.DM(a).full()), np.asarray(ca.DM(b).full())
    assert a.shape == b.shape
    scale = max(1.0, float(np.max(np.abs(b))))
    np.testing.assert_allclose(a, b, rtol=0.0, atol=rtol * scale)


@pytest.mark.slow
@pytest.mark.parametrize("compile", [True, False], ids=["compiled", "vm"])
def test_stagewise_values_are_casadis_own(planner, compile):
    if compile and stagewise.compiler() is None:
        pytest.skip("no C compiler")
    pl = planner
    der = stagewise.StageDerivatives(
        pl.stage,
        pl.terminal,
        _StageLayout(pl.settings.steps, pl._npk),
        compile=compile,
        hessian="gauss-newton",
    )
    assert der.compiled is compile
    own = _own(pl)
    rng = np.random.default_rng(7)
    lam_g = rng.normal(size=pl._lbg.size)  # Gauss-Newton: the Hessian ignores them
    for w, p in _points(pl, rng):
        f, gf, g, jg, h = own(w, p, 0.7)
        fd, gfd, gd, jgd = der.jac_fg(w, p)
        _close(fd, f)
        _close(gfd, gf)
        _close(gd, g)
        _close(jgd, jg)
        _close(der.hess_lag(w, p, 0.7, lam_g), h)
        f2, g2 = der.fg(w, p)
        _close(f2, f)
        _close(g2, g)


@pytest.mark.slow
def test_the_default_planner_uses_the_compiled_derivatives(planner):
    if stagewise.compiler() is None:
        pytest.skip("no C compiler")
    assert planner.stagewise is not None and planner.stagewise.compiled
    old = MpccPlanner(solver=MpccSolver(codegen=False))
    assert old.stagewise is None


@pytest.mark.slow
def test_without_a_compiler_the_planner_plans_the_same(monkeypatch):
    """The virtual-machine path (CasADi's own derivatives) and the compiled one give the same
    plan of a closed-loop-like sequence (up to rounding)."""
    fast = MpccPlanner()
    monkeypatch.setattr(stagewise, "compiler", lambda: None)
    slow = MpccPlanner()
    assert slow.stagewise is None
    req = request(objects=(pedestrian(10.0 + 1.95 + 25.0, -1.0, speed=0.0),))
    for k in range(5):
        a, b = fast.plan(req), slow.plan(req)
        assert a.status == b.status
        assert np.abs(a.y - b.y).max() < 1e-6 and np.abs(a.speed - b.speed).max() < 1e-6
        req = request(
            t=0.1 * (k + 1),
            x=float(a.x[1]),
            y=float(a.y[1]),
            v=float(a.speed[1]),
            objects=req.objects,
            seq=k + 1,
        )
    assert fast.stats["fallbacks"] == slow.stats["fallbacks"]
