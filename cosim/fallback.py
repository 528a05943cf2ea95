"""What an ego follows after a planning cycle: the planner's answer when it is valid, else a
fallback (the last valid trajectory shifted in time while it covers the next planner period,
else a stop at the braking trajectory's deceleration)."""

from __future__ import annotations

from typing import Callable

from v2x.plan import PlanRequest

from .agent import EgoAgent
from .validation import braking_trajectory, trajectory_problem


def take_answer(
    agent: EgoAgent,
    req: PlanRequest,
    t: float,
    planner_period: float,
    emit: Callable[[float, str, str, str], None],
) -> None:
    """Take the planner's answer to `req` (from the ego's link), or fall back."""
    traj = agent.link.result(req)
    problem = (
        "no trajectory: " + (agent.link.last_error or "planner gave none")
        if traj is None
        else trajectory_problem(traj, req)
    )
    if problem is None:
        agent.trajectory = agent.last_valid = traj
        agent.on_fallback = False
        return
    ego = agent.spec.id
    emit(t, ego, "invalid-trajectory", problem)
    if (
        agent.last_valid is not None
        and agent.last_valid.t[-1] >= t + planner_period
        and agent.trajectory is agent.last_valid
    ):
        agent.trajectory = agent.last_valid.shifted(t)
        agent.last_valid = agent.trajectory
        agent.on_fallback = True
        emit(t, ego, "fallback-last-valid", "")
        return
    if not (
        agent.on_fallback
        and agent.trajectory is not None
        and agent.trajectory.planner_id == "fallback-stop"
    ):
        agent.trajectory = braking_trajectory(req)
        emit(t, ego, "fallback-stop", "")
    agent.on_fallback = True
