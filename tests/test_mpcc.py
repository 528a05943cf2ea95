"""The EXP8 MPCC on hand-made requests: tracking, replanning, obstacle radius, solver agreement."""

import math

import numpy as np
import pytest
from scipy.stats import chi2

from cosim.validation import trajectory_problem
from planners.mpcc import CHI2_2_95, MpccPlanner, obstacle_radius
from planners.mpcc_settings import MpccSettings, MpccSolver
from planners.registry import make_planner, planner_names
from v2x.plan import (
    EgoState,
    ObjectClass,
    ObjectState,
    PlanRequest,
    ReferenceWindow,
    TrajectoryStatus,
)


def request(t=0.0, x=10.0, y=-1.75, v=15.0, objects=(), friction=0.5, seq=0):
    s = np.arange(0.0, 400.0, 1.0)
    ref = ReferenceWindow(
        s=s,
        x=s,
        y=np.full_like(s, -1.75),
        heading=np.zeros_like(s),
        curvature=np.zeros_like(s),
        b_left=np.full_like(s, 1.75),
        b_right=np.full_like(s, 1.75),
        speed_limit=np.full_like(s, 20.0),
        route_length=500.0,
    )
    ego = EgoState(
        x=x,
        y=y,
        heading=0.0,
        speed=v,
        accel=0.0,
        steer=0.0,
        length=4.69,
        width=1.85,
        wheelbase=2.701,
        rear_to_cog=1.651,
        cog_to_front=1.95,
    )
    return PlanRequest(
        run="r",
        ego_id="EGO",
        seq=seq,
        t=t,
        ego=ego,
        target_speed=v,
        reference=ref,
        objects=tuple(objects),
        friction=friction,
    )


def pedestrian(x, y, speed=1.4, heading=math.pi / 2):
    return ObjectState(
        id="PED",
        cls=ObjectClass.PEDESTRIAN,
        x=x,
        y=y,
        heading=heading,
        speed=speed,
        accel=0.0,
        length=0.3,
        width=0.6,
    )


@pytest.fixture(scope="module")
def planner():
    """The formulation at convergence (ipopt); the real-time iteration is tested in
    tests/test_mpcc_rti.py."""
    return MpccPlanner(MpccSettings(max_iter=100), MpccSolver(plugin="ipopt"))


@pytest.mark.slow
def test_registered_and_its_options_are_its_settings():
    assert "mpcc" in planner_names()
    p = make_planner("mpcc", {"steps": 20, "q_contour": 3.0})
    assert isinstance(p, MpccPlanner) and p.settings.steps == 20 and p.settings.q_contour == 3.0
    assert p.settings.steps * p.settings.dt >= 2.0  # horizon of at least 2 s


def test_obstacle_radius_is_eq_5_11():
    assert CHI2_2_95 == pytest.approx(chi2.ppf(0.95, 2), rel=1e-12)
    r = obstacle_radius(0.3, 0.6, 0.09)
    assert r == pytest.approx(0.5 * math.hypot(0.3, 0.6) + math.sqrt(chi2.ppf(0.95, 2) * 0.09))
    assert obstacle_radius(0.3, 0.6, 0.0) == pytest.approx(0.5 * math.hypot(0.3, 0.6))


@pytest.mark.slow
def test_far_from_obstacles_it_tracks_the_given_trajectory(planner):
    planner.reset()
    for i in range(5):
        traj = planner.plan(request(t=0.1 * i, x=10.0 + 1.5 * i, seq=i))
    assert planner.mode == "track"
    assert traj.status is TrajectoryStatus.OK
    assert trajectory_problem(traj, request(t=0.4, x=16.0)) is None
    assert np.abs(traj.y + 1.75).max() < 0.01  # on the lane centre
    assert np.abs(traj.speed - 15.0).max() < 0.1
    assert traj.duration == pytest.approx(2.0)
    for key in ("steer", "fx", "steer_rate", "fx_rate"):
        assert traj.controls[key].size == traj.t.size
    # the planned force holds the speed against the drag, about C_d0 + rho C_d1 A_f v^2 / 2
    assert traj.controls["fx"][5] == pytest.approx(
        45.0 + 0.5 * 1.204 * 0.25 * 2.4 * 15.0**2, rel=0.05
    )


@pytest.mark.slow
def test_a_pedestrian_in_the_lane_makes_it_replan_and_swerve_clear(planner):
    planner.reset()
    ped = pedestrian(10.0 + 1.95 + 35.0, -1.75, speed=0.0)
    for i in range(8):
        traj = planner.plan(request(t=0.1 * i, x=10.0 + 1.5 * i, objects=(ped,), seq=i))
    assert planner.mode == "replan"
    s = planner.settings
    R = obstacle_radius(0.3, 0.6, s.pos_var + s.pos_var_per_m * 30.0)
    # every disc of the planned footprint keeps clear of the inflated circle
    L, W, c2c = 4.69, 1.85, 1.95 - 4.69 / 2
    r_disc = math.hypot(L / (2 * s.discs), W / 2)
    for j in range(s.discs):
        off = c2c + L * ((2 * j + 1) / (2 * s.discs) - 0.5)
        d = np.hypot(
            traj.x + off * np.cos(traj.heading) - ped.x, traj.y + off * np.sin(traj.heading) - ped.y
        )
        assert d.min() > R + r_disc - 0.05
    assert traj.y.max() > -1.75 + 1.0  # it went round on the left (the oncoming lane)


@pytest.mark.slow
def test_infeasible_given_trajectory_triggers_replanning(planner):
    """A given trajectory braking harder than mu g cannot be followed: replan."""
    planner.reset()
    stopped_car = ObjectState(
        id="CAR",
        cls=ObjectClass.VEHICLE,
        x=40.0,
        y=-1.75,
        heading=0.0,
        speed=0.0,
        accel=0.0,
        length=4.5,
        width=1.8,
    )
    planner.plan(request(objects=(stopped_car,), friction=0.3))
    assert planner.mode == "replan"


@pytest.mark.slow
def test_exact_and_gauss_newton_hessians_reach_the_same_plan():
    a = MpccPlanner(MpccSettings(max_iter=200), MpccSolver(plugin="ipopt", hessian="exact"))
    b = MpccPlanner(MpccSettings(max_iter=200), MpccSolver(plugin="ipopt", hessian="gauss-newton"))
    ped = pedestrian(10.0 + 1.95 + 40.0, -4.0, speed=1.0)
    for i in range(3):
        req = request(t=0.1 * i, x=10.0 + 1.5 * i, objects=(ped,), seq=i)
        ta, tb = a.plan(req), b.plan(req)
    assert ta.status is TrajectoryStatus.OK and tb.status is TrajectoryStatus.OK
    assert np.abs(ta.x - tb.x).max() < 0.05 and np.abs(ta.y - tb.y).max() < 0.05
    assert np.abs(ta.speed - tb.speed).max() < 0.05


@pytest.mark.slow
@pytest.mark.parametrize(
    "solver",
    [
        MpccSolver(plugin="sqpmethod", qpsol="qrqp", sqp_iterations=None),
        MpccSolver(plugin="sqpmethod", sqp_iterations=None, fallback="none"),
        MpccSolver(plugin="fatrop"),
    ],
    ids=["sqpmethod-qrqp", "sqpmethod-hpipm", "fatrop"],
)
def test_every_solver_plugin_agrees_with_ipopt_on_a_tracking_plan(solver):
    a = MpccPlanner(MpccSettings(max_iter=100), MpccSolver(plugin="ipopt"))
    b = MpccPlanner(MpccSettings(max_iter=100), solver)
    req = request(x=10.0, y=-1.0, v=14.0)  # 0.75 m left of the lane centre: it steers back
    ta, tb = a.plan(req), b.plan(req)
    assert ta.status is TrajectoryStatus.OK and tb.status is TrajectoryStatus.OK
    assert np.abs(ta.y - tb.y).max() < 0.02 and np.abs(ta.speed - tb.speed).max() < 0.02
    assert ta.y[-1] < -1.0  # towards -1.75
