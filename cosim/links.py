"""How the co-simulator reaches a planner. In-process here; over Zenoh in `cosim.zenoh_link`.

A link answers a `PlanRequest` with a `Trajectory`, or with None when the planner gave nothing
usable in time (a crash, an exception, a missed deadline); the loop then falls back.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from planners.base import Planner
from v2x.plan import PlanRequest, Trajectory


class PlannerLink(ABC):
    """The co-simulator's side of one ego's planner."""

    last_error: str = ""
    """Why the last request got no trajectory."""

    @abstractmethod
    def request(self, req: PlanRequest) -> Trajectory | None:
        """Send a request and wait for its trajectory (None if there is none)."""

    def close(self) -> None:
        """Release the link (stop a process, close a session)."""


class InProcessLink(PlannerLink):
    """Calls a `Planner` object in the co-simulator's own process."""

    def __init__(self, planner: Planner) -> None:
        self.planner = planner

    def request(self, req: PlanRequest) -> Trajectory | None:
        try:
            return self.planner.plan(req)
        except Exception as exc:  # a planner bug must not take the simulation down
            self.last_error = f"{type(exc).__name__}: {exc}"
            return None
