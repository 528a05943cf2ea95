"""EXP1 solver timings in closed loop (urban-vru variants around the zebra, in-process planner).

1. Solver candidates (`CaMpcSettings.solver`): ipopt (exact Hessian), fatrop (structure
   detection), sqpmethod + hpipm as real-time iterations; `--jit` adds ipopt with the problem's
   functions compiled to C (minutes of build). sqp-hpipm's Hessian and Jacobian come from the
   compiled stage functions (`codegen`, the default); a `+vm` suffix (`sqp-hpipm:2+vm`) runs
   the same solver with CasADi's own derivatives in its virtual machine, the baseline of the
   printed speed-up. Per candidate: median / p95 / p99 / max of the planner time (the whole
   `plan()` per cycle) and of the solver's share (a retry from the yielding guess included),
   its statuses, collisions and failed cycles over the variants. The planner's shipped default
   (`CaMpcSettings()`, sqp-hpipm:2 today) is always a candidate: it is added when `--solvers`
   leaves it out.
2. One local planner (the default solver): median / p99 / max of the planner time. Targets:
   median <= 10 ms, p99 <= 30 ms, judged on the whole `plan()` (the solver's share beside).
   `--replay N` re-solves that planner's recorded problems N times each, alternating the
   compiled and the virtual-machine derivatives, and keeps the fastest: the cost of a solve
   without the machine's other load, and the ratio of the two measured side by side.
3. T-MPC: the full cycle with 4 guided + 1 unguided local planners (`plan` wall time,
   guidance included) and the parallel solve alone: p99. Target: p99 <= 100 ms (t_loop).
   Printed with its ratio to one local planner's whole `plan()` p99, same run.

Before and after issue 22, same run (`--baseline`, on by default; `--no-baseline` skips the
"before" runs): the default planner runs once more with the code path before issue 22
(`CaMpcPlanner(legacy=True)`: the cycle prepared twice, the warm start and the rollout computed
again where reused, the parameters converted to CasADi per call, the nlpsol called with a
dict; built under `problem.QP_LEGACY`: hpipm's iteration cap 30 and the multipliers
warm-started whatever their size; the `LEGACY` switches of `LEGACY_MODULES`: the predictions a
track at a time, the cycle's projections, zebra rules and rollouts as before), and T-MPC once more as
before (`TMpcPlanner(legacy=True)`: one worker process per local planner, 5 on this machine's
cores, each solver with `problem.QP_LEGACY`, and the guidance a candidate at a time,
`guidance.LEGACY`) beside the shared pool of as many workers as cores. Both print CPU-time
figures beside the wall clock (a loaded machine stretches the wall clock, not the CPU time):
for one planner, plan() and its solver calls in CPU time and their ratio (issue 22's targets:
plan() <= 1.3x the solver, plan() p99 <= 15 ms, solver median <= 5 ms, p99 <= 10 ms); for
T-MPC, the cycle a schedule of the measured CPU times gives on idle cores (each process's CPU
time of its part: this process's prepare, guidance and choice, each local planner's solve in
its worker; run on the cores as the pool runs them: a free worker takes the next job, the
processes share the cores evenly; target p99 <= 30 ms on 2 cores). Beside it, the floor those
CPU times allow (`cycle_floor`: no schedule on that many cores is faster), so that a missed
cycle target says whether the schedule or the solves miss it.

Issue 22's second round outside the solver (`--baseline-round2`, on with `--baseline`): one more
paired run of the shipped planner against itself with the `LEGACY` switches of `ROUND2_MODULES`
on (the code of main e6d6111), and the slowest cycles of the "after" planner (plan()'s p99: its
solver CPU beside the time outside it). Its third round (`--baseline-round3`, on with
`--baseline`): the same with the `LEGACY` switches of `ROUND3_MODULES` (the code of main
b79744f).

A verdict that cannot be reached (the default planner failed, T-MPC not run) is said and the
script exits 1. `--quick`: 1 variant x 4 s, the default and its +vm baseline, replay 1.

Usage:

    python benchmarks/bench_ca_mpc.py [--variants 3] [--drive-time 6] [--solvers sqp-hpipm:2,sqp-hpipm:2+vm,ipopt,fatrop] [--jit] [--no-tmpc] [--no-baseline] [--no-baseline-round2] [--no-baseline-round3] [--cores 2] [--replay 3] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from verdict import Verdicts, add_arguments

from cosim.features.vru.variants import zebra_variants
from cosim.links import InProcessLink, with_planner_time
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from planners.ca_mpc import (
    cycle,
    guidance,
    predict,
    problem,
    rollout,
    spline,
    zebra,
)
from planners.ca_mpc.planner import CaMpcPlanner
from planners.ca_mpc.problem import LocalSolver
from planners.ca_mpc.settings import CaMpcSettings, TMpcSettings
from planners.ca_mpc.switches import ROUND2, ROUND3, Switch
from planners.ca_mpc.tmpc import TMpcPlanner


def _label(m) -> str:
    """A switch's name as printed: `planner`, `zebra.PATHS_LEGACY`."""
    return m.__name__ if isinstance(m, Switch) else m.__name__.split(".")[-1]


ROUND3_MODULES = ROUND3
"""The switches that select the code before issue 22's third round outside the solver (main
b79744f; `planners.ca_mpc.switches.ROUND3`): `--baseline-round3`'s "before" (the shipped
planner with these on)."""
ROUND2_MODULES = ROUND2 + ROUND3_MODULES
"""The switches that select the code before issue 22's second round outside the solver (main
e6d6111; `planners.ca_mpc.switches.ROUND2`, and the third round's, which came after it):
`--baseline-round2`'s "before" (the shipped planner with these on)."""
LEGACY_MODULES = (guidance, predict, cycle, spline, zebra, rollout) + ROUND2_MODULES
"""The modules whose `LEGACY` switch the "before" planner plans with (the code before issue 22:
the guidance a candidate at a time, the predictions a track at a time, and the work outside the
solver before it: `prepare`'s projections, radii, obstacle distances, median and gradient one
by one; the zebra rules' polygons built per call and their walkers one at a time; the rollouts
converted to and from CasADi's DM and the sampler in the virtual machine)."""

TMPC_TARGET_MS = 30.0
"""Issue 22's T-MPC cycle target on 2 idle cores, p99 [ms]."""
URBAN = True
"""Plan at the request's target speed, as urban-vru's scenario.toml sets (`v_ref_from_target`;
Table 1's default is 2.5 m/s): the benchmark measures the shipped EXP1 scenario."""


class _Timed(InProcessLink):
    """Wall clock and this process's CPU time of every plan() (the CPU time does not count
    the time the process waits for a core: other load shows in the wall clock only)."""

    def __init__(self, planner, walls, cpus):
        super().__init__(planner)
        self.walls, self.cpus = walls, cpus

    def result(self, req):
        t0, c0 = time.perf_counter(), time.process_time()
        out = super().result(req)
        self.walls.append(time.perf_counter() - t0)
        self.cpus.append(time.process_time() - c0)
        if out is None:  # the planner raised: its "fast" cycles would be no figures at all
            raise RuntimeError(f"the planner failed at t = {req.t:.1f} s: {self.last_error}")
        return out

    def close(self):
        pass


TRAJECTORY_FIELDS = ("t", "x", "y", "heading", "speed", "accel", "curvature")


class _Paired(InProcessLink):
    """Both planners ("after", which drives the car, and "before", the code before issue 22 with
    the legacy module switches on while it plans) plan every request, the order alternating
    cycle by cycle, so that both see the same load; the wall clock and CPU time of each plan(),
    and whether the two trajectories are the same bit for bit."""

    def __init__(self, after, before, rec, modules=LEGACY_MODULES):
        super().__init__(after)
        self.before, self.rec, self.k = before, rec, 0
        self.modules = modules

    def result(self, req):
        order = [("after", self.planner), ("before", self.before)]
        if self.k % 2:
            order.reverse()
        self.k += 1
        outs = {}
        for name, planner in order:
            for m in self.modules:
                m.LEGACY = name == "before"
            try:
                t0, c0 = time.perf_counter(), time.process_time()
                outs[name] = planner.plan(req)
                self.rec[name]["cpu"].append(time.process_time() - c0)
                self.rec[name]["wall"].append(time.perf_counter() - t0)
            finally:
                for m in self.modules:
                    m.LEGACY = False
        a, b = outs["after"], outs["before"]
        same = all(np.array_equal(getattr(a, f), getattr(b, f)) for f in TRAJECTORY_FIELDS)
        same = same and np.array_equal(a.controls["steer"], b.controls["steer"])
        self.rec["same"].append(same and a.status == b.status)
        return with_planner_time(a, self.rec["after"]["wall"][-1])

    def close(self):
        pass


def paired_loop(after, before, scenarios, modules=LEGACY_MODULES) -> dict:
    """`closed_loop` with `_Paired` (the "before" planner with the `LEGACY` switches of
    `modules` on): name -> {"cpu", "wall"} lists, "same" (per cycle), and the collisions and
    failed cycles of the runs."""
    rec = {"after": {"cpu": [], "wall": []}, "before": {"cpu": [], "wall": []}, "same": []}
    collisions = failed = 0
    for scen in scenarios:
        after.reset()
        before.reset()
        res = CoSimulation(
            scen, link_factory=lambda spec: _Paired(after, before, rec, modules)
        ).run()
        e = run_metrics(res)["run"]["vru"]["EGO"]
        collisions += e["collisions"]
        failed += e["failed_cycles"]
    rec["collisions"], rec["failed"] = collisions, failed
    return rec


def _print_pair(rec: dict, before, after) -> dict:
    """Print a paired run's figures, before and after: name -> (plan() CPU median, p99, solver
    CPU median, p99 [ms], mean CPU outside the solver [ms])."""
    figs = {}
    for name, planner in (("before", before), ("after", after)):
        w, c, sc = rec[name]["wall"], rec[name]["cpu"], planner.stats.solve_cpus
        wm, _, wp, _ = stats_ms(w)
        cm, _, cp, _ = stats_ms(c)
        sm, _, sp, _ = stats_ms(sc)
        over = (np.asarray(c) - np.asarray(sc)) * 1e3
        figs[name] = (cm, cp, sm, sp, float(np.mean(over)))
        print(
            f"  {name:<7} plan() wall median {wm:.1f} p99 {wp:.1f} ms; CPU: plan() median "
            f"{cm:.1f} p99 {cp:.1f} ms, solver calls median {sm:.1f} p99 {sp:.1f} ms, plan() / "
            f"solver {cm / sm:.2f}x (median), {cp / sp:.2f}x (p99), outside the solver mean "
            f"{np.mean(over):.2f} ms, median {np.median(over):.2f} ms"
        )
    return figs


def _print_slowest(cpus, planner, k: int = 4) -> None:
    """Which cycles make plan()'s p99: the `k` slowest cycles' plan() and solver CPU times
    (when every cycle solved, so that the two lists align)."""
    sc = planner.stats.solve_cpus
    if len(sc) != len(cpus):
        return
    c, s = np.asarray(cpus) * 1e3, np.asarray(sc) * 1e3
    top = np.argsort(-c)[:k]
    print(
        f"  after: the {k} slowest cycles (plan()'s p99 lies among them), plan() / solver / "
        "outside CPU [ms]: "
        + "; ".join(f"{c[i]:.1f} / {s[i]:.1f} / {c[i] - s[i]:.1f}" for i in top)
    )


def closed_loop(planner, scenarios, cpus=None):
    walls, collisions, failed = [], 0, 0
    cpus = [] if cpus is None else cpus
    for scen in scenarios:
        planner.reset()
        res = CoSimulation(scen, link_factory=lambda spec: _Timed(planner, walls, cpus)).run()
        e = run_metrics(res)["run"]["vru"]["EGO"]
        collisions += e["collisions"]
        failed += e["failed_cycles"]
    return np.array(planner.stats.solve_times), np.array(walls), collisions, failed


class _Recorder:
    """Stands in for a local planner's solver: records every problem it is given."""

    def __init__(self, solver):
        self.inner, self.layout, self.cfg, self.problems = solver, solver.layout, solver.cfg, []

    def solve(self, *args):
        res = self.inner.solve(*args)
        self.problems.append((args, res.success, args[3] is None))
        return res

    def __getattr__(self, name):  # everything else (row checks, rollouts) is the solver's
        return getattr(self.inner, name)


def replay(solvers: dict, problems, repeats: int) -> dict:
    """Every recorded problem solved `repeats` times by each solver, interleaved, the fastest
    wall clock of `LocalSolver.solve` (rollout check included) kept: name -> (per solve, per
    cycle) [s], a failed warm-started solve and its retry making one cycle."""
    best = {name: [] for name in solvers}
    for args, _, _ in problems:
        times = {name: np.inf for name in solvers}
        for _ in range(repeats):
            for name, s in solvers.items():
                t0 = time.perf_counter()
                s.solve(*args)
                times[name] = min(times[name], time.perf_counter() - t0)
        for name in solvers:
            best[name].append(times[name])
    out = {}
    for name, t in best.items():
        cycles, i = [], 0
        while i < len(t):
            retry = not problems[i][1] and i + 1 < len(t) and problems[i + 1][2]
            cycles.append(t[i] + t[i + 1] if retry else t[i])
            i += 2 if retry else 1
        out[name] = (np.array(t), np.array(cycles))
    return out


def stats_ms(a):
    a = np.asarray(a) * 1e3
    return np.median(a), np.percentile(a, 95), np.percentile(a, 99), a.max()


def idle_cycle(c: dict, cores: int, workers: int) -> float:
    """The wall clock of one T-MPC cycle on `cores` idle cores from its CPU times (`c`: an entry
    of `TMpcPlanner.cycle_cpu`) [s]: this process prepares, then guides while the unguided job
    (released after the prepare) runs, the guided jobs are released when the guidance ends; at
    most `workers` jobs run at once (the others wait in order for a free worker); the runnable
    processes share the cores evenly; the choice follows the last answer."""
    t, main_left = c["prepare"], c["guidance"]
    waiting = [[cpu] for cpu, early in zip(c["jobs"], c["early"]) if early]  # the unguided
    guided = [[cpu] for cpu, early in zip(c["jobs"], c["early"]) if not early]
    if main_left <= 0.0:
        waiting += guided
    running: list = []
    while True:
        while waiting and len(running) < workers:
            running.append(waiting.pop(0))
        n = len(running) + (1 if main_left > 0.0 else 0)
        if n == 0:
            break
        rate = min(1.0, cores / n)
        step = min([j[0] for j in running] + ([main_left] if main_left > 0.0 else [])) / rate
        t += step
        for j in running:
            j[0] -= step * rate
        if main_left > 0.0:
            main_left -= step * rate
            if main_left <= 1e-12:
                main_left = 0.0
                waiting += guided  # the guided jobs, in slot order
        running = [j for j in running if j[0] > 1e-12]
    return t + c["choice"]


def cycle_floor(c: dict, cores: int) -> float:
    """A lower bound on the wall clock of one T-MPC cycle on `cores` idle cores from its CPU
    times (`c` as `idle_cycle` takes it) [s], whatever the schedule: the work shared by all the
    cores, and the two chains no schedule shortens (prepare, the unguided job, the choice;
    prepare, guidance, the longest guided job, the choice)."""
    early = [cpu for cpu, e in zip(c["jobs"], c["early"]) if e]
    guided = [cpu for cpu, e in zip(c["jobs"], c["early"]) if not e]
    total = c["prepare"] + c["guidance"] + c["choice"] + sum(c["jobs"])
    return max(
        total / cores,
        c["prepare"] + max(early, default=0.0) + c["choice"],
        c["prepare"] + c["guidance"] + max(guided, default=0.0) + c["choice"],
    )


def default_solver_name() -> str:
    """The planner's shipped solver as a `--solvers` entry (sqp-hpipm:N for N SQP iterations)."""
    d = CaMpcSettings()
    return d.solver + (f":{d.sqp_iters}" if d.solver == "sqp-hpipm" else "")


def _round_pair(scenarios, name: str, which: str, modules, commit: str):
    """One round's paired run outside the solver: the shipped planner against itself with the
    round's `LEGACY` switches (`modules`, main `commit`'s code), printed; returns the record, the
    "after" planner and `_print_pair`'s figures."""
    after = CaMpcPlanner(CaMpcSettings(v_ref_from_target=URBAN))
    before = CaMpcPlanner(CaMpcSettings(v_ref_from_target=URBAN))
    rec = paired_loop(after, before, scenarios, modules)
    same = rec["same"]
    print(
        f"\none local planner ({name}), before / after issue 22's {which} round "
        f"outside the solver, paired (before = the shipped planner with the LEGACY "
        f"switches of {', '.join(_label(m) for m in modules)}: "
        f"main {commit}'s code); load average {os.getloadavg()[0]:.1f}; identical "
        f"trajectories in {sum(same)} of {len(same)} cycles; collisions "
        f"{rec['collisions']}, failed cycles {rec['failed']}:"
    )
    return rec, after, _print_pair(rec, before, after)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=3)
    ap.add_argument("--drive-time", type=float, default=6.0)
    ap.add_argument(
        "--solvers",
        default="sqp-hpipm:2,sqp-hpipm:2+vm,ipopt,fatrop",
        help="comma-separated; sqp-hpipm:N runs N SQP iterations per cycle; the planner's "
        "default is added when missing",
    )
    ap.add_argument("--jit", action="store_true")
    ap.add_argument("--no-tmpc", action="store_true")
    ap.add_argument(
        "--no-baseline",
        dest="baseline",
        action="store_false",
        help="skip the baseline; by default the script also runs the code before issue 22 (one planner: CaMpcPlanner(legacy=True); "
        "T-MPC: one process per planner, legacy guidance) and print both, same run",
    )
    ap.add_argument(
        "--no-baseline-round2",
        dest="baseline_round2",
        action="store_false",
        help="skip the second paired run (before = the shipped planner with the LEGACY switches "
        "of issue 22's second round outside the solver, main e6d6111's code)",
    )
    ap.add_argument(
        "--no-baseline-round3",
        dest="baseline_round3",
        action="store_false",
        help="skip the third paired run (before = the shipped planner with the LEGACY switches "
        "of issue 22's third round outside the solver, main b79744f's code)",
    )
    ap.add_argument(
        "--cores", type=int, default=2, help="cores of T-MPC's idle-machine cycle estimate"
    )
    ap.add_argument(
        "--replay",
        type=int,
        default=3,
        help="re-solve the default planner's problems N times each with the compiled and "
        "the virtual-machine derivatives, fastest kept (0: skip)",
    )
    add_arguments(ap)
    args = ap.parse_args(argv)
    default = CaMpcSettings()
    default_name = default_solver_name()
    if args.quick:
        args.variants, args.drive_time, args.replay = 1, 4.0, 1
        args.solvers = f"{default_name},{default_name}+vm"
    v = Verdicts("bench_ca_mpc", planner_time=True)
    scenarios = zebra_variants(
        args.variants, seed=0, drive_time=args.drive_time, planner="ca-mpc", options={}
    )
    names = [s for s in args.solvers.split(",") if s]
    if default_name not in names and default.solver not in names:
        print(f"the planner's default {default_name} is not in --solvers: added first")
        names.insert(0, default_name)
    cands = [(s, False) for s in names] + ([("ipopt", True)] if args.jit else [])
    print(
        f"closed loop: {args.variants} urban-vru variants x {args.drive_time:g} s, load average "
        f"{os.getloadavg()[0]:.1f} at the start (on a shared machine expect others' load in the figures)"
    )
    print(
        f"{'solver':<16}{'build s':>9}{'plan med':>10}{'plan p99':>10}{'solver med':>11}"
        f"{'p95':>7}{'p99':>7}{'max ms':>8}{'cycles':>8}{'collisions':>11}{'failed':>8}  statuses"
    )
    single = None
    medians = {}
    for solver, jit in cands:
        t0 = time.perf_counter()
        spec, vm, _ = solver.partition("+vm")
        base, _, iters = spec.partition(":")  # sqp-hpipm:N = N SQP iterations per cycle
        extra = {"sqp_iters": int(iters)} if iters else {}
        planner = CaMpcPlanner(
            CaMpcSettings(solver=base, jit=jit, codegen=not vm, v_ref_from_target=URBAN, **extra)
        )
        build = time.perf_counter() - t0
        recorder = planner.local.solver = _Recorder(planner.solver)
        cpus = []
        try:
            solve, walls, coll, failed = closed_loop(planner, scenarios, cpus)
        except RuntimeError as exc:
            print(f"{solver}: {exc}")
            continue
        med, p95, p99, mx = stats_ms(solve)
        pmed, _, pp99, _ = stats_ms(walls)
        name = solver + (" +jit" if jit else "")
        st = dict(planner.stats.statuses.most_common(5))
        print(
            f"{name:<16}{build:>9.1f}{pmed:>10.1f}{pp99:>10.1f}{med:>11.1f}{p95:>7.1f}{p99:>7.1f}"
            f"{mx:>8.1f}{solve.size:>8}{coll:>11}{failed:>8}  {st}"
        )
        medians[solver] = (pmed, pp99)
        if solver in (default_name, default.solver) and single is None and not jit:
            single = (med, p99, mx, stats_ms(walls), stats_ms(cpus))
            problems, default_solver = recorder.problems, planner.solver
    for solver in list(medians):
        if solver.endswith("+vm") and solver[:-3] in medians:
            (m1, q1), (m0, q0) = medians[solver[:-3]], medians[solver]
            print(
                f"{solver[:-3]}: compiled stage derivatives vs the virtual machine, same run, "
                f"planner time: median {m0 / m1:.2f}x, p99 {q0 / q1:.2f}x faster"
            )
    fig = f"EXP1 one local planner ({default_name})"
    if single is not None:
        med, p99, mx, (wmed, _, wp99, wmx), (cmed, _, cp99, cmx) = single
        print(
            f"\none local planner ({default_name}): planner time (whole plan()) median "
            f"{wmed:.1f} ms, p99 {wp99:.1f} ms, max {wmx:.1f} ms (targets 10 / 30 ms: "
            f"{'met' if wmed <= 10 and wp99 <= 30 else 'missed'}); solver's share median "
            f"{med:.1f} ms, p99 {p99:.1f} ms, max {mx:.1f} ms; plan() CPU time (without waits "
            f"for a core) median {cmed:.1f} ms, p99 {cp99:.1f} ms, max {cmx:.1f} ms"
        )
        v.check(f"{fig}: planner time median", "<= 10 ms", wmed, "ms", wmed <= 10)
        v.check(f"{fig}: planner time p99", "<= 30 ms", wp99, "ms", wp99 <= 30)
    else:
        for what, target in (("median", "<= 10 ms"), ("p99", "<= 30 ms")):
            v.unreached(f"{fig}: planner time {what}", target, "the default planner did not run")
    if single is not None and args.baseline:
        after = CaMpcPlanner(CaMpcSettings(v_ref_from_target=URBAN))
        problem.QP_LEGACY = True  # read when the solver is built: hpipm's options before
        try:
            before = CaMpcPlanner(CaMpcSettings(v_ref_from_target=URBAN), legacy=True)
        finally:
            problem.QP_LEGACY = False
        rec = paired_loop(after, before, scenarios)
        same = rec["same"]
        print(
            f"\none local planner ({default_name}), before / after issue 22, paired: both plan "
            f"every request of the same closed loop, in alternating order (before = "
            f"CaMpcPlanner(legacy=True), the LEGACY switches, problem.QP_LEGACY); load average "
            f"{os.getloadavg()[0]:.1f}; identical trajectories in {sum(same)} of {len(same)} "
            f"cycles; collisions {rec['collisions']}, failed cycles {rec['failed']}:"
        )
        figs = _print_pair(rec, before, after)
        (_, _, _, _, ob), (cm, cp, sm, sp, oa) = figs["before"], figs["after"]
        print(f"  outside the solver: {ob:.2f} -> {oa:.2f} ms a cycle (mean CPU time)")
        _print_slowest(rec["after"]["cpu"], after)
        if args.baseline_round2:
            rec2, _, figs2 = _round_pair(scenarios, default_name, "second", ROUND2_MODULES,
                                         "e6d6111")  # fmt: skip
            print(
                f"  outside the solver: {figs2['before'][4]:.2f} -> {figs2['after'][4]:.2f} ms "
                "a cycle (mean CPU time)"
            )
        if args.baseline_round3:
            rec3, after3, figs3 = _round_pair(scenarios, default_name, "third", ROUND3_MODULES,
                                              "b79744f")  # fmt: skip
            (b_cm, _, b_sm, _, b_o), (a_cm, _, a_sm, _, a_o) = figs3["before"], figs3["after"]
            print(
                f"  outside the solver: {b_o:.2f} -> {a_o:.2f} ms a cycle (mean CPU time); "
                f"plan() / solver (medians): {b_cm / b_sm:.3f}x -> {a_cm / a_sm:.3f}x"
            )
            _print_slowest(rec3["after"]["cpu"], after3)
        fig22 = f"issue 22, one local planner ({default_name}), CPU time"
        v.check(f"{fig22}: plan() / solver (medians)", "<= 1.3", cm / sm, "x", cm / sm <= 1.3)
        v.check(f"{fig22}: plan() p99", "<= 15 ms", cp, "ms", cp <= 15)
        v.check(f"{fig22}: solver median", "<= 5 ms", sm, "ms", sm <= 5)
        v.check(f"{fig22}: solver p99", "<= 10 ms", sp, "ms", sp <= 10)
        if not all(same):  # the QP's changes (hpipm's cap, the warm start's multipliers) may
            print(  # change a plan where hpipm does not converge; everything else is bit for bit
                f"  plans differ in {len(same) - sum(same)} of {len(same)} cycles (by design: "
                f"problem.HPIPM_OPTIONS, local.LAM_WARM_MAX)"
            )
    if single is not None and args.replay > 0 and default.solver == "sqp-hpipm":
        vm = LocalSolver(CaMpcSettings(codegen=False, v_ref_from_target=URBAN))
        rep = replay({"compiled": default_solver, "vm": vm}, problems, args.replay)
        print(
            f"\nreplay of its {len(problems)} problems, best of {args.replay} each, interleaved "
            f"(what a solve costs without the machine's other load; rollout check included):"
        )
        for name, (per, cyc) in rep.items():
            a, b = stats_ms(per), stats_ms(cyc)
            print(
                f"  {name:<9} per solve median {a[0]:.1f} p99 {a[2]:.1f} max {a[3]:.1f} ms; "
                f"per cycle median {b[0]:.1f} p99 {b[2]:.1f} max {b[3]:.1f} ms"
            )
        (pc, cc), (pv, cv) = rep["compiled"], rep["vm"]
        print(
            f"  compiled vs vm: median {np.median(pv) / np.median(pc):.2f}x, per-cycle p99 "
            f"{np.percentile(cv, 99) / np.percentile(cc, 99):.2f}x faster"
            + ("" if default_solver.compiled else " (no C compiler here: both are the VM)")
        )
    if args.no_tmpc:
        v.unreached("T-MPC 4 + 1: cycle p99", "<= 100 ms", "not run (--no-tmpc)")
    else:
        cfg = CaMpcSettings(v_ref_from_target=URBAN)
        t0 = time.perf_counter()
        tms = {"after": TMpcPlanner(cfg, tmpc=TMpcSettings(workers=-1))}
        builds = {"after": time.perf_counter() - t0}
        if args.baseline:
            t0 = time.perf_counter()
            tms["before"] = TMpcPlanner(cfg, tmpc=TMpcSettings(workers=-1), legacy=True)
            builds["before"] = time.perf_counter() - t0
        try:
            if args.baseline:
                rec = paired_loop(tms["after"], tms["before"], scenarios)
                walls_of = {k: np.array(rec[k]["wall"]) for k in tms}
                coll, failed, same = rec["collisions"], rec["failed"], rec["same"]
            else:
                _, w, coll, failed = closed_loop(tms["after"], scenarios)
                walls_of, same = {"after": w}, []
        finally:
            for tm in tms.values():
                tm.close()
        paired = (
            f"; before / after paired (both plan every request, in alternating order; identical "
            f"trajectories in {sum(same)} of {len(same)} cycles)"
            if args.baseline
            else ""
        )
        print(
            f"\nT-MPC 4 + 1, load average {os.getloadavg()[0]:.1f}{paired}; collisions {coll}, "
            f"failed cycles {failed}:"
        )
        tm_out = {}
        for run in [k for k in ("before", "after") if k in tms]:
            tm = tms[run]
            n_proc, walls = len(tm.pool.procs), walls_of[run]
            idle = np.array([idle_cycle(c, args.cores, n_proc) for c in tm.cycle_cpu])
            solve = np.array(tm.stats.solve_times)
            tm_out[run] = (tm, n_proc, builds[run], solve, walls, coll, failed, idle)
        for run, (tm, n_proc, build, solve, walls, _, _, idle) in tm_out.items():
            floor = np.array([cycle_floor(c, args.cores) for c in tm.cycle_cpu])
            _, _, sp99, _ = stats_ms(solve)
            wmed, _, wp99, wmx = stats_ms(walls)
            imed, _, ip99, imx = stats_ms(idle)
            ratio = f", {wp99 / single[3][2]:.1f}x one planner's whole plan() p99" if single else ""
            phase = {
                k: np.median([c[k] for c in tm.cycle_cpu]) * 1e3
                for k in ("prepare", "guidance", "choice")
            }
            mains = np.array([c["prepare"] + c["guidance"] + c["choice"] for c in tm.cycle_cpu])
            jobs = np.array([sum(c["jobs"]) for c in tm.cycle_cpu])
            print(
                f"  {run:<7}{n_proc} worker processes (start {build:.1f} s): planner time "
                f"(whole plan() cycle) median {wmed:.1f} ms, p99 {wp99:.1f} ms, max {wmx:.1f} ms"
                f"{ratio}; the parallel solve's share p99 {sp99:.1f} ms; on {args.cores} idle "
                f"cores (schedule of the CPU times) median {imed:.1f} p99 {ip99:.1f} max "
                f"{imx:.1f} ms; CPU per cycle: this process median {np.median(mains) * 1e3:.1f} "
                f"ms (prepare {phase['prepare']:.1f}, guidance {phase['guidance']:.1f}, choice "
                f"{phase['choice']:.1f}), the 5 solves together median "
                f"{np.median(jobs) * 1e3:.1f} ms; classes executed "
                f"{dict(tm.stats.chosen.most_common(3))}"
            )
            fmed, _, fp99, _ = stats_ms(floor)
            print(
                f"         the floor these CPU times allow on {args.cores} cores (no schedule is "
                f"faster): median {fmed:.1f} p99 {fp99:.1f} ms; the schedule's p99 "
                f"{ip99 / fp99:.2f}x it"
                + (
                    f": the {TMPC_TARGET_MS:g} ms target lies below what these solves allow"
                    if fp99 > TMPC_TARGET_MS
                    else ""
                )
            )
        tm, n_proc, build, solve, walls, coll, failed, idle = tm_out["after"]
        wp99 = stats_ms(walls)[2]
        ip99 = stats_ms(idle)[2]
        v.check("T-MPC 4 + 1: planner time p99", "<= 100 ms", wp99, "ms", wp99 <= 100)
        v.check(
            f"issue 22, T-MPC 4 + 1 ({n_proc} workers): cycle p99 on {args.cores} idle cores "
            "(schedule of the CPU times)",
            f"<= {TMPC_TARGET_MS:g} ms",
            ip99,
            "ms",
            ip99 <= TMPC_TARGET_MS,
        )
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
