"""The `Planner` protocol: all a planner is.

A planner turns a `PlanRequest` into a `Trajectory`. It may keep warm-start state between calls;
it never reaches into the simulator (planners never import `cosim` or libsumo, so a planner
process runs where no SUMO is installed).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from v2x.plan import PlannerCycle, PlanRequest, Trajectory


class Planner(ABC):
    """Base class of every motion planner. Subclasses must implement `plan`."""

    name: str = "planner"
    """Registry name, reported as `Trajectory.planner_id`."""

    @abstractmethod
    def plan(self, request: PlanRequest) -> Trajectory:
        """Plan from the request's ego state; return samples starting at `request.t`."""

    def reset(self) -> None:
        """Forget warm-start state (a new run, or the ego was re-initialised)."""


def cycle_mark(planner: Planner) -> tuple | None:
    """Where the planner's own counters stand before a `plan()` call (None: it keeps none).

    A planner's `stats` that has `events` ((request time, outcome) list), `solve_times` (list)
    and `statuses` (status -> count; `chosen` optional) is read; anything else is not."""
    st = getattr(planner, "stats", None)
    if not all(hasattr(st, a) for a in ("events", "solve_times", "statuses")):
        return None
    return (
        len(st.events),
        len(st.solve_times),
        dict(st.statuses),
        dict(getattr(st, "chosen", None) or {}),
    )


def cycle_of(planner: Planner, mark: tuple | None) -> PlannerCycle | None:
    """The increments of the planner's counters since `mark` (`cycle_mark`), for
    `Trajectory.cycle`; None for a planner that keeps none."""
    if mark is None:
        return None
    st = planner.stats
    n_events, n_solves, statuses, chosen = mark

    def grown(now: dict, before: dict) -> dict[str, int]:
        return {str(k): int(n - before.get(k, 0)) for k, n in now.items() if n != before.get(k, 0)}

    return PlannerCycle(
        events=tuple(str(kind) for _, kind in st.events[n_events:]),
        solver_times=tuple(float(x) for x in st.solve_times[n_solves:]),
        statuses=grown(st.statuses, statuses),
        chosen=grown(getattr(st, "chosen", None) or {}, chosen),
    )
