"""The switches that select the CA-MPC's code before issue 22's second round outside the solver
(main e6d6111), as one tuple for the benchmark and the tests that compare both paths: each item
has a settable `LEGACY` (a module, or `Switch`: a module's switch under another name)."""

from __future__ import annotations

from . import cycle, keepout, local, planner, predict, problem, rollout, spline, zebra


class Switch:
    """A module's switch under another name, set as `LEGACY` (`zebra.PATHS_LEGACY`: the
    module's own `LEGACY` is the first round's)."""

    def __init__(self, module, name: str) -> None:
        self.module, self.attr = module, name
        self.__name__ = f"{module.__name__.split('.')[-1]}.{name}"

    @property
    def LEGACY(self) -> bool:  # noqa: N802 - the modules' name
        return getattr(self.module, self.attr)

    @LEGACY.setter
    def LEGACY(self, on: bool) -> None:  # noqa: N802
        setattr(self.module, self.attr, on)


ROUND2 = (
    planner,
    keepout,
    problem,
    local,
    Switch(zebra, "PATHS_LEGACY"),
    Switch(cycle, "LEGACY2"),
    Switch(spline, "LEGACY2"),
    Switch(predict, "LEGACY2"),
)
"""The second round's switches: on, the pull-away recurrence on numpy scalars and computed
before the zebra check discards it; the VRU clearances a VRU at a time, none skipped by a lower
bound; the rollout check's row vector assembled; the steering tangent taken twice; a lost
walker's path measured every cycle; the frame and the obstacle choice looking their projections
up again; the horizon's times, the empty slots and the weights vector made anew; np.diff,
np.stack and np.vstack with their wrappers."""

ROUND3 = (
    Switch(keepout, "LEGACY3"),
    Switch(predict, "LEGACY3"),
    Switch(problem, "LEGACY3"),
    Switch(cycle, "LEGACY3"),
    Switch(zebra, "LEGACY3"),
    Switch(spline, "LEGACY3"),
    Switch(local, "LEGACY3"),
    Switch(rollout, "LEGACY3"),
)
"""The third round's switches (main b79744f's code when all are on). On: the VRU keep-out's
cosines, sines, footprint centres and stacked means made twice, its capsules at every call;
the predictions' `np.where` over static and moving tracks also when all or none are, their
rows and the tracker's renamed tracks made anew; `project_on_reference` through
`project_on_segments`; the zebra rules projecting the walkers again; lost walkers' paths,
kerb stages and pinned copies every cycle; and numpy's `stack`, `vstack`, `hstack`, `clip`,
`max`, `min`, `any`, `all`, `repeat`, `interp`, `broadcast_shapes` with their wrappers."""
