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


def test_the_callers_carry_the_planners_counters_increments():
    """`Trajectory.cycle` is what the planner's counters gained in that call (events, solve
    times, statuses, chosen classes); a planner that keeps no such counters gives None."""
    from collections import Counter
    from types import SimpleNamespace

    from cosim.planner_stats import ReportedStats
    from planners.base import cycle_mark, cycle_of
    from planners.lane_follow import LaneFollowPlanner

    class Counting(LaneFollowPlanner):
        def __init__(self):
            super().__init__()
            self.stats = SimpleNamespace(
                events=[(0.0, "old")], solve_times=[9.0], statuses=Counter(a=2), chosen=Counter()
            )

        def plan(self, req):
            self.stats.events.append((req.t, "vru-hold"))
            self.stats.solve_times += [0.25, 0.5]
            self.stats.statuses.update({"a": 1, "b": 1})
            self.stats.chosen["left"] += 1
            return super().plan(req)

    planner = Counting()
    mark = cycle_mark(planner)
    planner.plan(make_request())
    c = cycle_of(planner, mark)
    assert c.events == ("vru-hold",) and c.solver_times == (0.25, 0.5)
    assert c.statuses == {"a": 1, "b": 1} and c.chosen == {"left": 1}
    total = ReportedStats()
    total.add(3.0, c)
    total.add(3.1, c)
    assert total.events == [(3.0, "vru-hold"), (3.1, "vru-hold")]
    assert total.statuses == Counter(a=2, b=2) and total.solve_times == [0.25, 0.5] * 2
    assert cycle_mark(LaneFollowPlanner()) is None
