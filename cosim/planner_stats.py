"""A planner's own figures as the co-simulator received them (`ReportedStats`): the sum of the
`Trajectory.cycle` increments of every answer, in process and from a planner process alike.

It has the attributes of an in-process planner's `stats` that the metrics read (`events`,
`solve_times`, `statuses`, `chosen`), so `cosim.metrics` and the features' metrics read the
same figures however the planner ran.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from v2x.plan import PlannerCycle


@dataclass
class ReportedStats:
    """Per ego: the planner's figures summed over the answers it sent."""

    solve_times: list[float] = field(default_factory=list)
    """Wall clock of each solve [s] (the solver's share of the planner time)."""
    statuses: Counter = field(default_factory=Counter)
    """Solver return status -> count."""
    chosen: Counter = field(default_factory=Counter)
    """T-MPC: executed homotopy class -> count."""
    events: list[tuple[float, str]] = field(default_factory=list)
    """(request time [s], outcome) of every outcome the planner noted."""

    def add(self, t: float, cycle: PlannerCycle) -> None:
        """Sum one answer's `cycle` (the request at `t` [s])."""
        self.solve_times.extend(cycle.solver_times)
        self.statuses.update(cycle.statuses)
        self.chosen.update(cycle.chosen)
        self.events.extend((float(t), kind) for kind in cycle.events)
