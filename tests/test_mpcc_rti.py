"""The MPCC's real-time iteration (sqpmethod + hpipm, the default solver) against converged
ipopt solves of the same NLP: the hpipm layout, full-step convergence, RTI tracking of the
solution along a feedback sequence, the fallback and its count."""

import dataclasses
import math

import numpy as np
import pytest
from test_mpcc import pedestrian, request

from planners.mpcc import MpccPlanner
from planners.mpcc_settings import MpccSettings, MpccSolver
from planners.vehicle.single_track import NX
from v2x.plan import TrajectoryStatus


@pytest.fixture(scope="module")
def ipopt():
    return MpccPlanner(MpccSettings(max_iter=100), MpccSolver(plugin="ipopt"))


@pytest.fixture(scope="module")
def rti():
    return MpccPlanner()


@pytest.mark.slow
def test_the_default_solver_is_the_rti_with_a_fallback(rti):
    sol = rti.solver_settings
    assert sol.plugin == "sqpmethod" and sol.qpsol == "hpipm" and sol.sqp_iterations == 1
    assert sol.hessian == "gauss-newton" and sol.fallback == "sqp" and rti._fallback is not None


@pytest.mark.slow
def test_the_hpipm_layout_keeps_a_dummy_stage_after_x_n(rti):
    """u_N = [0, 0, slack] and x_{N+1} = x_N; the trajectory still has N + 1 points."""
    rti.reset()
    traj = rti.plan(request(x=10.0, y=-1.0, v=14.0))
    N, stride = rti.settings.steps, rti._stride
    w = rti._warm
    assert w.size == (N + 1) * stride + NX
    np.testing.assert_allclose(w[(N + 1) * stride :], w[N * stride : N * stride + NX], atol=1e-6)
    assert np.all(w[N * stride + NX : N * stride + NX + 2] == 0.0)
    assert traj.t.size == N + 1 and traj.duration == pytest.approx(N * rti.settings.dt)


@pytest.mark.slow
def test_full_steps_converge_to_the_ipopt_solution(ipopt):
    """SQP with full Gauss-Newton steps (no line search), iterated on one request, reaches
    the same optimum as ipopt: the QP layout and the Hessian are those of the NLP."""
    many = MpccPlanner(
        MpccSettings(max_iter=100),
        MpccSolver(sqp_iterations=25, fallback="none", rti_line_search=0, rti_extra_iterations=0),
    )
    req = request(x=10.0, y=-1.0, v=14.0)
    ipopt.reset()
    ta, tb = ipopt.plan(req), many.plan(req)
    assert tb.status is TrajectoryStatus.OK
    assert np.abs(ta.y - tb.y).max() < 0.02 and np.abs(ta.speed - tb.speed).max() < 0.02
    assert np.abs(ta.controls["steer"] - tb.controls["steer"]).max() < 2e-3


def _fed_back(req, traj, dt=0.1):
    """The next request with the ego where the plan put it one stage on (an ideal plant)."""
    ego = dataclasses.replace(
        req.ego,
        x=float(traj.x[1]),
        y=float(traj.y[1]),
        heading=float(traj.heading[1]),
        speed=float(traj.speed[1]),
        steer=float(traj.controls["steer"][1]),
        accel=float(traj.accel[1]),
    )
    return dataclasses.replace(req, t=req.t + dt, seq=req.seq + 1, ego=ego)


@pytest.mark.slow
def test_one_step_per_cycle_tracks_the_converged_solution(rti, ipopt):
    """Steering back to the lane centre from 0.75 m off, one SQP step per cycle: after a few
    cycles along the closed loop the RTI plan is the converged plan of that cycle's request."""
    rti.reset()
    req = request(x=10.0, y=-1.0, v=14.0)
    for _ in range(12):
        traj = rti.plan(req)
        req = _fed_back(req, traj)
    assert rti.stats["fallbacks"] == 0
    ipopt.reset()
    ref = ipopt.plan(req)
    traj = rti.plan(req)
    assert abs(req.ego.y + 1.75) > 0.05  # still steering back: the test is not trivial
    assert np.abs(traj.y - ref.y).max() < 0.05 and np.abs(traj.speed - ref.speed).max() < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("fallback", ["ipopt", "sqp"])
def test_a_rejected_step_falls_back_and_is_counted(ipopt, fallback):
    """With no violation allowed every RTI step is rejected: each cycle is then solved by the
    fallback (ipopt, or the SQP with its line search given enough iterations here) from the
    same guess, so the plan is ipopt's converged one."""
    strict = MpccPlanner(
        MpccSettings(max_iter=100),
        MpccSolver(
            rti_tolerance=0.0, rti_max_violation=0.0, fallback=fallback, fallback_iterations=30
        ),
    )
    req = request(x=10.0, y=-1.0, v=14.0)
    ipopt.reset()
    ta, tb = ipopt.plan(req), strict.plan(req)
    assert strict.stats["fallbacks"] == strict.stats["solves"] == 1
    assert tb.status is TrajectoryStatus.OK
    assert np.abs(ta.y - tb.y).max() < 2e-3 and np.abs(ta.speed - tb.speed).max() < 2e-3


@pytest.mark.slow
def test_without_fallback_a_poor_step_is_returned_degraded():
    p = MpccPlanner(MpccSettings(), MpccSolver(fallback="none", rti_tolerance=0.0))
    traj = p.plan(request(x=10.0, y=-1.0, v=14.0))  # cold start: one step is not converged
    assert p._fallback is None and p.stats["fallbacks"] == 0
    assert traj.status is TrajectoryStatus.DEGRADED and p.stats["failures"] == 1


@pytest.mark.parametrize(
    "bad",
    [
        dict(sqp_iterations=0),
        dict(qp_iter_max=0),
        dict(rti_tolerance=-1.0),
        dict(rti_tolerance=1.0, rti_max_violation=0.5),
    ],
)
def test_bad_solver_settings_are_refused(bad):
    with pytest.raises(ValueError, match="MPCC solver"):
        MpccPlanner(solver=MpccSolver(**bad))


@pytest.mark.slow
def test_the_rti_goes_round_a_pedestrian_standing_on_the_path(rti):
    """A pedestrian still on the lane centre: through its centre the guess gives a Newton step
    no lateral direction (it would brake into the softened constraint); the guess starts at
    the circle's left edge instead, and along the closed loop (an ideal plant) the ego goes
    round on the left, as converged ipopt does. (Neither keeps the footprints apart here: with
    ipopt at 100 iterations the ego's rectangle also touches the pedestrian's in this loop, the
    obstacle rows being softened; that is the formulation's, not the solver's.)"""
    rti.reset()
    ped = pedestrian(10.0 + 1.95 + 35.0, -1.75, speed=0.0)
    req = request(objects=(ped,))
    y_max = -math.inf
    for _ in range(30):
        traj = rti.plan(req)
        req = _fed_back(req, traj)
        e = req.ego
        y_max = max(y_max, e.y)
    assert rti.stats["symmetry_breaks"] >= 1
    assert req.ego.x > ped.x + 5.0  # past it
    assert y_max > -1.75 + 1.0


@pytest.mark.slow
def test_the_rti_qp_preset_is_its_own_setting():
    """`rti_hpipm_mode` sets the real-time iteration's QPs (another preset, another step), and
    not a converging SQP's (`sqp_iterations` None: the same plan bit for bit). The fallback
    keeps `hpipm_mode`: test_a_rejected_step_falls_back_and_is_counted[sqp] fails when it
    takes the real-time preset."""
    req = request(x=10.0, y=-1.0, v=14.0)
    a = MpccPlanner(solver=MpccSolver(rti_hpipm_mode="speed_abs")).plan(req)
    b = MpccPlanner(solver=MpccSolver(rti_hpipm_mode="speed")).plan(req)
    assert not np.array_equal(a.y, b.y)
    conv = [
        MpccPlanner(solver=MpccSolver(sqp_iterations=None, rti_hpipm_mode=m)).plan(req)
        for m in ("speed_abs", "robust")
    ]
    assert np.array_equal(conv[0].y, conv[1].y) and np.array_equal(conv[0].speed, conv[1].speed)
