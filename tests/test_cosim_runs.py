"""Real libsumo runs of every scenario: loads, determinism, ego placement, tracking, fallback."""

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from cosim.links import PlannerLink
from cosim.loop import CoSimulation
from cosim.recorder import NONDETERMINISTIC_COLUMNS
from cosim.scenario import custom_scenario, load_scenario
from planners.lane_follow import LaneFollowPlanner
from sumo_nets import scenario_names

pytestmark = [pytest.mark.sumo]


def run(scen, **kw):
    return CoSimulation(scen, **kw).run()


@pytest.fixture(scope="module")
def results():
    """Each scenario run for 30 s of simulated time, once per test module."""
    out = {}
    for name in scenario_names():
        scen = load_scenario(name).with_overrides(duration=30.0)
        scen = dataclasses.replace(
            scen, sim=dataclasses.replace(scen.sim, end_when_egos_done=False)
        )
        out[name] = run(scen)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", scenario_names())
def test_scenario_runs_30_s(results, name):
    res = results[name]
    assert res.t_end == pytest.approx(30.0)
    assert len(res.log) > 0
    for eid in res.egos:
        rows = res.log[res.log.ego == eid]
        assert len(rows) > 0, f"{eid} never drove"
        assert np.isfinite(rows[["x", "y", "speed"]].to_numpy()).all()


@pytest.mark.slow
@pytest.mark.parametrize("name", scenario_names())
def test_sumo_places_the_ego_where_the_plant_is(results, name):
    off = results[name].log["sumo_offset"].dropna()
    assert len(off) > 0
    assert off.max() < 0.1


@pytest.mark.slow
def test_same_seed_same_log():
    scen = load_scenario("roundabout-platoon").with_overrides(duration=20.0)
    a = run(scen).log.drop(columns=list(NONDETERMINISTIC_COLUMNS))
    b = run(scen).log.drop(columns=list(NONDETERMINISTIC_COLUMNS))
    pd.testing.assert_frame_equal(a, b, check_exact=True)


@pytest.mark.slow
def test_different_seed_changes_the_traffic():
    scen = load_scenario("urban-vru").with_overrides(duration=20.0)
    # the traffic is the subject: the cheap planner will do
    scen = dataclasses.replace(
        scen,
        egos=tuple(
            dataclasses.replace(e, planner="lane-follow", planner_options={}) for e in scen.egos
        ),
    )
    a = run(scen.with_overrides(seed=1)).traffic
    b = run(scen.with_overrides(seed=2)).traffic
    assert not a.equals(b)


@pytest.mark.slow
def test_tracking_within_0_3_m_of_a_straight_reference_at_8_3():
    base = load_scenario("wet-evasion")
    scen = custom_scenario(base.net_file, base.egos[0].route, duration=40.0, target_speed=8.3)
    res = run(scen)
    rows = res.log[res.log.t > 1.0]
    assert rows["speed"].iloc[-1] == pytest.approx(8.3, abs=0.2)
    assert rows["e_lat"].abs().max() < 0.3


class NonFinite(PlannerLink):
    """A planner whose trajectories turn non-finite after 3 s."""

    def __init__(self):
        self.inner = LaneFollowPlanner()

    def submit(self, req):
        pass

    def result(self, req):
        traj = self.inner.plan(req)
        if req.t < 3.0:
            return traj
        x = traj.x.copy()
        x[5] = math.nan
        return dataclasses.replace(traj, x=x)


@pytest.mark.slow
def test_non_finite_trajectory_brakes_to_a_stop_and_is_counted():
    from cosim.metrics import run_metrics

    base = load_scenario("wet-evasion")
    scen = custom_scenario(base.net_file, base.egos[0].route, duration=15.0, target_speed=8.3)
    res = run(scen, link_factory=lambda spec: NonFinite())
    kinds = [e.kind for e in res.events]
    assert "invalid-trajectory" in kinds and "fallback-stop" in kinds
    rows = res.log
    assert rows["speed"].iloc[-1] == pytest.approx(0.0, abs=1e-6)
    # the stop follows the 2.4 m/s^2 fallback profile (tracked by the PID, so not exactly)
    first = next(e for e in res.events if e.kind == "fallback-stop")
    v0 = float(rows.loc[rows.t >= first.t, "speed"].iloc[0])
    t_stop = float(rows.loc[(rows.t > first.t) & (rows.speed <= 1e-6), "t"].iloc[0]) - first.t
    assert t_stop == pytest.approx(v0 / 2.4, abs=0.6)
    assert rows.loc[rows.t > first.t, "a_lon"].min() > -3.5
    m = run_metrics(res)
    assert m["egos"]["EGO"]["invalid_trajectories"] > 0
    assert m["egos"]["EGO"]["fallback_stops"] == 1
    assert m["egos"]["EGO"]["collisions"] == 0


def test_sumo_messages_go_to_the_log_not_the_terminal(tmp_path, capfd):
    from cosim.world import SumoWorld
    from planners.models import VehicleParams

    scen = load_scenario("wet-evasion")
    log = tmp_path / "sumo.log"
    with SumoWorld(scen.net_file, log_file=log) as world:
        world.add_ego("EGO", scen.egos[0].route, VehicleParams())
        world.step()
        world.move_ego("EGO", 9999.0, 0.0, 0.0, 5.0)  # a teleport SUMO warns about
        world.step()
    out, err = capfd.readouterr()
    assert "Warning" not in out + err
    assert "Warning" in log.read_text()
