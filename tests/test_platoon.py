"""EXP2 platoon in the roundabout: V1 splits it, the leader loops once more, the gap closes."""

import numpy as np
import pytest

from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.sumo]


@pytest.fixture(scope="module")
def run():
    res = CoSimulation(load_scenario("roundabout-platoon")).run()
    return res, run_metrics(res)


def test_v1_splits_the_platoon_and_the_route_changes(run):
    res, m = run
    p = m["run"]["platoon"]
    assert p["split"] and p["rerouted"]
    split = next(e for e in res.events if e.kind == "platoon-split")
    assert "V1" in split.detail
    reroutes = [e for e in res.events if e.kind == "reroute"]
    assert {e.ego for e in reroutes} == {"P1", "P2", "P3"}
    assert all(e.t == split.t for e in reroutes)
    assert all(res.egos[e].route.count("ring_SE") == 2 for e in ("P1", "P2", "P3"))


def test_followers_close_the_gap_after_the_extra_loop(run):
    res, m = run
    log = res.features["platoon"].frames()["platoon"]
    p2 = log[log.follower == "P2"]
    late = p2[p2.t > p2.t.max() - 5.0]
    assert late["gap_error"].abs().max() < 3.0  # P2 is back at its time gap behind P1
    assert np.isfinite(log["gap"]).all()
    assert m["run"]["platoon"]["gap_error_max"] > 10.0  # the split really opened a gap


def test_the_platoon_reconnects_and_crosses_together(run):
    res, m = run
    p = m["run"]["platoon"]
    assert p["reconnected"] and p["crossed_together"]
    assert 0.0 < p["time_to_reconnect"] < 90.0
    assert any(e.kind == "platoon-reconnected" for e in res.events)


def test_everyone_arrives_without_collisions(run):
    res, m = run
    assert m["run"]["collisions"] == 0
    assert all(e["reached_goal"] for e in m["egos"].values())
