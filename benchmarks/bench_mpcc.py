"""EXP8 MPCC solve time in closed loop (issue #7: median <= 10 ms, p99 <= 30 ms, horizon >= 2 s;
issue #22: median <= 5 ms, p99 <= 15 ms, degraded <= 10 % of calls).

Runs `--variants` seeded wet-evasion variants (real SUMO, dynamic plant, in-process MPCC built
once) for each solver candidate, all in the same run: the default real-time iteration
(sqpmethod + hpipm, Gauss-Newton, compiled stage-wise derivatives, damped steps and up to 3
extra iterations while the step violates a row by more than `rti_tolerance`, SQP-with-line-search
fallback); the same RTI as it was before issue #22 (`rti-before-22`: CasADi's own derivatives
in the virtual machine, one full step), always run beside the default so that every run prints
the before and after figures; the two changes one at a time (`rti-vm`: the new steps with the
VM's derivatives; `rti-full-step`: compiled derivatives, the old full step); the default with
the ipopt fallback and with none, 2 SQP steps per cycle, and the ipopt baselines (Gauss-Newton
and exact Hessian, at most `max_iter` iterations). Per candidate it prints the wall time of every
whole `MpccPlanner.plan` call (median, p99, max; the targets are judged on it) and its CPU time
(`time.process_time`, median and p99; the machine is shared, so the load is printed too), the
solver's share (the sum of CasADi's timed pieces, median), solver iterations per call, the
share of calls at the iteration cap, the share of `degraded` calls (the RTI step violated a row
by more than `rti_tolerance`, or a solve failed), fallbacks, collisions and the minimum distance
to the pedestrian, and the ratio of each median to the default's and to ipopt-gn's; then the
cost of one evaluation of the model functions (blended right-hand side, one RK4 stage, its
Jacobian) and of the NLP pieces per solver iteration. `--quick`: 1 variant, the default, the
before-#22 RTI and the ipopt-gn baseline. The default is also timed with its cycle outside the
solver as before #22's overhead work (`rti-cycle-before`, `MpccPlanner(legacy=True)`) in its own
closed loops right after the default's (the plans are compared bit for bit, so the requests are
the same; `--no-legacy-cycle`: not run; the default's own loop has no second planner in it),
with the time outside the solver (plan - solver wall) and what the slowest 5 % of the default's
calls have in common (iterations, fallbacks, replanning, solver / outside split). `--replay N`:
the default's recorded requests planned N times more by both cycles, alternating, the fastest
CPU time of each call kept (plan() and its solver's t_proc pieces): the before / after of the
cycle's overhead without the machine's other load. The default with the real-time
iteration's QPs at hpipm's "speed" preset, as before issue #22's change of that preset
(`rti-qp-speed`), always runs right after the default: the before and after of
`MpccSolver.rti_hpipm_mode`.
Usage:

    python benchmarks/bench_mpcc.py [--variants 5] [--seed 2026] [--only NAME ...] [--replay 3] [--no-legacy-cycle] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
from verdict import Verdicts, add_arguments

from cosim.batch.apply import variant_scenarios
from cosim.links import InProcessLink
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import load_scenario
from planners.mpcc import MpccPlanner
from planners.mpcc_settings import MpccSettings, MpccSolver

FIELDS = ("t", "x", "y", "heading", "speed", "accel", "curvature", "status")


def same_plan(a, b) -> bool:
    """Two trajectories equal bit for bit (solve_time aside)."""
    return all(
        np.array_equal(getattr(a, f), getattr(b, f))
        if isinstance(getattr(a, f), np.ndarray)
        else getattr(a, f) == getattr(b, f)
        for f in FIELDS
    ) and all(np.array_equal(a.controls[k], b.controls.get(k)) for k in a.controls)


class TimedPlanner:
    """Wraps a planner and records the wall time, iterations, fallbacks and solver time of
    every call, and its requests and trajectories."""

    def __init__(self, inner: MpccPlanner) -> None:
        self.inner = inner
        self.times: list[float] = []
        self.cpu: list[float] = []
        self.iters: list[int] = []
        self.solver: list[float] = []
        self.qp: list[float] = []
        self.fallback: list[int] = []
        self.replan: list[bool] = []
        self.t_nlp: dict[str, float] = {}
        self.trajectories: list = []
        self.requests: list = []
        """Every request in order, None where the planner was reset (for `replay`)."""

    def plan(self, req):
        self.requests.append(req)
        fb0 = self.inner.stats["fallbacks"]
        t0, c0 = time.perf_counter(), time.process_time()
        traj = self.inner.plan(req)
        self.times.append(time.perf_counter() - t0)
        self.cpu.append(time.process_time() - c0)
        self.trajectories.append(traj)
        self.fallback.append(self.inner.stats["fallbacks"] - fb0)
        self.replan.append(self.inner.mode == "replan")
        st = self.inner.solver_stats()
        self.iters.append(int(st.get("iter_count", 0)))
        pieces = sum(v for k, v in st.items() if k.startswith("t_wall_"))
        self.solver.append(float(st.get("t_wall_total", pieces)))
        self.qp.append(float(st.get("t_wall_QP", 0.0)))
        for k, v in st.items():
            if k.startswith("t_wall_nlp"):
                self.t_nlp[k] = self.t_nlp.get(k, 0.0) + v
        return traj

    def reset(self):
        self.requests.append(None)
        self.inner.reset()


QP_BEFORE = "rti-qp-speed"
"""The default with the real-time iteration's QPs at hpipm's "speed" preset, as before issue
#22's change of that preset (`MpccSolver.rti_hpipm_mode`)."""

BEFORE_22 = MpccSolver(
    codegen=False,
    rti_line_search=0,
    rti_extra_iterations=0,
    qp_iter_max=30,
    hpipm_mode="speed",
    rti_hpipm_mode="speed",
)
"""The default solver as it was before issue #22: CasADi's own derivatives in the virtual
machine, one full Gauss-Newton step per cycle, hpipm's "speed" preset with at most 30
iterations per QP."""
CANDIDATES = {
    "sqp-hpipm-rti": MpccSolver(),
    "rti-before-22": BEFORE_22,
    QP_BEFORE: MpccSolver(rti_hpipm_mode="speed"),
    "rti-vm": MpccSolver(codegen=False),
    "rti-full-step": MpccSolver(rti_line_search=0, rti_extra_iterations=0),
    "rti-nofallback": MpccSolver(fallback="none"),
    "rti-ipopt-fallback": MpccSolver(fallback="ipopt"),
    "sqp-hpipm-2it": MpccSolver(sqp_iterations=2),
    "ipopt-gn": MpccSolver(plugin="ipopt"),
    "ipopt-exact": MpccSolver(plugin="ipopt", hessian="exact"),
}
"""name -> solver settings; the first is the default (`MpccSolver()`)."""
DEFAULT = next(iter(CANDIDATES))
assert CANDIDATES[DEFAULT] == MpccSolver()
BEFORE = "rti-before-22"


LEGACY = "rti-cycle-before"
"""The default's row with the cycle's work outside the solver as before issue #22's overhead
commit (`MpccPlanner(legacy=True)`: lane-follow's and the MPCC's numpy-scalar loops, every
projection from scratch, CasADi's dict call), timed on the default's own requests."""


def closed_loop(name: str, scenarios, legacy: bool = False) -> dict:
    planner = TimedPlanner(MpccPlanner(MpccSettings(), CANDIDATES[name], legacy=legacy))
    collisions, min_vru = 0, float("inf")
    for scen in scenarios:
        planner.reset()
        res = CoSimulation(scen, link_factory=lambda spec: InProcessLink(planner)).run()
        m = run_metrics(res)["egos"]["EGO"]
        collisions += m["collisions"]
        min_vru = min(min_vru, m["min_dist_vru"])
    t = np.array(planner.times) * 1e3
    cpu = np.array(planner.cpu) * 1e3
    it = np.array(planner.iters)
    s = planner.inner.settings
    per_iter = {k[7:]: planner.t_nlp[k] * 1e3 / max(it.sum(), 1) for k in sorted(planner.t_nlp)}
    st = planner.inner.stats
    sol = planner.inner.solver_settings
    if sol.plugin == "ipopt":
        cap = s.max_iter
    elif sol.sqp_iterations is None:
        cap = s.max_iter
    else:
        cap = sol.sqp_iterations + sol.rti_extra_iterations
    solver = np.array(planner.solver) * 1e3
    row = {
        "name": name,
        "requests": planner.requests,
        "trajectories": planner.trajectories,
        "outside_median": float(np.median(t - solver)),
        "outside_p99": float(np.percentile(t - solver, 99)),
        "slow": slow_calls(planner, t, solver),
        "calls": t.size,
        "fallbacks": st["fallbacks"],
        "failures": st["failures"],
        "degraded": st["failures"] / max(t.size, 1),
        "median": float(np.median(t)),
        "cpu_median": float(np.median(cpu)),
        "cpu_p99": float(np.percentile(cpu, 99)),
        "solver_median": float(np.nanmedian(np.array(planner.solver) * 1e3)),
        "p99": float(np.percentile(t, 99)),
        "max": float(t.max()),
        "iters": float(it.mean()),
        "capped": float(np.mean(it >= cap)),
        "collisions": collisions,
        "min_vru": min_vru,
        "per_iter": per_iter,
        "N": s.steps,
        "dt": s.dt,
    }
    return row


def replay(requests, repeats: int) -> dict:
    """The default's recorded requests planned again `repeats` times, in order, by a new
    default planner and a `legacy=True` one, the two alternating call by call; per call the
    smallest CPU time (`time.process_time`) of the whole plan() and of its solver (CasADi's
    t_proc_* pieces) over the repeats: what a cycle costs without the machine's other load.
    name -> (plan, solver) arrays [ms]."""
    sol = CANDIDATES[DEFAULT]
    planners = {
        DEFAULT: MpccPlanner(MpccSettings(), sol),
        LEGACY: MpccPlanner(MpccSettings(), sol, legacy=True),
    }
    n = sum(r is not None for r in requests)
    best = {k: (np.full(n, np.inf), np.full(n, np.inf)) for k in planners}
    for _ in range(repeats):
        i = 0
        for req in requests:
            if req is None:
                for p in planners.values():
                    p.reset()
                continue
            order = list(planners.items())
            if i % 2:
                order.reverse()
            for name, p in order:
                c0 = time.process_time()
                p.plan(req)
                c = time.process_time() - c0
                st = p.solver_stats()
                s = sum(v for k, v in st.items() if k.startswith("t_proc_"))
                best[name][0][i] = min(best[name][0][i], c)
                best[name][1][i] = min(best[name][1][i], s)
            i += 1
    return {k: (a * 1e3, s * 1e3) for k, (a, s) in best.items()}


def slow_calls(planner: TimedPlanner, t: np.ndarray, solver: np.ndarray) -> dict:
    """What the calls above the 95th percentile of wall time have in common: their solver
    iterations, fallbacks, replanning share and their solver / outside split, beside all
    calls'; and the median wall time by iteration count."""
    it, fb = np.array(planner.iters), np.array(planner.fallback)
    rp, qp = np.array(planner.replan), np.array(planner.qp) * 1e3
    slow = t >= np.percentile(t, 95)

    def pick(m):
        return {
            "calls": int(m.sum()),
            "iters": float(it[m].mean()),
            "fallbacks": int(fb[m].sum()),
            "replan": float(rp[m].mean()),
            "wall": float(np.median(t[m])),
            "solver": float(np.median(solver[m])),
            "qp": float(np.median(qp[m])),
            "outside": float(np.median(t[m] - solver[m])),
        }

    by_iter = {int(k): (int((it == k).sum()), float(np.median(t[it == k]))) for k in np.unique(it)}
    fbm = fb > 0
    return {
        "slow": pick(slow),
        "all": pick(np.ones_like(slow)),
        "by_iter": by_iter,
        "fallback_wall": float(np.median(t[fbm])) if fbm.any() else float("nan"),
    }


def model_costs(planner: MpccPlanner, calls: int = 5000) -> dict:
    m, s = planner.model, planner.settings
    x = np.array([0.0, 0.0, 0.1, 14.0, 0.2, 0.1, 0.0, 0.03, -2000.0])
    u = np.array([0.1, 500.0])
    F = m.step(s.substeps)
    xs, us = ca.SX.sym("x", 9), ca.SX.sym("u", 2)
    jac = ca.Function(
        "stage_jacobian", [xs, us], [ca.jacobian(F(xs, us, 0.5, s.dt), ca.vertcat(xs, us))]
    )
    out = {}
    for name, fn, args in (
        ("f (blend, eq. 5.5)", m.f, (x, u, 0.5)),
        (f"RK4 stage ({s.substeps} sub-steps)", F, (x, u, 0.5, s.dt)),
        ("RK4 stage Jacobian", jac, (x, u)),
    ):
        fn(*args)
        t0 = time.perf_counter()
        for _ in range(calls):
            fn(*args)
        out[name] = (time.perf_counter() - t0) / calls * 1e6
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--variants", type=int, default=5, help="seeded wet-evasion variants")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--only", nargs="+", choices=list(CANDIDATES), help="candidates to run")
    ap.add_argument(
        "--replay",
        type=int,
        default=3,
        help="plan the default's recorded requests N times more with the new and the legacy "
        "cycle, fastest CPU time per call kept (0: skip)",
    )
    ap.add_argument(
        "--no-legacy-cycle",
        dest="legacy_cycle",
        action="store_false",
        help=f"do not time the default's cycle as before #22's overhead work ({LEGACY}) "
        "beside it on the same requests",
    )
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.variants, args.only, args.replay = 1, [DEFAULT, BEFORE, "ipopt-gn"], 1
    v = Verdicts("bench_mpcc", planner_time=True)
    base = load_scenario("wet-evasion")
    with tempfile.TemporaryDirectory() as tmp:  # wet-evasion's [spaces.step-out]
        got = variant_scenarios(base, base.space("step-out"), args.variants, args.seed, Path(tmp))
    scenarios = [scen for _, scen in got]
    names = args.only or list(CANDIDATES)
    for must in (BEFORE, DEFAULT):  # every run prints the figures before and after #22
        if must not in names:
            print(f"{must} is not in --only: added first")
            names = [must, *names]
    if QP_BEFORE not in names:  # ... and of the RTI's QP preset, right after the default
        print(f"{QP_BEFORE} is not in --only: added after {DEFAULT}")
        names.insert(names.index(DEFAULT) + 1, QP_BEFORE)
    load = os.getloadavg()
    rows = []
    for n in names:
        row = closed_loop(n, scenarios)
        rows.append(row)
        if n == DEFAULT:
            requests = row["requests"]
            if args.legacy_cycle:  # its own closed loop, right after the default's
                rl = dict(closed_loop(n, scenarios, legacy=True), name=LEGACY)
                a, b = row["trajectories"], rl["trajectories"]
                rl["mismatches"] = abs(len(a) - len(b)) + sum(
                    not same_plan(x, y) for x, y in zip(a, b)
                )
                rows.append(rl)
        for r in rows:
            r.pop("requests", None)
            r.pop("trajectories", None)
    replayed = replay(requests, args.replay) if args.replay > 0 else None
    load_after = os.getloadavg()
    r0 = rows[0]
    print(
        f"EXP8 MPCC, closed loop over {args.variants} wet-evasion variants: N = {r0['N']}, "
        f"dt = {r0['dt']} s, horizon {r0['N'] * r0['dt']:.1f} s, warm-started; load average "
        f"{load[0]:.2f} before, {load_after[0]:.2f} after"
    )
    print(
        f"{'solver':>18} {'calls':>6} {'median ms':>10} {'p99 ms':>8} {'max ms':>8} "
        f"{'cpu med':>8} {'cpu p99':>8} {'solver med':>10} {'iter/call':>9} {'capped':>7} "
        f"{'degraded':>8} {'fallbacks':>9} {'collisions':>10} {'min VRU m':>9}"
    )
    for r in rows:
        print(
            f"{r['name']:>18} {r['calls']:>6} {r['median']:>10.1f} {r['p99']:>8.1f} "
            f"{r['max']:>8.1f} {r['cpu_median']:>8.1f} {r['cpu_p99']:>8.1f} "
            f"{r['solver_median']:>10.1f} {r['iters']:>9.2f} {r['capped']:>7.0%} "
            f"{r['degraded']:>8.0%} {r['fallbacks']:>9} {r['collisions']:>10} {r['min_vru']:>9.2f}"
        )
    r0 = next(r for r in rows if r["name"] == DEFAULT)
    rb = next(r for r in rows if r["name"] == BEFORE)
    print(
        f"before -> after #22 ({BEFORE} -> {DEFAULT}): median {rb['median']:.1f} -> "
        f"{r0['median']:.1f} ms, p99 {rb['p99']:.1f} -> {r0['p99']:.1f} ms, CPU median "
        f"{rb['cpu_median']:.1f} -> {r0['cpu_median']:.1f} ms (x{rb['cpu_median'] / r0['cpu_median']:.2f}), "
        f"degraded {rb['degraded']:.0%} -> {r0['degraded']:.0%}, fallbacks "
        f"{rb['fallbacks']} -> {r0['fallbacks']} of {r0['calls']} calls"
    )
    rq = next(r for r in rows if r["name"] == QP_BEFORE)
    print(
        f"before -> after the RTI's QP preset ({QP_BEFORE} -> {DEFAULT}): median "
        f"{rq['median']:.2f} -> {r0['median']:.2f} ms, p99 {rq['p99']:.2f} -> {r0['p99']:.2f} ms, "
        f"solver median {rq['solver_median']:.2f} -> {r0['solver_median']:.2f} ms, degraded "
        f"{rq['degraded']:.1%} -> {r0['degraded']:.1%}, fallbacks {rq['fallbacks']} -> "
        f"{r0['fallbacks']}, collisions {rq['collisions']} -> {r0['collisions']}, closest VRU "
        f"{rq['min_vru']:.2f} -> {r0['min_vru']:.2f} m"
    )
    rl = next((r for r in rows if r["name"] == LEGACY), None)
    if rl is not None:
        print(
            f"before -> after #22's cycle overhead ({LEGACY} -> {DEFAULT}, the same closed "
            f"loops one after the other, plans bit for bit the same in "
            f"{r0['calls'] - rl['mismatches']} of {r0['calls']} calls): median {rl['median']:.1f} -> {r0['median']:.1f} ms, p99 {rl['p99']:.1f} "
            f"-> {r0['p99']:.1f} ms, CPU median {rl['cpu_median']:.1f} -> "
            f"{r0['cpu_median']:.1f} ms (x{rl['cpu_median'] / r0['cpu_median']:.2f}), outside "
            f"the solver (plan - solver wall) median {rl['outside_median']:.2f} -> "
            f"{r0['outside_median']:.2f} ms, p99 {rl['outside_p99']:.2f} -> "
            f"{r0['outside_p99']:.2f} ms"
        )
    for r in rows:
        print(
            f"{r['name']}: solver median {r['solver_median']:.2f} ms, outside the solver median "
            f"{r['outside_median']:.2f} ms, p99 {r['outside_p99']:.2f} ms"
        )
    if replayed is not None:
        print(
            f"replay of the default's {replayed[DEFAULT][0].size} requests, {args.replay}x each "
            f"in order, {DEFAULT} and {LEGACY} alternating, fastest CPU time per call kept "
            f"(load average {os.getloadavg()[0]:.2f}):"
        )
        for name, (a, s) in replayed.items():
            print(
                f"  {name:>18}: plan() CPU median {np.median(a):.2f} p99 "
                f"{np.percentile(a, 99):.2f} ms; solver (t_proc) median {np.median(s):.2f} p99 "
                f"{np.percentile(s, 99):.2f} ms; outside the solver median "
                f"{np.median(a - s):.2f} p99 {np.percentile(a - s, 99):.2f} ms"
            )
        (a1, s1), (a0, s0) = replayed[DEFAULT], replayed[LEGACY]
        print(
            f"  {LEGACY} / {DEFAULT}: plan() CPU median x{np.median(a0) / np.median(a1):.2f}, "
            f"outside the solver median x{np.median(a0 - s0) / np.median(a1 - s1):.2f}"
        )
    sc = r0["slow"]
    for part in ("all", "slow"):
        g = sc[part]
        print(
            f"{DEFAULT} {'slowest 5 %' if part == 'slow' else 'all calls'} ({g['calls']}): "
            f"iterations {g['iters']:.2f}/call, fallbacks {g['fallbacks']}, replanning "
            f"{g['replan']:.0%}; median wall {g['wall']:.1f} ms = solver {g['solver']:.1f} "
            f"(QP {g['qp']:.1f}) + outside {g['outside']:.1f}"
        )
    print(
        f"{DEFAULT} median wall by iterations per call: "
        + ", ".join(f"{k} it: {n} calls, {m:.1f} ms" for k, (n, m) in sc["by_iter"].items())
        + f"; calls with a fallback: {sc['fallback_wall']:.1f} ms"
    )
    for r in rows:
        print(f"CPU median {r['name']} / {DEFAULT}: {r['cpu_median'] / r0['cpu_median']:.2f}")
    base_row = next((r for r in rows if r["name"] == "ipopt-gn"), None)
    if base_row is not None:
        for r in rows:
            print(f"median {r['name']} / ipopt-gn: {r['median'] / base_row['median']:.2f}")
    print(
        f"target (planner time median <= 10 ms, p99 <= 30 ms) with {r0['name']}:",
        "met" if r0["median"] <= 10 and r0["p99"] <= 30 else "missed",
    )
    fig = f"EXP8 MPCC ({DEFAULT}): planner time"
    v.check(f"{fig} median", "<= 10 ms", r0["median"], "ms", r0["median"] <= 10)
    v.check(f"{fig} p99", "<= 30 ms", r0["p99"], "ms", r0["p99"] <= 30)
    v.check(f"{fig} median (#22)", "<= 5 ms", r0["median"], "ms", r0["median"] <= 5)
    v.check(f"{fig} p99 (#22)", "<= 15 ms", r0["p99"], "ms", r0["p99"] <= 15)
    deg = 100.0 * r0["degraded"]
    v.check(f"EXP8 MPCC ({DEFAULT}): degraded calls (#22)", "<= 10 %", deg, "%", deg <= 10.0)
    hz = r0["N"] * r0["dt"]
    v.check("EXP8 MPCC horizon", ">= 2 s", hz, "s", hz >= 2.0)
    for r in rows:
        print(
            f"NLP function time per solver iteration [ms], {r['name']}: "
            + ", ".join(f"{k} {v:.2f}" for k, v in r["per_iter"].items())
        )
    print("model evaluation per call (CasADi, float arguments):")
    for k, us in model_costs(MpccPlanner()).items():
        print(f"  {k:28s} {us:8.1f} us")
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
