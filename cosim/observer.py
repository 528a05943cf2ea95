"""A narrow window on the co-simulation loop for those who watch a run without taking part
(`cosim.recording`: the MCAP recording and the live Foxglove view).

The loop calls a `RunObserver`'s hooks at fixed points of a run; an observer reads what it is
given and changes nothing (no random draw, no state of the run), so that a run observed and a
run not observed write the same log. Every ego's planner link is wrapped in an `ObservedLink`,
which shows the observer each request as it goes out and each answer as it comes back.
"""

from __future__ import annotations

from v2x.plan import PlanRequest, Trajectory


class RunObserver:
    """The hooks, each a no-op here (override the ones you need)."""

    def start(self, network, statics, egos) -> None:
        """SUMO runs: the road network, the static objects and the egos (id -> EgoAgent)."""

    def step(self, t: float, snap, active) -> None:
        """Step at time t has been planned (before the egos are tracked and SUMO steps): the
        snapshot of t and the active egos (EgoAgents), their plants at t and the trajectories
        they follow."""

    def v2x(self, t: float, kind: str, station: int, msg, latitude: float, longitude: float):
        """A V2X message sent at time t (the `V2xLayer` tap: quantized, with the sender's
        position)."""

    def request(self, ego: str, req: PlanRequest) -> None:
        """A PlanRequest goes to the ego's planner (after the features shaped it)."""

    def answer(self, ego: str, req: PlanRequest, traj: Trajectory | None) -> None:
        """The planner's answer to `req` as the link returned it (None: none), before it is
        validated and before any fallback."""

    def event(self, t: float, ego: str, kind: str, detail: str) -> None:
        """An event of the run (`Event`)."""

    def finish(self, t_end: float) -> None:
        """The loop ended at t_end (normally or not); the observer may still be closed later."""


class ObservedLink:
    """A planner link that shows its traffic to an observer; everything else is the inner
    link's (its `stats`, `failure_kind`, `last_error` are read through)."""

    def __init__(self, inner, ego: str, observer: RunObserver) -> None:
        self._inner = inner
        self._ego = ego
        self._observer = observer

    def submit(self, req: PlanRequest) -> None:
        self._observer.request(self._ego, req)
        self._inner.submit(req)

    def result(self, req: PlanRequest) -> Trajectory | None:
        traj = self._inner.result(req)
        self._observer.answer(self._ego, req, traj)
        return traj

    def request(self, req: PlanRequest) -> Trajectory | None:
        self.submit(req)
        return self.result(req)

    def close(self) -> None:
        self._inner.close()

    def __getattr__(self, name: str):
        # only called for names this object lacks: stats, failure_kind, last_error, planner...
        return getattr(self._inner, name)
