"""A missed answer, a cycle with the planner down and a planner that gives nothing are each
their own event and metric, not an invalid trajectory (issue 16)."""

from __future__ import annotations

import dataclasses

import pytest

from cosim.links import PlannerLink
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import custom_scenario, load_scenario
from planners.lane_follow import LaneFollowPlanner
from v2x.plan import TrajectoryStatus


class Flaky(PlannerLink):
    """Lane following that marks two answers failed at 2 s and, from 3 s on, gives no answer:
    4 missed answers, then the planner down, then (from 4 s) exceptions of the planner."""

    def __init__(self):
        self.inner = LaneFollowPlanner()
        self.failure_kind = ""
        self.calls = 0

    def submit(self, req):
        pass

    def result(self, req):
        if 2.0 <= req.t < 2.15:  # two answers the planner marks failed
            return dataclasses.replace(self.inner.plan(req), status=TrajectoryStatus.FAILED)
        if req.t < 3.0:
            return self.inner.plan(req)
        self.calls += 1
        if self.calls <= 4:
            self.failure_kind, self.last_error = "missed-answer", "deadline of 0.1 s missed"
        elif req.t < 4.0:
            self.failure_kind, self.last_error = "planner-down", "planner down"
        else:
            self.failure_kind, self.last_error = "", "RuntimeError: solver failure"
        return None


@pytest.mark.sumo
@pytest.mark.slow
def test_each_failure_has_its_own_event_and_count(tmp_path):
    base = load_scenario("wet-evasion")
    scen = custom_scenario(base.net_file, base.egos[0].route, duration=5.0, target_speed=8.3)
    res = CoSimulation(scen, link_factory=lambda spec: Flaky()).run()
    kinds = [e.kind for e in res.events]
    assert "invalid-trajectory" not in kinds
    m = run_metrics(res)
    ego, run = m["egos"]["EGO"], m["run"]
    assert ego["missed_answers"] == kinds.count("missed-answer") == 4
    # 3.4 .. 3.9 s, one per 0.1 s planner period
    assert ego["planner_down_cycles"] == kinds.count("planner-down") == 6
    assert ego["no_trajectories"] == kinds.count("no-trajectory") == 10
    assert ego["invalid_trajectories"] == 0 and run["invalid_trajectories"] == 0
    assert ego["infeasible_solves"] == kinds.count("infeasible-solve") == 2
    assert run["missed_answers"] == 4 and run["no_trajectories"] == 10
    assert ego["fallbacks"] >= 1
    assert ego["ttc_below_time"] == pytest.approx(0.0)  # alone on the road
    from cosim.timeline import plot_timeline

    plot_timeline(res, tmp_path / "timeline.png")  # the events marked; a PNG is written
    assert (tmp_path / "timeline.png").stat().st_size > 10_000
