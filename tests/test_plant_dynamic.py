"""The EXP8 dynamic plant, the feed-through controller and the [plant] scenario table."""

import numpy as np
import pytest

from cosim.control import ControlSettings
from cosim.control_feedthrough import FeedThroughController
from cosim.errors import ScenarioError
from cosim.plant import PlantState
from cosim.plant_dynamic import DynamicPlant, ego_model
from cosim.scenario import load_scenario_file
from planners.models import VehicleParams
from planners.mpcc import MpccPlanner
from planners.mpcc_settings import MpccSolver
from planners.vehicle.params import G
from v2x.plan import EgoState, PlanRequest, ReferenceWindow

P = VehicleParams()

GOOD = """
[scenario]
description = "test"
net = "x.net.xml"
friction = 0.5

[[ego]]
id = "EGO"
route = ["a", "b"]
"""


def load(folder, extra):
    p = folder / "scenario.toml"
    p.write_text(GOOD + extra)
    return load_scenario_file(p)


def test_plant_table_selects_model_controller_and_belief(folder):
    scen = load(
        folder,
        '\n[plant]\nmodel = "dynamic"\ncontroller = "feed-through"\nplanner_friction = 0.7\n',
    )
    assert scen.plant.model == "dynamic" and scen.plant.controller == "feed-through"
    assert scen.planner_friction == 0.7 and scen.info.friction == 0.5
    assert load(folder, "").planner_friction == 0.5  # default: the road's


@pytest.mark.parametrize(
    "extra, words",
    [
        ('\n[plant]\nmodle = "dynamic"\n', ["'modle'", "allowed keys", "model"]),
        ('\n[plant]\nmodel = "bicycle"\n', ["'model'", "'kinematic'", "'dynamic'"]),
        ("\n[plant]\nplanner_friction = 3.0\n", ["planner_friction", "(0, 1.5]"]),
    ],
)
def test_bad_plant_table_says_what_is_wrong(folder, extra, words):
    with pytest.raises(ScenarioError) as exc:
        load(folder, extra)
    msg = str(exc.value)
    assert "[plant]" in msg and "\n" not in msg
    for w in words:
        assert w in msg


def test_full_braking_stops_within_the_friction_closed_form():
    """Straight-line braking at the friction limit: the stop lies between v^2 / (2 mu g) (ideal)
    and that plus the force ramp's distance (at max_jerk) and minus nothing else."""
    mu, v0 = 0.5, 15.0
    plant = DynamicPlant(P, PlantState(x=0.0, y=0.0, psi=0.0, v=v0), friction=mu)
    dt, t = 0.05, 0.0
    while plant.state.v > 0.0 and t < 10.0:
        plant.step(-20.0, 0.0, dt)
        t += dt
    d = plant.state.x
    ideal = v0**2 / (2 * mu * G)
    ramp = mu * G / plant.max_jerk  # time to build the braking force
    assert ideal * 0.97 < d < ideal + v0 * ramp  # drag helps a little, the ramp costs
    assert plant.state.v == 0.0 and abs(plant.state.y) < 1e-9
    for _ in range(10):  # and it stays stopped
        plant.step(-2.0, 0.0, dt)
    assert plant.state.x == d


def test_steady_cornering_never_exceeds_mu_g():
    plant = DynamicPlant(P, PlantState(x=0.0, y=0.0, psi=0.0, v=15.0), friction=0.5)
    a_lat = []
    for _ in range(120):
        plant.step(0.0, 0.3, 0.05)  # far more steer than the road can take
        a_lat.append(abs(plant.lateral_accel))
    assert max(a_lat) <= 0.5 * G * 1.02
    assert abs(plant.beta) > 0.0


@pytest.mark.slow
def test_feed_through_reproduces_the_mpcc_prediction():
    """Applying the planned inputs on the plant (same model) lands on the planned states."""
    s = np.arange(0.0, 300.0, 1.0)
    ref = ReferenceWindow(
        s=s,
        x=s,
        y=np.zeros_like(s),
        heading=np.zeros_like(s),
        curvature=np.full_like(s, 0.0),
        b_left=np.full_like(s, 1.75),
        b_right=np.full_like(s, 1.75),
        speed_limit=np.full_like(s, 20.0),
    )
    plant = DynamicPlant(P, PlantState(x=5.0, y=0.5, psi=0.05, v=12.0), friction=0.5)
    ego = EgoState(
        x=5.0,
        y=0.5,
        heading=0.05,
        speed=12.0,
        accel=plant.state.a,
        steer=0.0,
        length=P.length,
        width=P.width,
        wheelbase=P.wheelbase,
        rear_to_cog=P.l_r,
        cog_to_front=P.cog_to_front,
    )
    req = PlanRequest(
        run="r", ego_id="EGO", seq=0, t=0.0, ego=ego, target_speed=14.0, reference=ref, friction=0.5
    )
    # a converged plan: the default real-time iteration's first step from a cold start is not
    # yet dynamically consistent (tests/test_mpcc_rti.py covers how it converges)
    traj = MpccPlanner(solver=MpccSolver(plugin="ipopt")).plan(req)
    ctl = FeedThroughController(P, ControlSettings(), ego_model(P))
    t, dt = 0.0, 0.05
    for _ in range(10):  # 0.5 s
        accel, steer, _ = ctl.command(traj, plant.state, t, dt)
        plant.step(accel, steer, dt)
        t = round(t + dt, 9)
    k = 5  # traj sample at 0.5 s
    assert plant.state.x == pytest.approx(traj.x[k], abs=0.02)
    assert plant.state.y == pytest.approx(traj.y[k], abs=0.02)
    assert plant.state.delta == pytest.approx(traj.controls["steer"][k], abs=1e-6)
    assert plant.x[8] == pytest.approx(traj.controls["fx"][k], rel=1e-6, abs=1e-3)
    assert abs(traj.y[-1]) < abs(0.5)  # and the plan steers back towards the lane centre
