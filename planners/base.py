"""The `Planner` protocol: all a planner is.

A planner turns a `PlanRequest` into a `Trajectory`. It may keep warm-start state between calls;
it never reaches into the simulator (planners never import `cosim` or libsumo, so a planner
process runs where no SUMO is installed).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from v2x.plan import PlanRequest, Trajectory


class Planner(ABC):
    """Base class of every motion planner. Subclasses must implement `plan`."""

    name: str = "planner"
    """Registry name, reported as `Trajectory.planner_id`."""

    @abstractmethod
    def plan(self, request: PlanRequest) -> Trajectory:
        """Plan from the request's ego state; return samples starting at `request.t`."""

    def reset(self) -> None:
        """Forget warm-start state (a new run, or the ego was re-initialised)."""
