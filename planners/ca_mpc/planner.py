"""`ca-mpc`: one curvature-aware MPC local planner with chance constraints (D4.2 section 2.3),
without guidance. Obstacles come from the V2X deliveries (`predict`), never from the request's
ground-truth `objects`.

Each cycle: update the tracks, predict, prepare the cycle (`cycle.prepare`), solve warm-started,
return the rolled-out solution. When the warm-started solve fails (typically a pedestrian
stepping onto the street makes the previous plan, which passed ahead of the prediction,
infeasible and the interior point stalls on the wrong side), it is solved again from a yielding
guess (braking to a stop): the single planner's poor man's guidance. When that fails too, the
planner brakes at `emergency_decel` along the path (a DEGRADED trajectory; counted as
"emergency-braking" in `stats.statuses`). A solve that stops at its iteration limit with the constraints
met gives a DEGRADED trajectory. `stats` counts the solver statuses and keeps every solve time.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from v2x.plan import PlanRequest, Trajectory, TrajectoryStatus

from ..base import Planner
from .cycle import Cycle, prepare
from .local import LocalPlan, LocalPlanner, braking_speeds, plan_samples, profile_guess
from .predict import ObstacleTracker, predict
from .problem import LocalSolver
from .settings import CaMpcSettings, CaMpcWeights


@dataclass
class PlannerStats:
    """Planner-side figures of a run."""

    solve_times: list = field(default_factory=list)
    """Wall clock of every cycle's solving [s] (all local planners of the cycle)."""
    statuses: Counter = field(default_factory=Counter)
    """Solver return status -> count."""
    chosen: Counter = field(default_factory=Counter)
    """T-MPC: executed homotopy class -> count."""


def trajectory_from(
    plan: LocalPlan,
    cycle: Cycle,
    cfg: CaMpcSettings,
    request: PlanRequest,
    name: str,
    solve_time: float,
) -> Trajectory:
    smp = plan_samples(plan, cycle, cfg.dt, cfg.output_dt)
    if plan.feasible:
        status = (
            TrajectoryStatus.OK
            if plan.result.converged or cfg.solver == "sqp-hpipm"
            else TrajectoryStatus.DEGRADED
        )
    else:
        status = TrajectoryStatus.FAILED
    return Trajectory(
        t=smp["t"],
        x=smp["x"],
        y=smp["y"],
        heading=smp["heading"],
        speed=smp["speed"],
        accel=smp["accel"],
        curvature=smp["curvature"],
        controls={"steer": smp["steer"]},
        planner_id=name,
        solve_time=solve_time,
        status=status,
        ego_id=request.ego_id,
        seq=request.seq,
    )


YIELD_DECELS = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0)
"""Decelerations a yielding guess tries, gentlest first [m/s^2]."""


def yield_guess(cycle: Cycle, solver: LocalSolver, first: tuple = ()) -> np.ndarray:
    """Braking to a stop on the current lateral offset, as gently as the predictions allow: the
    first of the decelerations `first`, then of `YIELD_DECELS` (gentlest first), whose stop
    lies before the cycle's stop line (`s_max`) and keeps every collision and road row of this
    cycle within the largest slack (the hardest if none does).

    A few SQP iterations stay near their guess: from a fixed hard stop the car would brake hard
    tens of metres before a pedestrian on the zebra and creep up to it, where a driver brakes
    gently to stop just before the crossing."""
    lay = solver.layout
    cfg = lay.cfg
    n = cfg.horizon_steps
    d = np.full(n + 1, cycle.d0)
    v0, s0 = cycle.x_init[3], cycle.x_init[6]
    for decel in tuple(first) + YIELD_DECELS:
        if s0 + v0 * v0 / (2.0 * decel) > cycle.s_max:
            continue  # beyond a stop line
        w = profile_guess(cycle, lay, braking_speeds(v0, n, cfg.dt, decel, 0.0), d)
        if solver.row_violation(w, cycle.params) <= cfg.slack_max:
            break
    else:
        w = profile_guess(cycle, lay, braking_speeds(v0, n, cfg.dt, YIELD_DECELS[-1], 0.0), d)
    return w


def stop_line_guess(local: LocalPlanner, cycle: Cycle) -> np.ndarray | None:
    """The yielding guess when the warm start (or the cold start) runs over the stop line of
    a zebra the car yields at (a stop that has just appeared), which a few SQP iterations do
    not repair; None: the warm start."""
    if cycle.zebra is None:
        return None  # the route's end: the warm start is fine (the stop is planned from afar)
    lay = local.layout
    w0, _, _ = local.guess(cycle)
    if lay.split(w0)[0][-1, 6] <= cycle.s_max + 0.5:
        return None
    # first: braking evenly to stop right at the line
    v0, room = cycle.x_init[3], cycle.s_max - cycle.x_init[6] - 0.3
    even = (v0 * v0 / (2.0 * room),) if v0 > 0.1 and room > 0.5 else ()
    return yield_guess(cycle, local.solver, even)


def emergency_trajectory(
    cycle: Cycle, cfg: CaMpcSettings, request: PlanRequest, name: str, solve_time: float
) -> Trajectory:
    """Brake at `emergency_decel` along the reference from the ego's offset (steering held
    straight relative to the path): what the planner does when no local plan is feasible."""
    n = int(round(max(cfg.horizon, 1.0) / cfg.output_dt)) + 1
    tau = cfg.output_dt * np.arange(n)
    v0 = cycle.x_init[3]
    t_stop = v0 / cfg.emergency_decel
    v = np.maximum(v0 - cfg.emergency_decel * tau, 0.0)
    dist = np.where(tau < t_stop, v0 * tau - 0.5 * cfg.emergency_decel * tau**2, 0.5 * v0 * t_stop)
    s = cycle.x_init[6] + dist
    h = np.interp(s, cycle.s_ref, cycle.heading_ref)
    x = np.interp(s, cycle.s_ref, cycle.x_ref) - cycle.d0 * np.sin(h)
    y = np.interp(s, cycle.s_ref, cycle.y_ref) + cycle.d0 * np.cos(h)
    x += request.ego.x - x[0]
    y += request.ego.y - y[0]
    a = np.where(v > 0.0, -cfg.emergency_decel, 0.0)
    return Trajectory(
        t=request.t + tau,
        x=x,
        y=y,
        heading=h,
        speed=v,
        accel=a,
        curvature=np.zeros(n),
        controls={"steer": np.zeros(n)},
        planner_id=name,
        solve_time=solve_time,
        status=TrajectoryStatus.DEGRADED,
        ego_id=request.ego_id,
        seq=request.seq,
    )


class CaMpcPlanner(Planner):
    """One unguided CA-MPC local planner."""

    name = "ca-mpc"

    def __init__(
        self, settings: CaMpcSettings | None = None, weights: CaMpcWeights | None = None
    ) -> None:
        self.settings = settings or CaMpcSettings()
        self.weights = weights or CaMpcWeights()
        self.solver = LocalSolver(self.settings)
        self.local = LocalPlanner(self.solver)
        cfg = self.settings
        self.tracker = ObstacleTracker(cfg.track_timeout, cfg.sigma_pos_min)
        self.stats = PlannerStats()
        self.last_cycle: Cycle | None = None

    def reset(self) -> None:
        self.local.reset()
        self.tracker.reset()

    def cycle(self, request: PlanRequest, nominal_from: LocalPlanner) -> Cycle:
        """Tracks, predictions and the shared problem data of this request."""
        cfg = self.settings
        tracks = self.tracker.update(request)
        preds = predict(
            tracks,
            request.t,
            cfg.horizon_steps,
            cfg.dt,
            cfg.sigma_speed,
            cfg.sigma_max,
            cfg.sigma_along,
            cfg.sigma_along_max,
        )
        lay = self.solver.layout
        # the nominal motion: the warm start, needing the window first (a cycle without
        # obstacles gives it)
        base = prepare(request, cfg, self.weights, lay, [], None)
        nominal = nominal_from.nominal_xy(base) if preds else None
        cyc = prepare(request, cfg, self.weights, lay, preds, nominal) if preds else base
        self.last_cycle = cyc
        return cyc

    def plan(self, request: PlanRequest) -> Trajectory:
        t0 = time.perf_counter()
        cyc = self.cycle(request, self.local)
        plan = self.local.solve(cyc, cyc.params, stop_line_guess(self.local, cyc))
        solve_time = plan.result.solve_time
        if not plan.feasible:  # a yielding guess: the warm start may sit on the wrong side
            self.stats.statuses["retry:" + plan.result.status] += 1
            plan = self.local.solve(cyc, cyc.params, yield_guess(cyc, self.solver))
            solve_time += plan.result.solve_time
        self.stats.statuses[plan.result.status] += 1
        self.stats.solve_times.append(solve_time)
        if not plan.feasible:
            self.stats.statuses["emergency-braking"] += 1
            return emergency_trajectory(
                cyc, self.settings, request, self.name, time.perf_counter() - t0
            )
        return trajectory_from(
            plan, cyc, self.settings, request, self.name, time.perf_counter() - t0
        )
