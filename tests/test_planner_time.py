"""Planner time, one definition: the whole plan() wall time, measured by the caller of plan()
(`cosim.links.InProcessLink`, `planners.server.PlannerServer`), replaces whatever the planner put
in `Trajectory.solve_time`. Checked by ordering, not by duration: the caller's figure covers the
planner's own measurement of its whole body and lies inside the wall time around the call."""

from __future__ import annotations

import time
from dataclasses import replace

from test_lane_follow import request as make_request

from cosim.links import InProcessLink
from planners.lane_follow import LaneFollowPlanner


class Reporting(LaneFollowPlanner):
    """Reports only a part of its work (a "solver's share") and measures its whole body."""

    def __init__(self) -> None:
        super().__init__()
        self.body: list[float] = []

    def plan(self, req):
        t0 = time.perf_counter()
        traj = super().plan(req)
        traj = replace(traj, solve_time=1e-9)  # the planner's own, partial figure
        self.body.append(time.perf_counter() - t0)
        return traj


def test_in_process_link_reports_the_whole_plan_time():
    planner = Reporting()
    link = InProcessLink(planner)
    req = make_request()
    t0 = time.perf_counter()
    traj = link.request(req)
    around = time.perf_counter() - t0
    assert traj is not None
    assert planner.body[0] <= traj.solve_time <= around
    assert traj.solve_time != 1e-9


def test_a_failing_planner_gives_no_time_and_an_error():
    class Broken(LaneFollowPlanner):
        def plan(self, req):
            raise RuntimeError("boom")

    link = InProcessLink(Broken())
    assert link.request(make_request()) is None and "boom" in link.last_error
