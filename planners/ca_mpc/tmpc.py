"""`t-mpc`: guided local planners solved in parallel (D4.2 section 2.2, Figure 3; de Groot et
al.'s T-MPC).

Each cycle, the guidance (`guidance.guidance_paths`) gives up to `n_guided` homotopy-distinct
paths; each guides one local planner through its homotopy half-spaces, and one more local
planner runs without them. The local planners are solved at the same time by a pool of worker
processes sized to the cores (`SharedPool`; `workers = -1`: as many as cores, at most one per
local planner; each worker holds its own solver, built once; the warm starts travel with the
jobs, so a worker may solve any slot). Before issue 22 (`legacy=True`, `WorkerPool`): one
process per local planner, each keeping its slot's warm start; 5 processes on 2 cores wait
for each other. The feasible plan
of lowest cost is executed (none feasible: emergency braking, as in `ca-mpc`); the plan of the class executed last cycle has its cost scaled by
(1 - consistency_bonus) in that comparison, so the car does not flip between near-equal
manoeuvres. With `workers = 0` the same local planners are solved one after another in this
process (one solver, separate warm starts): the choice is the same, which a test checks.

Order of work in a cycle: the unguided local planner needs no guidance, so it is sent to its
worker before the guidance is computed, and solves while this process searches the guidance
paths; the guided ones follow (`submit`, then `collect`). The cycle's "solve" time
(`stats.solve_times`) runs from the first dispatch to the last answer.

Slots. Local planner i keeps the guidance class it had last cycle when that class is offered
again (so its warm start belongs to the same manoeuvre); new classes take the free slots and
start from their guidance path (its speeds and lateral offsets) instead of a warm start.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import time
import weakref
from dataclasses import dataclass

import numpy as np

from v2x.plan import PlanRequest, Trajectory

from ..base import Planner
from . import problem
from .cycle import Cycle, Frame, prepare
from .guidance import (
    GuidancePath,
    classify,
    from_states,
    guidance_paths,
    homotopy_params,
    signature_label,
)
from .local import LocalPlan, LocalPlanner, profile_guess
from .planner import PlannerStats, emergency_trajectory, trajectory_from, yield_guess
from .predict import ObstacleTracker, predict_for
from .problem import Layout, LocalSolver
from .rollout import build_sampler
from .settings import CaMpcSettings, CaMpcWeights, TMpcSettings
from .spline import interp

UNGUIDED = "unguided"


@dataclass(frozen=True)
class Job:
    """One local planner's problem of one cycle."""

    slot: int
    cycle: Cycle
    params: np.ndarray
    guess: np.ndarray | None
    """Initial guess; None: the slot's warm start."""
    retry: bool
    """Solve again from a yielding guess if the first solve fails (the unguided planner)."""


def run_job(slots: dict, solver: LocalSolver, job: Job) -> LocalPlan:
    lp = slots.setdefault(job.slot, LocalPlanner(solver))
    plan = lp.solve(job.cycle, job.params, job.guess)
    if not plan.feasible and job.retry:
        first = plan.result.solve_time
        plan = lp.solve(job.cycle, job.params, yield_guess(job.cycle, solver))
        plan.result.solve_time += first
    return plan


def timed_job(slots: dict, solver: LocalSolver, job: Job) -> tuple[LocalPlan, float]:
    """`run_job` and its CPU time in the process that solves it [s]."""
    c0 = time.process_time()
    plan = run_job(slots, solver, job)
    return plan, time.process_time() - c0


def reset_slots(slots: dict, which) -> None:
    for i in which:
        if i in slots:
            slots[i].reset()


def _worker(conn, cfg: CaMpcSettings, legacy: bool = False) -> None:
    problem.QP_LEGACY = legacy  # a spawned process: the switch as the parent's legacy planner
    solver = LocalSolver(cfg)
    solver.legacy = legacy
    slots: dict[int, LocalPlanner] = {}
    conn.send(("ready", solver.build_time))
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        kind = msg[0]
        if kind == "stop":
            return
        if kind == "reset":
            reset_slots(slots, msg[1])
            conn.send(("ok",))
        elif kind == "solve":
            out = [timed_job(slots, solver, job) for job in msg[1]]
            conn.send(("done", out))


class WorkerPool:
    """Worker processes, each with its own solver; local planner slot i lives in worker
    i % n."""

    def __init__(self, cfg: CaMpcSettings, n: int, legacy: bool = False) -> None:
        ctx = mp.get_context("spawn")
        self.conns, self.procs = [], []
        for _ in range(n):
            a, b = ctx.Pipe()
            p = ctx.Process(target=_worker, args=(b, cfg, legacy), daemon=True)
            p.start()
            b.close()
            self.conns.append(a)
            self.procs.append(p)
        self.build_times = [c.recv()[1] for c in self.conns]
        self._pending: list[list[list[Job]]] = [[] for _ in self.conns]
        self.job_cpu: dict[int, float] = {}
        """Slot -> CPU time of its last job in its worker [s]."""
        self._finalizer = weakref.finalize(self, WorkerPool._shutdown, self.conns, self.procs)

    def submit(self, jobs: list[Job]) -> None:
        """Send jobs to their workers without waiting (answers in `collect`)."""
        n = len(self.conns)
        per = [[] for _ in range(n)]
        for job in jobs:
            per[job.slot % n].append(job)
        for i, js in enumerate(per):
            if js:
                self.conns[i].send(("solve", js))
                self._pending[i].append(js)

    def collect(self) -> dict[int, LocalPlan]:
        """Slot -> plan of every submitted job (a worker answers its messages in order)."""
        results: dict[int, LocalPlan] = {}
        for conn, pending in zip(self.conns, self._pending):
            while pending:
                js = pending.pop(0)
                _, plans = conn.recv()
                for job, (plan, cpu) in zip(js, plans):
                    results[job.slot] = plan
                    self.job_cpu[job.slot] = cpu
        return results

    def solve(self, jobs: list[Job]) -> list[LocalPlan]:
        self.submit(jobs)
        results = self.collect()
        return [results[j.slot] for j in jobs]

    def reset(self, slots) -> None:
        for c in self.conns:
            c.send(("reset", list(slots)))
        for c in self.conns:
            c.recv()

    def close(self) -> None:
        self._finalizer()

    @staticmethod
    def _shutdown(conns, procs) -> None:
        for c in conns:
            try:
                c.send(("stop",))
                c.close()
            except (OSError, BrokenPipeError):
                pass
        for p in procs:
            p.join(timeout=2.0)
            if p.is_alive():
                p.terminate()


@dataclass(frozen=True, eq=False)
class JobCycle(Frame):
    """What a worker's solve needs of a `Cycle` (the warm start's frame, the stop bound and,
    for a job that may retry from a yielding guess, the cycle's parameters): a `SharedPool`
    sends this instead of the whole cycle (its predictions, window and zebra pickle ten times
    slower than these arrays)."""

    s_max: float
    params: np.ndarray | None


def job_cycle(cyc: Cycle, retry: bool) -> JobCycle:
    return JobCycle(
        t=cyc.t,
        x_init=cyc.x_init,
        s_ref=cyc.s_ref,
        x_ref=cyc.x_ref,
        y_ref=cyc.y_ref,
        heading_ref=cyc.heading_ref,
        d0=cyc.d0,
        s_max=cyc.s_max,
        params=cyc.params if retry else None,
    )


def _shared_worker(conn, cfg: CaMpcSettings) -> None:
    """A worker of a `SharedPool`: one solver, no slots of its own (each job brings its slot's
    previous plan, the warm start)."""
    solver = LocalSolver(cfg)
    conn.send(("ready", solver.build_time))
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg[0] == "stop":
            return
        _, job, previous = msg
        lp = LocalPlanner(solver)
        lp.previous = previous
        conn.send(("done", job.slot) + timed_job({job.slot: lp}, solver, job))


def pool_size() -> int:
    """The cores this process may run on (a `SharedPool`'s default size)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return max(os.cpu_count() or 1, 1)


class SharedPool:
    """Local planners solved by fewer worker processes than planners (issue 22: 5 processes on
    2 cores wait for each other): `n` workers, each with its own solver, take the cycle's jobs
    as they come free (the first free worker the next job, longest first). The slots' warm
    starts live here and travel with the jobs (a slot's previous plan, as the worker of a
    `WorkerPool` keeps it), so which worker solves a job does not change its plan."""

    def __init__(self, cfg: CaMpcSettings, n: int) -> None:
        ctx = mp.get_context("spawn")
        self.conns, self.procs = [], []
        for _ in range(n):
            a, b = ctx.Pipe()
            p = ctx.Process(target=_shared_worker, args=(b, cfg), daemon=True)
            p.start()
            b.close()
            self.conns.append(a)
            self.procs.append(p)
        self.build_times = [c.recv()[1] for c in self.conns]
        self.previous: dict[int, LocalPlan | None] = {}
        self._queue: list[Job] = []
        self._busy: dict[int, Job] = {}
        self._results: dict[int, LocalPlan] = {}
        self.job_cpu: dict[int, float] = {}
        """Slot -> CPU time of its last job in its worker [s]."""
        self.dispatched: list[int] = []
        """Slots in the order their jobs went to the workers (the caller may clear it)."""
        self._finalizer = weakref.finalize(self, WorkerPool._shutdown, self.conns, self.procs)

    def _dispatch(self) -> None:
        for i in range(len(self.conns)):
            if not self._queue:
                return
            if i not in self._busy:
                job = self._queue.pop(0)
                slim = dataclasses.replace(job, cycle=job_cycle(job.cycle, job.retry))
                self.conns[i].send(("solve", slim, self.previous.get(job.slot)))
                self._busy[i] = job
                self.dispatched.append(job.slot)

    def submit(self, jobs: list[Job]) -> None:
        """Queue jobs and start them on the free workers (answers in `collect`), the longest
        first by their slot's last CPU time (a slot new to the pool first of all): the last
        job to finish then is a short one. The order does not change a plan."""
        self._queue += sorted(jobs, key=lambda j: (-self.job_cpu.get(j.slot, math.inf), j.slot))
        self._dispatch()

    def collect(self) -> dict[int, LocalPlan]:
        """Slot -> plan of every submitted job, each worker given the next job when it answers."""
        while self._busy:
            index = {id(self.conns[i]): i for i in self._busy}
            for conn in mp_connection.wait([self.conns[i] for i in self._busy]):
                i = index[id(conn)]
                _, slot, plan, cpu = conn.recv()
                self.job_cpu[slot] = cpu
                del self._busy[i]
                self._results[slot] = plan
                self.previous[slot] = plan
            self._dispatch()
        results, self._results = self._results, {}
        return results

    def solve(self, jobs: list[Job]) -> list[LocalPlan]:
        self.submit(jobs)
        results = self.collect()
        return [results[j.slot] for j in jobs]

    def reset(self, slots) -> None:
        for i in slots:
            self.previous.pop(i, None)

    def close(self) -> None:
        self._finalizer()


class SequentialPool:
    """The same local planners, one after another in this process, sharing one solver."""

    def __init__(self, cfg: CaMpcSettings) -> None:
        self.solver = LocalSolver(cfg)
        self.slots: dict[int, LocalPlanner] = {}
        self._pending: list[Job] = []
        self.job_cpu: dict[int, float] = {}

    def submit(self, jobs: list[Job]) -> None:
        self._pending += jobs

    def collect(self) -> dict[int, LocalPlan]:
        jobs, self._pending = self._pending, []
        out = {}
        for job in jobs:
            out[job.slot], self.job_cpu[job.slot] = timed_job(self.slots, self.solver, job)
        return out

    def solve(self, jobs: list[Job]) -> list[LocalPlan]:
        return [run_job(self.slots, self.solver, job) for job in jobs]

    def reset(self, slots) -> None:
        reset_slots(self.slots, slots)

    def close(self) -> None:
        pass


@dataclass(frozen=True)
class Candidate:
    slot: int
    label: str
    plan: LocalPlan
    score: float


class TMpcPlanner(Planner):
    """Guided + unguided CA-MPC local planners in parallel; the best feasible plan is executed."""

    name = "t-mpc"

    def __init__(
        self,
        settings: CaMpcSettings | None = None,
        weights: CaMpcWeights | None = None,
        tmpc: TMpcSettings | None = None,
        legacy: bool = False,
    ) -> None:
        self.settings = settings or CaMpcSettings()
        self.weights = weights or CaMpcWeights()
        self.tmpc = tmpc or TMpcSettings()
        self.layout = Layout(self.settings)
        build_sampler(self.settings)  # the executed plan's rollout (`trajectory_from`), here
        self.n_slots = self.tmpc.n_guided + (1 if self.tmpc.unguided else 0)
        self.legacy = legacy
        """Before issue 22 (the benchmark's baseline): one worker process per local planner
        (`workers = -1`), each keeping its slot's warm start, and the guidance a candidate
        at a time (`guidance.LEGACY`, module-wide)."""
        if self.tmpc.workers == 0:
            self.pool = SequentialPool(self.settings)
        elif legacy:
            workers = self.n_slots if self.tmpc.workers == -1 else self.tmpc.workers
            self.pool = WorkerPool(self.settings, min(workers, self.n_slots), legacy=True)
        else:  # -1: as many workers as cores, at most one per local planner
            workers = pool_size() if self.tmpc.workers == -1 else self.tmpc.workers
            self.pool = SharedPool(self.settings, min(workers, self.n_slots))
        cfg = self.settings
        self.tracker = ObstacleTracker(cfg.track_timeout, cfg.sigma_pos_min)
        self.stats = PlannerStats()
        self.slot_label: dict[int, str] = {}
        self.slot_plan: dict[int, LocalPlan] = {}
        self.chosen_label: str | None = None
        self._label_of: dict[int, str] = {}
        self.last_candidates: list[Candidate] = []
        self.last_guidance: list[GuidancePath] = []
        self.last_cycle: Cycle | None = None
        self.cycle_cpu: list[dict] = []
        """Per cycle, this process's CPU time of its phases (prepare, guidance, choice) and
        each job's in the process that solved it [s]: what a cycle would take on idle cores
        (`bench_ca_mpc.py`), where the wall clock of a loaded machine says little."""
        self._jobs: list[Job] = []

    def close(self) -> None:
        self.pool.close()

    def reset(self) -> None:
        self.tracker.reset()
        self.pool.reset(range(self.n_slots))
        self.slot_label.clear()
        self.slot_plan.clear()
        self.chosen_label = None

    def _executed(self, cyc: Cycle) -> np.ndarray | None:
        """Last cycle's executed plan re-timed to this cycle (states (N+1, 7)), if any."""
        if self.chosen_label is None:
            return None
        for slot in self.slot_label:
            plan = self.slot_plan.get(slot)
            if plan is not None and plan.feasible and self._label_of.get(slot) == self.chosen_label:
                tk = plan.t + self.settings.dt * np.arange(plan.states.shape[0])
                tn = cyc.t + self.settings.dt * np.arange(plan.states.shape[0])
                xs = np.stack(
                    [interp(tn, tk, plan.states[:, i]) for i in range(plan.states.shape[1])],
                    axis=1,
                )
                xs[0, :2] = cyc.x_init[:2]
                return xs
        return None

    def _nominal(self) -> np.ndarray | None:
        if self.chosen_label is None:
            return None
        for slot, label in self.slot_label.items():
            if label == self.chosen_label and slot in self.slot_plan:
                return self.slot_plan[slot].states[:, :2]
        return None

    def _cycle(self, request: PlanRequest) -> Cycle:
        cfg = self.settings
        tracks = self.tracker.update(request)
        preds = predict_for(cfg, tracks, request.t)
        nominal = self._nominal()
        if nominal is not None:  # the executed plan, re-timed: a stage is dt, a cycle less
            shift = request.t - next(p.t for p in self.slot_plan.values())
            tk = cfg.dt * np.arange(cfg.horizon_steps + 1)
            nominal = np.stack([interp(tk + shift, tk, nominal[:, i]) for i in range(2)], axis=1)
        return prepare(request, cfg, self.weights, self.layout, preds, nominal)

    def _assign(self, paths: list[GuidancePath]) -> dict[int, GuidancePath | None]:
        """Slot -> guidance path (None: the unguided planner), keeping slots' classes."""
        out: dict[int, GuidancePath | None] = {}
        n_g = self.tmpc.n_guided
        if self.tmpc.unguided:
            out[n_g] = None
        free = [i for i in range(n_g)]
        rest = []
        for g in paths:
            keep = [i for i in free if self.slot_label.get(i) == g.label]
            if keep:
                out[keep[0]] = g
                free.remove(keep[0])
            else:
                rest.append(g)
        for g in rest:
            out[free.pop(0)] = g
        return out

    def _guided_jobs(self, cyc: Cycle, request: PlanRequest, early: Job | None):
        """(jobs of every slot in slot order, guidance paths, slot -> path) (`early`: the
        unguided job, already submitted)."""
        cfg, lay = self.settings, self.layout
        half_w = 0.5 * request.ego.width + cfg.road_margin
        extra = ()
        executed = self._executed(cyc)
        if executed is not None and cyc.predictions:
            extra = (from_states(cyc, executed[:, :2], executed[:, 3], cyc.discs.radius),)
        # with no obstacle in the problem: one "free" path, so that guided planners still run
        # when there is no unguided one
        paths = guidance_paths(
            cyc, cfg, self.tmpc, cyc.discs.radius, half_w, self.chosen_label, extra
        )
        assign = self._assign(paths)
        jobs = []
        for slot in sorted(assign):
            g = assign[slot]
            if g is None:
                jobs.append(early)
                continue
            if self.legacy:
                params = lay.pack(
                    cyc.window,
                    cyc.l_r,
                    cyc.wheelbase,
                    half_w,
                    cyc.discs.offsets,
                    self.weights,
                    cyc.obstacles,
                    homotopy_params(g, cyc.predictions, lay),
                )
            else:  # the cycle's parameters (packed once, `prepare`) with this path's half-spaces
                params = cyc.params.copy()
                params[lay.np - lay.n_hom :] = homotopy_params(g, cyc.predictions, lay).ravel()
            same = (
                self.slot_label.get(slot) == g.label
                and slot in self.slot_plan
                and self.slot_plan[slot].feasible
            )
            guess = None if same else profile_guess(cyc, lay, g.speed, g.d)
            jobs.append(Job(slot=slot, cycle=cyc, params=params, guess=guess, retry=False))
        return jobs, paths, assign

    def plan(self, request: PlanRequest) -> Trajectory:
        c0 = time.process_time()
        self._marks: dict[str, float] = {}
        out = self._plan(request)
        m = self._marks
        slots = [j.slot for j in self._jobs]
        order = getattr(self.pool, "dispatched", None)
        slots = [i for i in order if i in slots] if order else slots
        if order is not None:
            order.clear()
        self.cycle_cpu.append(
            {
                "prepare": m["early"] - c0,
                "guidance": m["guided"] - m["early"],
                "choice": time.process_time() - m["collected"],
                "jobs": [self.pool.job_cpu.get(i, 0.0) for i in slots],
                "early": [i == self.tmpc.n_guided and self.tmpc.unguided for i in slots],
            }
        )
        return out

    def _plan(self, request: PlanRequest) -> Trajectory:
        t0 = time.perf_counter()
        cfg = self.settings
        cyc = self._cycle(request)
        t_solve = time.perf_counter()
        self._marks["early"] = time.process_time()
        early = None
        if self.tmpc.unguided:  # needs no guidance: its worker solves while the guidance runs
            early = Job(
                slot=self.tmpc.n_guided, cycle=cyc, params=cyc.params, guess=None, retry=True
            )
            self.pool.submit([early])
        try:
            jobs, paths, assign = self._guided_jobs(cyc, request, early)
        except BaseException:
            self.pool.collect()  # the unguided answer, so the next cycle does not read it
            raise
        self._marks["guided"] = time.process_time()
        self.pool.submit([j for j in jobs if j is not early])
        results = self.pool.collect()
        self._marks["collected"] = time.process_time()
        self._jobs = jobs
        plans = [results[j.slot] for j in jobs]
        solve_wall = time.perf_counter() - t_solve
        self.slot_label = {}
        self.slot_plan = {}
        self._label_of = {}
        cands = []
        for job, plan in zip(jobs, plans):
            g = assign[job.slot]
            label = UNGUIDED if g is None else g.label
            self.slot_label[job.slot] = label
            self.slot_plan[job.slot] = plan
            self.stats.statuses[plan.result.status] += 1
            if not plan.feasible:
                continue
            if g is None:  # the unguided plan's own class decides its consistency bonus
                s, d = self._frenet_of(cyc, plan)
                label_cls = signature_label(classify(cyc, s, d, cyc.predictions), cyc.predictions)
            else:
                label_cls = label
            score = plan.cost * (
                (1.0 - self.tmpc.consistency_bonus) if label_cls == self.chosen_label else 1.0
            )
            self._label_of[job.slot] = label_cls
            cands.append(Candidate(slot=job.slot, label=label_cls, plan=plan, score=score))
        self.stats.solve_times.append(solve_wall)
        self.last_candidates, self.last_guidance, self.last_cycle = cands, paths, cyc
        if not cands:
            self.chosen_label = None
            self.stats.statuses["emergency-braking"] += 1
            self.stats.events.append((float(request.t), "emergency-braking"))
            return emergency_trajectory(cyc, cfg, request, self.name, time.perf_counter() - t0)
        best = min(cands, key=lambda c: (c.score, c.slot))
        self.chosen_label = best.label
        self.stats.chosen[best.label] += 1
        return trajectory_from(best.plan, cyc, cfg, request, self.name, time.perf_counter() - t0)

    @staticmethod
    def _frenet_of(cyc: Cycle, plan: LocalPlan):
        from hdmap.polyline import project_on_polyline

        s, d = project_on_polyline(
            cyc.x_ref, cyc.y_ref, cyc.s_ref, plan.states[:, 0], plan.states[:, 1]
        )
        return s, d


__all__ = ["TMpcPlanner", "WorkerPool", "SharedPool", "SequentialPool"]
