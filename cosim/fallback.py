"""What an ego follows after a planning cycle: the planner's answer when it is valid, else a
fallback (the last valid trajectory shifted in time while it covers the next planner period,
else a stop at the braking trajectory's deceleration)."""

from __future__ import annotations

from typing import Callable

from v2x.plan import PlanRequest, TrajectoryStatus

from .agent import EgoAgent
from .planner_stats import ReportedStats
from .validation import braking_trajectory, trajectory_problem

INVALID_TRAJECTORY = "invalid-trajectory"
"""An answer that failed validation (`validation.trajectory_problem`)."""
MISSED_ANSWER = "missed-answer"
"""No answer before the deadline (lockstep) or within the planner period (realtime)."""
PLANNER_DOWN = "planner-down"
"""A cycle with the planner process down (its liveliness token gone): nothing was awaited."""
INFEASIBLE_SOLVE = "infeasible-solve"
"""The planner answered with a trajectory it marked failed (its solve found no feasible plan)."""
NO_TRAJECTORY = "no-trajectory"
"""The planner answered with nothing (an exception or a failed solve in process)."""
ANSWER_EVENTS = (INVALID_TRAJECTORY, INFEASIBLE_SOLVE, MISSED_ANSWER, PLANNER_DOWN, NO_TRAJECTORY)


def take_answer(
    agent: EgoAgent,
    req: PlanRequest,
    t: float,
    planner_period: float,
    emit: Callable[[float, str, str, str], None],
) -> None:
    """Take the planner's answer to `req` (from the ego's link), or fall back."""
    traj = agent.link.result(req)
    if traj is not None and traj.cycle is not None:
        if agent.reported is None:
            agent.reported = ReportedStats()
        agent.reported.add(req.t, traj.cycle)
    if traj is None:
        # no answer is not an invalid answer: a missed deadline, a planner that is down, or a
        # planner that gave none (an exception, a failed solve) each have their own event
        kind = getattr(agent.link, "failure_kind", "") or NO_TRAJECTORY
        problem = agent.link.last_error or "planner gave none"
    elif traj.status is TrajectoryStatus.FAILED:
        kind, problem = INFEASIBLE_SOLVE, "planner reported failure"
    else:
        kind, problem = INVALID_TRAJECTORY, trajectory_problem(traj, req)
    if problem is None:
        agent.trajectory = agent.last_valid = traj
        agent.on_fallback = False
        return
    ego = agent.spec.id
    emit(t, ego, kind, problem)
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
