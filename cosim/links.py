"""How the co-simulator reaches a planner. In-process here; over Zenoh in `cosim.zenoh_link`.

A link answers a `PlanRequest` with a `Trajectory`, or with None when the planner gave nothing
usable in time (a crash, an exception, a missed deadline); the loop then falls back.

Planner time, one definition everywhere: the wall time of the whole `plan()` call, from
receiving the request to returning the trajectory, measured by the caller of `plan()` (here
and in `planners.server.PlannerServer`) and carried in `Trajectory.solve_time`, whatever the
planner put there. The solver's share is the planner's own figure (e.g. `stats.solve_times`):
the caller takes the increments of the planner's counters in the call into `Trajectory.cycle`
(`planners.base.cycle_of`), in process as over Zenoh, and the loop sums them per ego.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import replace

from planners.base import Planner, cycle_mark, cycle_of
from v2x.plan import PlanRequest, Trajectory

LOCKSTEP_DEADLINE = 30.0
"""Default lockstep wait for one trajectory [s, wall clock]: only a hung planner reaches it
(`cosim.zenoh_link`; here so that the CLI reads it without importing Zenoh and the codecs)."""


class PlannerLink(ABC):
    """The co-simulator's side of one ego's planner.

    A request goes in two halves, `submit` then `result`, so that the loop can send every
    ego's request before waiting for any answer: planners in separate processes then plan at
    the same time. `request` does both.
    """

    last_error: str = ""
    """Why the last request got no trajectory."""

    @abstractmethod
    def submit(self, req: PlanRequest) -> None:
        """Send a request without waiting."""

    @abstractmethod
    def result(self, req: PlanRequest) -> Trajectory | None:
        """Wait for the answer to the submitted `req` (None if there is none in time)."""

    def request(self, req: PlanRequest) -> Trajectory | None:
        """Send a request and wait for its trajectory."""
        self.submit(req)
        return self.result(req)

    def close(self) -> None:
        """Release the link (stop a process, close a session)."""


class InProcessLink(PlannerLink):
    """Calls a `Planner` object in the co-simulator's own process (at `result`)."""

    def __init__(self, planner: Planner) -> None:
        self.planner = planner

    def submit(self, req: PlanRequest) -> None:
        pass

    def result(self, req: PlanRequest) -> Trajectory | None:
        t0 = time.perf_counter()
        mark = cycle_mark(self.planner)
        try:
            traj = self.planner.plan(req)
        except Exception as exc:  # a planner bug must not take the simulation down
            self.last_error = f"{type(exc).__name__}: {exc}"
            return None
        return with_planner_time(traj, time.perf_counter() - t0, cycle_of(self.planner, mark))


def with_planner_time(traj: Trajectory, seconds: float, cycle=None) -> Trajectory:
    """`traj` carrying the planner time `seconds` (the whole plan()) in its `solve_time`, and
    the planner's counters' increments `cycle` (`v2x.plan.PlannerCycle`)."""
    return replace(traj, solve_time=seconds, cycle=cycle)
