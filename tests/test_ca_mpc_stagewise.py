"""The stage-wise NLP and derivatives of the EXP1 problem (`planners/stagewise.py`) are
the whole NLP's and CasADi's own of it (same sparsity, same values), compiled or not; compiled code is cached on
disk by its source's hash; without a working compiler the solver falls back to the virtual
machine and solves the same."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from exp1_helpers import arc_reference, ego_state, request
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import stagewise
from planners.ca_mpc.cycle import prepare
from planners.ca_mpc.local import cold_start
from planners.ca_mpc.problem import LocalSolver
from planners.ca_mpc.settings import CaMpcSettings, CaMpcWeights


@pytest.fixture(scope="module")
def problem():
    """A solver, CasADi's own derivative functions of its NLP, and the stage-wise ones
    (compiled, and in the virtual machine)."""
    solver = LocalSolver(CaMpcSettings(codegen=False))
    nlp = solver._nlp
    lag_f, lag_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", nlp["g"].numel())
    lag = lag_f * nlp["f"] + ca.dot(lag_g, nlp["g"])
    own = {
        "hess": ca.Function(
            "h", [nlp["x"], nlp["p"], lag_f, lag_g], [ca.hessian(lag, nlp["x"])[0]]
        ),
        "jac": ca.Function(
            "j",
            [nlp["x"], nlp["p"]],
            [nlp["f"], ca.gradient(nlp["f"], nlp["x"]), nlp["g"], ca.jacobian(nlp["g"], nlp["x"])],
        ),
    }
    compiled = stagewise.StageDerivatives(
        solver.stage, solver.terminal, solver.layout, compile=True
    )
    vm = stagewise.StageDerivatives(solver.stage, solver.terminal, solver.layout, compile=False)
    return solver, own, compiled, vm


def _point(solver, rng):
    """A parameter vector with obstacles and half-spaces in use, and a point near the path."""
    req = request(0.0, ego_state(0.0, 0.3, 0.0, 8.0), arc_reference(40.0), 8.0)
    cyc = prepare(req, solver.cfg, CaMpcWeights(), solver.layout, [], None)
    lay = solver.layout
    obs = lay.empty_obstacles()
    obs[:, :2, 0] = rng.uniform(5, 40, 2)
    obs[:, :2, 1] = rng.uniform(-2, 4, 2)
    obs[:, :2, 2] = rng.uniform(0.5, 2.0, 2)
    obs[:, :2, 3] = obs[:, :2, 5] = rng.uniform(0.01, 0.5, 2)
    hom = lay.empty_homotopy()
    hom[:, 0, :] = [0.0, 1.0, rng.uniform(-2, 2)]
    p = lay.pack(
        cyc.window, cyc.l_r, cyc.wheelbase, 1.2, cyc.discs.offsets, CaMpcWeights(), obs, hom
    )
    w = cold_start(cyc, lay) + rng.normal(0.0, 0.2, lay.nw)
    return w, p


@pytest.mark.slow
@pytest.mark.parametrize("which", ["compiled", "vm"])
@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_stagewise_derivatives_are_the_nlps_own(problem, which, seed):
    """The stage-wise Hessian and Jacobian, compiled to C (`compiled`) and in CasADi's virtual
    machine (`vm`), equal the whole NLP's own. Without a C compiler the `compiled` id skips: its
    functions would be the virtual machine's, and comparing them would check `vm` twice."""
    solver, own, compiled, vm = problem
    if which == "compiled" and stagewise.compiler() is None:
        pytest.skip("no C compiler on this machine: the compiled derivatives cannot be checked")
    der = compiled if which == "compiled" else vm
    assert der.compiled == (which == "compiled")
    rng = np.random.default_rng(seed)
    w, p = _point(solver, rng)
    lam_g = rng.normal(0.0, 1.0, solver.lbg.size)
    lam_f = rng.uniform(0.5, 2.0)
    ref_h = own["hess"](w, p, lam_f, lam_g)
    ref_j = own["jac"](w, p)
    h = der.hess_lag(w, p, lam_f, lam_g)
    assert der.hess_lag.sparsity_out(0) == own["hess"].sparsity_out(0)
    assert np.allclose(ca.densify(h).full(), ca.densify(ref_h).full(), rtol=1e-9, atol=1e-9)
    f, g = der.fg(w, p)
    assert float(f) == pytest.approx(float(ref_j[0]), rel=1e-12)
    assert np.allclose(np.asarray(g).ravel(), np.asarray(ref_j[2]).ravel(), rtol=1e-12, atol=1e-12)
    got = der.jac_fg(w, p)
    for i in range(4):
        assert der.jac_fg.sparsity_out(i) == own["jac"].sparsity_out(i)
        assert np.allclose(
            ca.densify(got[i]).full(), ca.densify(ref_j[i]).full(), rtol=1e-9, atol=1e-9
        )


@pytest.mark.slow
def test_compiled_code_is_cached_by_its_source(tmp_path, monkeypatch):
    if stagewise.compiler() is None:
        pytest.skip("no C compiler on this machine")
    monkeypatch.setenv("COSIM_CACHE_DIR", str(tmp_path))
    x = ca.SX.sym("x", 3)
    f = ca.Function("cache_probe", [x], [ca.sin(x) * ca.dot(x, x)])
    g, ok = stagewise.compiled(f)
    assert ok
    libs = sorted((tmp_path / "casadi").glob("cache_probe_*.so"))
    assert len(libs) == 1
    stamp = libs[0].stat().st_mtime_ns
    g2, ok2 = stagewise.compiled(f)  # the same source: loaded, not rebuilt
    assert ok2 and libs[0].stat().st_mtime_ns == stamp
    assert np.allclose(
        np.asarray(g([0.1, -2.0, 3.0])).ravel(), np.asarray(f([0.1, -2.0, 3.0])).ravel(), rtol=1e-14
    )
    h = ca.Function("cache_probe", [x], [ca.cos(x)])  # other code, same name: another file
    h2, _ = stagewise.compiled(h)
    assert len(list((tmp_path / "casadi").glob("cache_probe_*.so"))) == 2
    # both loaded in one process, each computes its own function
    pt = [0.1, -2.0, 3.0]
    assert np.allclose(np.asarray(h2(pt)).ravel(), np.cos(pt), rtol=1e-14)
    assert np.allclose(np.asarray(g(pt)).ravel(), np.asarray(f(pt)).ravel(), rtol=1e-14)


@pytest.mark.slow
def test_a_failing_compiler_falls_back_to_the_virtual_machine(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "false")  # exists, and fails
    x = ca.SX.sym("x")
    f = ca.Function("fallback_probe", [x], [x * x])
    g, ok = stagewise.compiled(f)
    assert not ok and g is f
    assert not list((tmp_path / "casadi").glob("*.so"))
    monkeypatch.delenv("CC")
    monkeypatch.delenv("COSIM_CACHE_DIR")
    fast = LocalSolver(CaMpcSettings())
    monkeypatch.setattr(stagewise, "compiler", lambda: None)
    solver = LocalSolver(CaMpcSettings())
    assert not solver.compiled
    # both solve a cold start on a bend to the same point
    req = request(0.0, ego_state(0.0, 0.3, 0.0, 8.0), arc_reference(40.0), 8.0)
    cyc = prepare(req, solver.cfg, CaMpcWeights(), solver.layout, [], None)
    w0 = cold_start(cyc, solver.layout)
    a = solver.solve(cyc.params, cyc.x_init, w0, s_max=cyc.s_max)
    b = fast.solve(cyc.params, cyc.x_init, w0, s_max=cyc.s_max)
    assert a.success and b.success
    assert np.allclose(a.w, b.w, rtol=1e-7, atol=1e-7) and a.cost == pytest.approx(b.cost, rel=1e-9)
