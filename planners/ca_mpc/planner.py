"""`ca-mpc`: one curvature-aware MPC local planner with chance constraints (D4.2 section 2.3),
without guidance. Obstacles come from the V2X deliveries (`predict`), never from the request's
ground-truth `objects`.

Each cycle: update the tracks, predict, prepare the cycle (`cycle.prepare`), solve warm-started,
return the rolled-out solution. When the warm-started solve fails (typically a pedestrian
stepping onto the street makes the previous plan, which passed ahead of the prediction,
infeasible and the interior point stalls on the wrong side), it is solved again from a yielding
guess (braking to a stop): the single planner's poor man's guidance. When that fails too, the
planner brakes at `emergency_decel` along the path (a DEGRADED trajectory; counted as
"emergency-braking" in `stats.statuses`) -- only while it moves: a standing car without a
feasible plan stays put ("standing-hold", an OK trajectory standing still). A solve that stops at
its iteration limit with the constraints met gives a DEGRADED trajectory. `stats` counts the
solver statuses and keeps every solve time.

Clearance to VRUs (`keepout`, issue 21): a car standing or creeping (below `hold_speed`) whose
quickest pull-away would come within `vru_clearance` of a pedestrian or cyclist over the next
`vru_sweep_time` seconds stops and stands ("vru-hold") without solving; a moving car's plan that
would (while moving) is replaced by a yielding one ("vru-guard"), and failing that treated as
infeasible. Once the way is clear, the pull-away bounds the plan's speeds from below
(`pull_away` setting): the quickest pull-away at the acceleration and jerk limits.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from v2x.plan import PlanRequest, Trajectory, TrajectoryStatus

from ..base import Planner
from .cycle import Cycle, prepare
from .keepout import (
    VRU_CLASSES,
    Stale,
    ahead,
    along_reference,
    conflicts,
    move_over,
    pull_away,
)
from .local import LocalPlan, LocalPlanner, braking_speeds, plan_samples, profile_guess
from .predict import ObstacleTracker, predict_for
from .problem import LocalSolver
from .settings import CaMpcSettings, CaMpcWeights
from .zebra import commit_state, committed_past_line, pin_lost_walkers


@dataclass
class PlannerStats:
    """Planner-side figures of a run."""

    solve_times: list = field(default_factory=list)
    """Wall clock of every cycle's solving [s] (all local planners of the cycle)."""
    solve_cpus: list = field(default_factory=list)
    """This process's CPU time of every cycle's solver calls [s] (one planner: `solve_times`
    without the waits for a core)."""
    statuses: Counter = field(default_factory=Counter)
    """Solver return status -> count."""
    chosen: Counter = field(default_factory=Counter)
    """T-MPC: executed homotopy class -> count."""
    events: list = field(default_factory=list)
    """(request time [s], outcome) of every cycle that did not execute a solved plan:
    "emergency-braking", "standing-hold", "vru-hold" (and "vru-guard" when a plan was replaced
    for brushing a VRU, "pull-away" when the plan was bounded by the quickest pull-away)."""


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


LEGACY = False
"""`plan` as before issue 22's second round outside the solver (the pull-away computed before
the zebra check that discards it, ...): the benchmark's baseline, the same plans."""

PULL_AWAY_TOLERANCE = 0.02
"""The pull-away bound lies this far below the quickest pull-away's speeds [m/s] (each cycle
starts it again from the measured state: a larger one would compound into a slower start)."""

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
    # the last stage's progress: the last number of the stage-ordered vector (`Layout.split`)
    s_end = lay.split(w0)[0][-1, 6] if LEGACY else w0[-1]
    if s_end <= cycle.s_max + 0.5:
        return None
    # first: braking evenly to stop right at the line
    v0, room = cycle.x_init[3], cycle.s_max - cycle.x_init[6] - 0.3
    even = (v0 * v0 / (2.0 * room),) if v0 > 0.1 and room > 0.5 else ()
    return yield_guess(cycle, local.solver, even)


def gentle_stop(v0: float, a0: float, decel: float, jerk: float, tau: np.ndarray):
    """(speed, acceleration, distance) at the times `tau` (from 0) of a stop from (v0, a0)
    with the deceleration at most `decel` and changing at most at `jerk`, easing off to a
    stand (a = -sqrt(2 jerk v) near it) [m/s, m/s^2, m]."""
    h = 0.01
    steps = int(round(float(tau[-1]) / h)) + 1
    v = np.empty(steps)
    a = np.empty(steps)
    d = np.empty(steps)
    v[0], a[0], d[0] = max(v0, 0.0), min(a0, 0.0) if v0 <= 0.0 else a0, 0.0
    for k in range(steps - 1):
        if v[k] <= 0.0:
            v[k + 1], a[k + 1], d[k + 1] = 0.0, 0.0, d[k]
            continue
        a_next = max(a[k] - jerk * h, -min(decel, math.sqrt(2.0 * jerk * v[k])))
        v[k + 1] = max(v[k] + 0.5 * (a[k] + a_next) * h, 0.0)
        a[k + 1] = a_next if v[k + 1] > 0.0 else 0.0
        d[k + 1] = d[k] + 0.5 * (v[k] + v[k + 1]) * h
    grid = h * np.arange(steps)
    return np.interp(tau, grid, v), np.interp(tau, grid, a), np.interp(tau, grid, d)


def emergency_trajectory(
    cycle: Cycle,
    cfg: CaMpcSettings,
    request: PlanRequest,
    name: str,
    solve_time: float,
    decel: float | None = None,
    status: TrajectoryStatus = TrajectoryStatus.DEGRADED,
    jerk: float | None = None,
) -> Trajectory:
    """Brake at `decel` (default `emergency_decel`) along the reference from the ego's offset
    (steering held straight relative to the path): what the planner does when no local plan is
    feasible; with `hold_decel`, a `jerk` limit and an OK status, the stop of a car that holds
    for a VRU (`gentle_stop`; from standing, standing still)."""
    decel = cfg.emergency_decel if decel is None else decel
    n = int(round(max(cfg.horizon, 1.0) / cfg.output_dt)) + 1
    tau = cfg.output_dt * np.arange(n)
    v0 = cycle.x_init[3]
    if jerk is None:
        t_stop = v0 / decel
        v = np.maximum(v0 - decel * tau, 0.0)
        dist = np.where(tau < t_stop, v0 * tau - 0.5 * decel * tau**2, 0.5 * v0 * t_stop)
        a = np.where(v > 0.0, -decel, 0.0)
    else:
        v, a, dist = gentle_stop(v0, cycle.x_init[4], decel, jerk, tau)
    s = cycle.x_init[6] + dist
    h = np.interp(s, cycle.s_ref, cycle.heading_ref)
    x = np.interp(s, cycle.s_ref, cycle.x_ref) - cycle.d0 * np.sin(h)
    y = np.interp(s, cycle.s_ref, cycle.y_ref) + cycle.d0 * np.cos(h)
    x += request.ego.x - x[0]
    y += request.ego.y - y[0]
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
        status=status,
        ego_id=request.ego_id,
        seq=request.seq,
    )


class CaMpcPlanner(Planner):
    """One unguided CA-MPC local planner."""

    name = "ca-mpc"

    def __init__(
        self,
        settings: CaMpcSettings | None = None,
        weights: CaMpcWeights | None = None,
        legacy: bool = False,
    ) -> None:
        self.settings = settings or CaMpcSettings()
        self.weights = weights or CaMpcWeights()
        self.legacy = legacy
        """The code path before issue 22 (the benchmark's baseline; the same plans): the
        cycle prepared twice, the warm start and the rollout computed again where reused."""
        self.solver = LocalSolver(self.settings)
        self.solver.legacy = legacy
        self.local = LocalPlanner(self.solver)
        cfg = self.settings
        self.tracker = ObstacleTracker(
            cfg.track_timeout,
            cfg.sigma_pos_min,
            vru_timeout=max(cfg.vru_track_timeout, cfg.kerb_memory),
        )
        self.stats = PlannerStats()
        self.last_cycle: Cycle | None = None
        self.last_predictions: list = []
        self.committed: float | None = None
        """`zebra_commit`: the near edge of the crossing the car has committed to clear."""
        if cfg.vru_reach_speed > 0.0:  # the reachable set: no delay, no cap
            self.stale = Stale(0.0, cfg.vru_reach_speed, math.inf, strict=True)
        elif cfg.vru_stale_speed > 0.0:
            self.stale = Stale(cfg.vru_stale_after, cfg.vru_stale_speed, cfg.vru_stale_max)
        else:
            self.stale = None
        """`vru_stale_speed` / `vru_reach_speed`: how the hold and the guard count a VRU of an
        old report."""
        self.lost_predictions: list = []
        """`vru_stale_keep`: VRUs the tracker still holds but the problem no longer counts (older
        than `vru_track_timeout`), for the hold and the guard only."""
        self.clearing = False
        """`zebra_commit`: this cycle the car clears a crossing it committed to, its front on
        the stripes (the VRU hold and guard count only VRUs ahead of its front)."""

    def reset(self) -> None:
        self.local.reset()
        self.tracker.reset()
        self.committed = None
        self.lost_predictions = []
        self.clearing = False

    def cycle(self, request: PlanRequest, nominal_from: LocalPlanner) -> Cycle:
        """Tracks, predictions and the shared problem data of this request (every prediction,
        not only the problem's: `last_predictions`)."""
        cfg = self.settings
        full = self.tracker.update(request)
        rule = cfg.zebra_rule
        if rule is not None:
            tracks = pin_lost_walkers(full, request, cfg.vru_track_timeout, cfg.kerb_memory, rule)
        else:
            tracks = [
                tr
                for tr in full
                if tr.cls not in VRU_CLASSES or request.t - tr.t <= cfg.vru_track_timeout
            ]
        self.lost_predictions = []
        keep = math.inf if cfg.vru_reach_speed > 0.0 else cfg.vru_stale_keep
        if self.stale is not None and keep > 0.0:
            kept = {tr.key for tr in tracks}
            lost = [
                tr
                for tr in full
                if tr.key not in kept and tr.cls in VRU_CLASSES and request.t - tr.t <= keep
            ]
            self.lost_predictions = predict_for(cfg, lost, request.t)
        preds = predict_for(cfg, tracks, request.t)
        self.last_predictions = preds
        if cfg.vru_move_over or cfg.kerb_prior:  # issue 21: move over within the lane
            request = move_over(request, preds if cfg.vru_move_over else [], cfg)
        lay = self.solver.layout
        if self.legacy:  # before issue 22: a cycle without obstacles first, for the window
            base = prepare(request, cfg, self.weights, lay, [], None)
            nominal = nominal_from.nominal_xy(base) if preds else None
            cyc = prepare(request, cfg, self.weights, lay, preds, nominal) if preds else base
        else:  # the nominal motion (the warm start) needs the cycle's frame only
            cyc = prepare(
                request, cfg, self.weights, lay, preds, nominal_from.nominal_xy, self.committed
            )
        if rule is not None and rule.commit:
            s0 = float(cyc.x_init[6])
            self.committed = commit_state(request, s0, cyc.zebra, self.committed)
            self.clearing = committed_past_line(request, s0, self.committed, rule, 0.0)
        self.last_cycle = cyc
        return cyc

    def _stop(self, cyc, request, t0, outcome: str, decel: float) -> Trajectory:
        """A stop at `decel` (standing still from standing), counted as `outcome`."""
        self.stats.statuses[outcome] += 1
        self.stats.events.append((float(request.t), outcome))
        self.local.reset()  # the next solve starts cold, from where the car stands
        return emergency_trajectory(
            cyc,
            self.settings,
            request,
            self.name,
            time.perf_counter() - t0,
            decel=decel,
            status=TrajectoryStatus.OK,
            jerk=self.settings.jerk_max,
        )

    def _verified_hold(self, cyc, request, t0, n: int) -> Trajectory:
        """`vru_reach_speed`: the hold of a car still rolling is a stop that keeps the margin
        itself while it moves (the gentle one, at `hold_decel` and the jerk limit), else it
        brakes as an emergency (at `emergency_decel` at once)."""
        cfg = self.settings
        traj = emergency_trajectory(cyc, cfg, request, self.name, 0.0, decel=cfg.hold_decel,
                                    status=TrajectoryStatus.OK, jerk=cfg.jerk_max)  # fmt: skip
        k = np.minimum(np.arange(n) * int(round(cfg.dt / cfg.output_dt)), len(traj.t) - 1)
        moving = traj.speed[k] > cfg.stand_speed
        moving[0] = True
        if not conflicts(request, self._vrus(request), traj.x[k], traj.y[k], traj.heading[k],
                         cfg.vru_clearance, moving, self.stale):  # fmt: skip
            return self._stop(cyc, request, t0, "vru-hold", cfg.hold_decel)
        self.stats.statuses["emergency-braking"] += 1
        self.stats.events.append((float(request.t), "emergency-braking"))
        self.local.reset()
        return emergency_trajectory(cyc, cfg, request, self.name, time.perf_counter() - t0)

    def _sweep_stages(self) -> int:
        cfg = self.settings
        return min(int(math.ceil(cfg.vru_sweep_time / cfg.dt)), cfg.horizon_steps) + 1

    def _pull_away(self, cyc: Cycle, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The quickest comfortable pull-away over n stages to the reference velocity ahead."""
        cfg = self.settings
        s0 = cyc.x_init[6]
        ahead = (cyc.s_ref >= s0) & (cyc.s_ref <= s0 + cfg.v_max * cfg.horizon)
        v_cap = float(np.min(cyc.v_ref[ahead])) if np.any(ahead) else float(cyc.v_ref[-1])
        return pull_away(cyc.x_init[3], cyc.x_init[4], v_cap, n, cfg.dt, cfg.a_max, cfg.jerk_max)

    def _vrus(self, request: PlanRequest) -> list:
        """The predictions the VRU hold and guard count: all, or while clearing a committed
        crossing only those ahead of the front bumper (`keepout.ahead`); with `vru_stale_keep`,
        the lost ones too."""
        preds = self.last_predictions + self.lost_predictions
        if not self.clearing:
            return preds
        return [p for p in preds if ahead(request, p)]

    def _brushes(
        self, request: PlanRequest, states: np.ndarray, n: int, start: bool = False
    ) -> tuple:
        """VRUs the motion `states` (stages 0..n-1) brings within the margin while moving;
        `start`: a pull-away (a VRU of an old report by `stale`), else a moving car's plan
        (by `stale` only with `vru_stale_moving`)."""
        cfg = self.settings
        moving_too = cfg.vru_stale_moving or cfg.vru_reach_speed > 0.0
        stale = self.stale if (start or moving_too) else None
        moving = states[:n, 3] > cfg.stand_speed
        moving[0] = request.ego.speed > cfg.stand_speed
        return conflicts(
            request,
            self._vrus(request),
            states[:n, 0],
            states[:n, 1],
            states[:n, 2],
            cfg.vru_clearance,
            moving,
            stale,
        )

    def _pull_away_bound(self, cyc: Cycle) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(v_min, guess) of a clear pull-away, or (None, None): no stop ahead, the pull-away
        within every collision and road row of the problem (up to the slack the problem allows
        them: a walker on the pavement beside the lane sits inside the back-off of a car in its
        lane) and no VRU within the margin."""
        cfg = self.settings
        n = cfg.horizon_steps
        if cyc.zebra is not None and not LEGACY:  # no pull-away to a zebra stop: none needed
            return None, None
        v, dist = self._pull_away(cyc, n)
        if cyc.zebra is not None or v[-1] - v[0] < 0.2:
            return None, None
        if cyc.x_init[6] + dist[-1] > cyc.s_max:
            return None, None
        lay = self.solver.layout
        w = profile_guess(cyc, lay, v, np.full(n + 1, cyc.d0))
        if self.solver.row_violation(w, cyc.params) > cfg.slack_max:
            return None, None  # beyond what the slack covers: the pull-away is not clear
        return np.maximum(v - PULL_AWAY_TOLERANCE, 0.0), w

    def plan(self, request: PlanRequest) -> Trajectory:
        t0 = time.perf_counter()
        cfg = self.settings
        cyc = self.cycle(request, self.local)
        v0 = cyc.x_init[3]
        keep = cfg.vru_clearance > 0.0
        n_sweep = self._sweep_stages()
        if keep and v0 < cfg.hold_speed:
            v, dist = self._pull_away(cyc, n_sweep - 1)
            x, y, h = along_reference(cyc, dist)
            moving = v > cfg.stand_speed
            moving[0] = True  # the footprint where it stands: a VRU at its corner counts
            margin = cfg.vru_clearance
            if v0 < cfg.stand_speed + cfg.vru_start_speed:  # starting needs a little more
                margin += cfg.vru_start_buffer
            if conflicts(request, self._vrus(request), x, y, h, margin, moving, self.stale):
                if cfg.vru_reach_speed > 0.0 and v0 > cfg.stand_speed:
                    return self._verified_hold(cyc, request, t0, n_sweep)
                return self._stop(cyc, request, t0, "vru-hold", cfg.hold_decel)
        v_min, guess = self._pull_away_bound(cyc) if cfg.pull_away else (None, None)
        if guess is not None and keep:
            xs = self.solver.layout.split(guess)[0]
            if self._brushes(request, xs, n_sweep, start=True):
                v_min, guess = None, None
        solve_time, cpu0 = 0.0, self.solver.cpu_total
        plan = None
        if v_min is not None:
            plan = self.local.solve(cyc, cyc.params, guess, v_min)
            solve_time += plan.result.solve_time
            if plan.feasible:
                self.stats.statuses["pull-away"] += 1
                self.stats.events.append((float(request.t), "pull-away"))
            else:
                self.stats.statuses["retry:pull-away"] += 1
                plan = None
        if plan is None:
            plan = self.local.solve(cyc, cyc.params, stop_line_guess(self.local, cyc))
            solve_time += plan.result.solve_time
        tried_yield = False
        if not plan.feasible:  # a yielding guess: the warm start may sit on the wrong side
            self.stats.statuses["retry:" + plan.result.status] += 1
            plan = self.local.solve(cyc, cyc.params, yield_guess(cyc, self.solver))
            solve_time += plan.result.solve_time
            tried_yield = True
        self.stats.statuses[plan.result.status] += 1
        brushed = keep and plan.feasible and self._brushes(request, plan.states, n_sweep)
        if brushed and not tried_yield:
            self.stats.statuses["vru-guard"] += 1
            self.stats.events.append((float(request.t), "vru-guard"))
            plan = self.local.solve(cyc, cyc.params, yield_guess(cyc, self.solver))
            solve_time += plan.result.solve_time
            brushed = plan.feasible and self._brushes(request, plan.states, n_sweep)
        self.stats.solve_times.append(solve_time)
        self.stats.solve_cpus.append(self.solver.cpu_total - cpu0)
        if not plan.feasible or brushed:
            if v0 < cfg.stand_speed:
                return self._stop(cyc, request, t0, "standing-hold", cfg.hold_decel)
            self.stats.statuses["emergency-braking"] += 1
            self.stats.events.append((float(request.t), "emergency-braking"))
            self.local.reset()
            return emergency_trajectory(
                cyc, self.settings, request, self.name, time.perf_counter() - t0
            )
        return trajectory_from(
            plan, cyc, self.settings, request, self.name, time.perf_counter() - t0
        )
