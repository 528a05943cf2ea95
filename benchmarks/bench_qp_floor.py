"""EXP1's QP floor (issue #22): how much of a CA-MPC solve is hpipm's QP, measured alone on the
QPs of real cycles, and what that implies for the targets without changing the problem.

1. The default CA-MPC planner (`CaMpcSettings()`, sqp-hpipm, compiled stage-wise derivatives,
   urban-vru's target speed) drives `--variants` urban-vru zebra variants in closed loop (real
   SUMO, in-process); every problem its local planner solves is recorded (bench_ca_mpc's
   `_Recorder`).
2. Each recorded problem is solved again `--repeats` times by the same `LocalSolver`, with its
   nlpsol behind a timing proxy: per call the nlpsol's CPU and wall time, and CasADi's own
   per-function timings (`stats()`: t_proc_QP, the hpipm QPs of all its SQP iterations,
   n_call_QP of them; t_proc_nlp_jac_fg, t_proc_nlp_hess_l, t_proc_nlp_fg, t_proc_linesearch).
   The fastest repeat of each figure is kept (what a solve costs without the machine's other
   load). A cycle is its solve, plus the retry from the yielding guess when the warm-started
   solve failed (as bench_ca_mpc's replay counts it).
3. Printed: per cycle the nlpsol's CPU time, the QPs' (t_proc_QP) and the rest (derivatives,
   line search, the SQP's own work), median and p99, the QP's share of the solve, the time per
   QP; the verdicts "CA-MPC solver median <= 5 ms, p99 <= 10 ms" on the nlpsol and whether the
   QPs alone already exceed them (then no speed-up outside hpipm can reach them without
   changing the problem); and the lower bound on T-MPC's cycle wall time that `--planners`
   solves on `--cores` cores imply: each cycle needs at least max(sum / cores, largest) of its
   solves' CPU time (processes sharing the cores evenly; a pool of `--cores` workers without
   preemption needs at least as long), everything else in the cycle (prepare, guidance, the
   choice, the transport) taken as free. The planners' solves of one cycle are taken as
   the recorded cycle's, all alike (the 4 guided planners solve the same problem with other
   homotopy rows: the same sizes) and, for comparison, as independent draws from the recorded
   cycles (seeded). For the solves and for the QPs alone, against the target
   "T-MPC cycle p99 <= 30 ms".

Before / after issue 22's QP work (by default; `--no-baseline` skips it): the planner before
(`CaMpcPlanner(legacy=True)` built under `problem.QP_LEGACY`: hpipm's iteration cap 30, the
multipliers warm-started whatever their size, the nlpsol called with a dict) drives its own
closed loop, recorded and replayed by its own solver, and both solvers replay the after loop's
problems (the same problems).

The wheel's BLASFEO against one built for this CPU (`--blasfeo PREFIX`, opt-in): the casadi
wheel's BLASFEO is the GENERIC target (portable C kernels); `scripts/build_blasfeo.sh PREFIX`
builds the same BLASFEO commit for this CPU (AVX2 + FMA kernels), ABI-compatible with the
wheel's hpipm plugin. The after loop's problems are then replayed by the after solver in child
processes, alternately with the wheel's library and with LD_LIBRARY_PATH=PREFIX/lib (which the
plugin's RUNPATH $ORIGIN does not override), `--ab-rounds` rounds in alternating order, each
child `--repeats` solves a problem, the fastest of all kept. Printed per library: the loaded
libblasfeo / libhpipm (read from the child's /proc/self/maps, checked), the solve and QP figures
as above, the ratios, and whether the solutions are bit for bit the same (FMA rounds once where
the generic kernels round twice: close, not identical, is the expected outcome).

`--quick`: 1 variant x 4 s, 1 repeat. Usage:

    python benchmarks/bench_qp_floor.py [--variants 3] [--drive-time 6] [--repeats 3] [--cores 2] [--planners 5] [--no-baseline] [--blasfeo PREFIX] [--ab-rounds 2] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_ca_mpc import URBAN, _Recorder, closed_loop
from verdict import Verdicts, add_arguments

from cosim.features.vru.variants import zebra_variants
from planners.ca_mpc import problem
from planners.ca_mpc.planner import CaMpcPlanner
from planners.ca_mpc.problem import LocalSolver
from planners.ca_mpc.settings import CaMpcSettings

PIECES = ("QP", "nlp_jac_fg", "nlp_hess_l", "nlp_fg", "linesearch")
"""sqpmethod's timed functions (t_proc_<name> in its stats)."""


class _TimedNlp:
    """Stands in for `LocalSolver._call` (one nlpsol evaluation, the buffered or the dict one):
    times every call (CPU, wall) and keeps CasADi's stats of it."""

    def __init__(self, fn) -> None:
        self.fn, self.calls = fn, []

    def __call__(self, args):
        t0, c0 = time.perf_counter(), time.process_time()
        out, st = self.fn(args)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        rec = {"cpu": cpu, "wall": wall, "n_QP": int(st.get("n_call_QP", 0))}
        rec |= {p: float(st.get(f"t_proc_{p}", np.nan)) for p in PIECES}
        self.calls.append(rec)
        return out, st


def replay(solver, problems, repeats: int, results: list | None = None) -> list[dict]:
    """Every recorded problem solved `repeats` times by `solver` (a `LocalSolver`); per problem
    the smallest of each figure over the repeats, and whether it was a retry. With `results`
    (a list): per problem the last repeat's (w, lam_g, status) appended to it."""
    timed = _TimedNlp(solver._call)
    solver._call = timed
    out = []
    try:
        for args, _, retry in problems:
            runs = []
            for _ in range(repeats):
                n = len(timed.calls)
                res = solver.solve(*args)
                assert len(timed.calls) == n + 1, "one nlpsol call per LocalSolver.solve"
                runs.append(timed.calls[-1])
            if results is not None:
                results.append((np.asarray(res.w).copy(), np.asarray(res.lam_g).copy(), res.status))
            best = {k: min(r[k] for r in runs) for k in runs[0]}
            best["retry"] = retry
            out.append(best)
    finally:
        del solver._call  # the method again
    return out


def cycles(per_solve: list[dict], problems) -> dict[str, np.ndarray]:
    """Per cycle (a failed warm-started solve and its retry together) [ms]: the nlpsol's CPU,
    the QPs', the rest, and the QP count."""
    keys = ("cpu", "QP", "n_QP")
    rows, i = [], 0
    while i < len(per_solve):
        retry = not problems[i][1] and i + 1 < len(per_solve) and problems[i + 1][2]
        take = per_solve[i : i + (2 if retry else 1)]
        rows.append([sum(r[k] for r in take) for k in keys])
        i += len(take)
    a = np.array(rows, dtype=float)
    return {
        "cpu": a[:, 0] * 1e3,
        "QP": a[:, 1] * 1e3,
        "rest": (a[:, 0] - a[:, 1]) * 1e3,
        "n_QP": a[:, 2],
    }


def measured(name: str, cfg: CaMpcSettings, scenarios, repeats: int) -> tuple:
    """The closed loop of the planner `name` ("after": the current code; "before": the code
    before issue 22's QP work, `CaMpcPlanner(legacy=True)` with `problem.QP_LEGACY`: hpipm's
    old options, the multipliers always warm-started, the dict call), its problems recorded and
    replayed by its own solver: (solve times, plan() walls, collisions, failed cycles, problems,
    per solve, per cycle, replay CPU [s], the solver)."""
    legacy = name == "before"
    problem.QP_LEGACY = legacy
    try:
        planner = CaMpcPlanner(cfg, legacy=legacy)
    finally:
        problem.QP_LEGACY = False
    recorder = planner.local.solver = _Recorder(planner.solver)
    solve, walls, coll, failed = closed_loop(planner, scenarios)
    problems = recorder.problems
    c0 = time.process_time()
    per = replay(recorder.inner, problems, repeats)
    c_replay = time.process_time() - c0
    return (
        solve,
        walls,
        coll,
        failed,
        problems,
        per,
        cycles(per, problems),
        c_replay,
        recorder.inner,
    )


def _summary(cyc: dict, per: list) -> str:
    (cm, cp), (qm, qp) = med_p99(cyc["cpu"]), med_p99(cyc["QP"])
    per_qp = np.array([r["QP"] / r["n_QP"] for r in per if r["n_QP"] > 0]) * 1e3
    rest = np.median([r["cpu"] - sum(r[p] for p in PIECES) for r in per]) * 1e3
    return (
        f"solve median {cm:.2f} p99 {cp:.2f} ms; QPs median {qm:.2f} p99 {qp:.2f} ms "
        f"({cyc['n_QP'].mean():.2f} QPs a cycle, one QP median {np.median(per_qp):.2f} p99 "
        f"{np.percentile(per_qp, 99):.2f} ms); the call outside CasADi's timed pieces median "
        f"{rest:.2f} ms"
    )


def _before_after(runs: dict, repeats: int) -> None:
    """Before / after issue 22's QP work: each planner's own closed loop replayed by its own
    solver, and the after loop's problems replayed by both solvers (the same problems)."""
    print("before / after issue 22's QP work (CPU time, fastest of the repeats):")
    for name in ("before", "after"):
        _, _, coll, failed, problems, per, cyc, _, _ = runs[name]
        print(
            f"  {name:<6} own closed loop ({len(problems)} problems, collisions {coll}, failed "
            f"cycles {failed}): {_summary(cyc, per)}"
        )
    problems = runs["after"][4]
    for name in ("before", "after"):
        solver = runs[name][8]
        per = replay(solver, problems, repeats)
        print(
            f"  {name:<6} solver on the after loop's problems: {_summary(cycles(per, problems), per)}"
        )


LIBS = ("libblasfeo", "libhpipm")
"""The shared libraries of casadi's hpipm plugin that `--blasfeo` swaps (libhpipm only when
PREFIX/lib has one)."""


class LibraryError(RuntimeError):
    """The `--blasfeo` comparison cannot be made (no library, or a child loaded another one)."""


def mapped(names=LIBS) -> dict[str, list[str]]:
    """The files (resolved) of this process's loaded shared libraries whose names start with one
    of `names` + ".", from /proc/self/maps."""
    found: dict[str, set] = {n: set() for n in names}
    with open("/proc/self/maps") as f:
        for line in f:
            parts = line.split()
            if len(parts) < 6:
                continue
            base = os.path.basename(parts[5])
            for n in names:
                if base.startswith(n + "."):
                    found[n].add(os.path.realpath(parts[5]))
    return {n: sorted(v) for n, v in found.items()}


def _child(job_file: str, out_file: str) -> None:
    """A child of `compare_libraries`: the job's problems replayed by a new after solver (the
    libraries this process loaded, whatever LD_LIBRARY_PATH chose); its figures, solutions and
    loaded libraries pickled to `out_file`."""
    with open(job_file, "rb") as f:
        job = pickle.load(f)
    load0 = os.getloadavg()[0]
    solver = LocalSolver(job["cfg"])
    results: list = []
    c0 = time.process_time()
    per = replay(solver, job["problems"], job["repeats"], results)
    cpu = time.process_time() - c0
    out = {"per": per, "results": results, "maps": mapped(), "cpu": cpu}
    out["load"] = (load0, os.getloadavg()[0])
    with open(out_file, "wb") as f:
        pickle.dump(out, f)


def library_env(prefix: str | None) -> dict[str, str]:
    """The environment of a child: the parent's, with PREFIX/lib first on LD_LIBRARY_PATH (a
    built BLASFEO) or, for None, with no LD_LIBRARY_PATH entry holding a libblasfeo (the
    wheel's own, found through the plugin's RUNPATH)."""
    env = dict(os.environ)
    old = [d for d in env.get("LD_LIBRARY_PATH", "").split(":") if d]
    if prefix is None:
        keep = [d for d in old if not any(Path(d).glob("libblasfeo.so*"))]
    else:
        keep = [str(Path(prefix, "lib").resolve())] + old
    if keep:
        env["LD_LIBRARY_PATH"] = ":".join(keep)
    else:
        env.pop("LD_LIBRARY_PATH", None)
    return env


def compare_libraries(cfg, problems, prefix: str, repeats: int, rounds: int) -> dict:
    """The `problems` replayed by a new after solver in child processes, with the wheel's
    BLASFEO ("wheel") and with PREFIX/lib's ("built"), `rounds` rounds in alternating order;
    per library the per-solve figures (the fastest over the rounds), the solutions of its first
    round, every round's loaded libraries, loads and CPU; whether each library's rounds gave the
    same solutions. Raises `LibraryError` when PREFIX has no libblasfeo.so.0 or a child did not
    load the intended one."""
    lib = Path(prefix, "lib").resolve()
    if not (lib / "libblasfeo.so.0").exists():
        raise LibraryError(f"{lib / 'libblasfeo.so.0'} not found (scripts/build_blasfeo.sh)")
    swapped = [n for n in LIBS if any(lib.glob(n + ".so*"))]
    names = {"wheel": None, "built": prefix}
    runs: dict[str, list] = {n: [] for n in names}
    here = str(Path(__file__).resolve().parent)
    code = f"import sys; sys.path.insert(0, {here!r}); import bench_qp_floor as b; b._child(*sys.argv[1:3])"
    with tempfile.TemporaryDirectory(prefix="bench_qp_floor_") as tmp:
        job = Path(tmp, "job.pkl")
        with open(job, "wb") as f:
            pickle.dump({"cfg": cfg, "problems": problems, "repeats": repeats}, f)
        for r in range(rounds):
            for name in names if r % 2 == 0 else reversed(list(names)):
                out = Path(tmp, f"{name}{r}.pkl")
                subprocess.run(
                    [sys.executable, "-c", code, str(job), str(out)],
                    env=library_env(names[name]),
                    check=True,
                )
                with open(out, "rb") as f:
                    got = pickle.load(f)
                for n in LIBS:
                    files = got["maps"][n]
                    want_built = name == "built" and n in swapped
                    ok = len(files) == 1 and (Path(files[0]).parent == lib) == want_built
                    if n == "libblasfeo" and not ok or n in swapped and not ok:
                        raise LibraryError(f"the {name} child loaded {n} {files}")
                runs[name].append(got)
    out = {}
    for name, rs in runs.items():
        per = [
            {
                k: (min(r["per"][i][k] for r in rs) if k != "retry" else rs[0]["per"][i][k])
                for k in rs[0]["per"][i]
            }
            for i in range(len(problems))
        ]
        same_rounds = all(
            _identical(rs[0]["results"][i], r["results"][i])
            for r in rs[1:]
            for i in range(len(problems))
        )
        out[name] = {
            "per": per,
            "results": rs[0]["results"],
            "maps": [r["maps"] for r in rs],
            "loads": [r["load"] for r in rs],
            "cpu": [r["cpu"] for r in rs],
            "same_rounds": same_rounds,
        }
    return out


def _identical(a, b) -> bool:
    """Two replay results (w, lam_g, status) bit for bit equal."""
    return a[2] == b[2] and all(x.tobytes() == y.tobytes() for x, y in zip(a[:2], b[:2]))


def closeness(a: list, b: list) -> dict:
    """Two libraries' replay results of the same problems: how many bit for bit identical, the
    largest |dw| (median over the problems and the largest), how many statuses differ."""
    same = sum(_identical(x, y) for x, y in zip(a, b))
    dw = np.array(
        [np.max(np.abs(x[0] - y[0])) if x[0].shape == y[0].shape else np.inf for x, y in zip(a, b)]
    )
    dl = np.array(
        [np.max(np.abs(x[1] - y[1])) if x[1].shape == y[1].shape else np.inf for x, y in zip(a, b)]
    )
    return {
        "identical": same,
        "n": len(a),
        "dw_median": float(np.median(dw)),
        "dw_p90": float(np.percentile(dw, 90)),
        "dw_max": float(np.max(dw)),
        "dlam_max": float(np.max(dl)),
        "status_differs": sum(x[2] != y[2] for x, y in zip(a, b)),
    }


def _libraries(cfg, problems, args, v) -> None:
    """`--blasfeo`: the wheel's BLASFEO against the built one, on the after loop's problems."""
    info = Path(args.blasfeo, "BUILD_INFO")
    built = (
        ", ".join(ln for ln in info.read_text().split() if ln.startswith(("blasfeo_t", "hpipm_c")))
        if info.exists()
        else "no BUILD_INFO"
    )
    load0 = os.getloadavg()
    res = compare_libraries(cfg, problems, args.blasfeo, args.repeats, args.ab_rounds)
    load1 = os.getloadavg()
    print(
        f"\nBLASFEO, the wheel's against {args.blasfeo} ({built}): the after loop's "
        f"{len(problems)} problems replayed by the after solver in child processes, "
        f"{args.ab_rounds} rounds in alternating order, {args.repeats} solves a problem in each, "
        f"the fastest kept (CPU time); load average {load0[0]:.2f} before, {load1[0]:.2f} after"
    )
    figs = {}
    for name in ("wheel", "built"):
        r = res[name]
        cyc = cycles(r["per"], problems)
        figs[name] = (cyc, r["per"])
        libs = "; ".join(f"{n} {', '.join(f)}" for n, f in r["maps"][0].items())
        print(f"  {name:<5} ({libs})")
        print(
            f"        {_summary(cyc, r['per'])}; CPU per round "
            + ", ".join(f"{c:.1f}" for c in r["cpu"])
            + " s; its rounds gave "
            + ("the same solutions" if r["same_rounds"] else "DIFFERENT solutions")
        )
    cw, cb = figs["wheel"][0], figs["built"][0]

    def ratio(key, q):
        return np.percentile(cb[key], q) / np.percentile(cw[key], q)

    per_qp = {
        n: np.median([r["QP"] / r["n_QP"] for r in p if r["n_QP"] > 0])
        for n, (_, p) in figs.items()
    }
    print(
        f"  built / wheel: solve median {ratio('cpu', 50):.2f}x p99 {ratio('cpu', 99):.2f}x; "
        f"QPs median {ratio('QP', 50):.2f}x p99 {ratio('QP', 99):.2f}x; one QP median "
        f"{per_qp['built'] / per_qp['wheel']:.2f}x; QPs a cycle {cw['n_QP'].mean():.2f} -> "
        f"{cb['n_QP'].mean():.2f}"
    )
    c = closeness(res["wheel"]["results"], res["built"]["results"])
    print(
        f"  solutions: bit for bit identical in {c['identical']} of {c['n']} solves; max |dw| "
        f"median {c['dw_median']:.1e} p90 {c['dw_p90']:.1e} max {c['dw_max']:.1e}; max |dlam_g| "
        f"{c['dlam_max']:.1e}; statuses differ in {c['status_differs']}"
    )
    bp, qp = med_p99(cb["cpu"])[1], med_p99(cb["QP"])[1]
    v.check("EXP1 CA-MPC solver (CPU, replayed) p99, built BLASFEO", "<= 10 ms", bp, "ms", bp <= 10)
    v.check("EXP1 CA-MPC QPs alone p99, built BLASFEO", "<= 10 ms", qp, "ms", qp <= 10)


def floor(jobs: np.ndarray, cores: int) -> np.ndarray:
    """Per row of `jobs` (a cycle's solves' CPU times): max(sum / cores, largest)."""
    return np.maximum(jobs.sum(axis=1) / cores, jobs.max(axis=1))


def med_p99(a) -> tuple[float, float]:
    return float(np.median(a)), float(np.percentile(a, 99))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=3)
    ap.add_argument("--drive-time", type=float, default=6.0)
    ap.add_argument("--repeats", type=int, default=3, help="solves per recorded problem")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--planners", type=int, default=5, help="T-MPC's local planners (4 + 1)")
    ap.add_argument(
        "--no-baseline",
        dest="baseline",
        action="store_false",
        help="skip the code before issue 22's QP work (by default both run, the same run)",
    )
    ap.add_argument(
        "--blasfeo",
        default=None,
        metavar="PREFIX",
        help="also compare the wheel's BLASFEO with PREFIX/lib's (scripts/build_blasfeo.sh), "
        "in child processes on the after loop's problems",
    )
    ap.add_argument("--ab-rounds", type=int, default=2, help="--blasfeo: child rounds per library")
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.variants, args.drive_time, args.repeats = 1, 4.0, 1
    v = Verdicts("bench_qp_floor")
    load0 = os.getloadavg()
    cfg = CaMpcSettings(v_ref_from_target=URBAN)
    if cfg.solver != "sqp-hpipm":
        v.unreached("CA-MPC QP floor", "hpipm", f"the default solver is {cfg.solver}")
        return v.finish(args.json)
    scenarios = zebra_variants(
        args.variants, seed=0, drive_time=args.drive_time, planner="ca-mpc", options={}
    )
    runs = {}
    for name in ("before", "after") if args.baseline else ("after",):
        runs[name] = measured(name, cfg, scenarios, args.repeats)
    if args.baseline:
        _before_after(runs, args.repeats)
    solve, walls, coll, failed, problems, per, cyc, c_replay, solver = runs["after"]
    load1 = os.getloadavg()
    print(
        f"\nEXP1 CA-MPC after ({cfg.solver}:{cfg.sqp_iters}, compiled derivatives: "
        f"{solver.compiled}): {len(problems)} problems of {cyc['cpu'].size} cycles "
        f"({args.variants} urban-vru variants x {args.drive_time:g} s; collisions {coll}, failed "
        f"cycles {failed}), each solved {args.repeats}x, fastest kept ({c_replay:.1f} s CPU); "
        f"load average {load0[0]:.2f} before, {load1[0]:.2f} after"
    )
    cm, cp = med_p99(cyc["cpu"])
    qm, qp = med_p99(cyc["QP"])
    rm, rp = med_p99(cyc["rest"])
    share = cyc["QP"] / cyc["cpu"]
    n_qp = cyc["n_QP"]
    per_qp = np.array([r["QP"] / r["n_QP"] for r in per if r["n_QP"] > 0]) * 1e3
    print(
        f"per cycle, CPU: the solve (nlpsol) median {cm:.2f} p99 {cp:.2f} ms; its QPs (hpipm, "
        f"t_proc_QP) median {qm:.2f} p99 {qp:.2f} ms ({np.median(n_qp):.0f} QPs per cycle, "
        f"median; one QP median {np.median(per_qp):.2f} p99 {np.percentile(per_qp, 99):.2f} ms); "
        f"the rest (derivatives, line search, SQP) median {rm:.2f} p99 {rp:.2f} ms"
    )
    print(
        f"the QP's share of the solve: median {np.median(share):.0%}, at the p99 cycle "
        f"{qp / cp:.0%}; pieces per cycle (median of the solves, ms): "
        + ", ".join(f"{p} {np.nanmedian([r[p] for r in per]) * 1e3:.2f}" for p in PIECES)
        + f", the rest of the call (CasADi's Python call and its DM conversions, the SQP's own "
        f"work) {np.median([r['cpu'] - sum(r[p] for p in PIECES) for r in per]) * 1e3:.2f}"
    )
    top = cyc["cpu"] >= np.percentile(cyc["cpu"], 95)
    print(
        f"the slowest 5 % of cycles ({int(top.sum())}): QPs per cycle {cyc['n_QP'][top].mean():.1f} "
        f"(all cycles {n_qp.mean():.1f}), solve median {np.median(cyc['cpu'][top]):.2f} ms of "
        f"which QPs {np.median(cyc['QP'][top]):.2f} ms"
    )
    print(
        f"closed loop for comparison (wall, the load included): solver share median "
        f"{np.median(solve) * 1e3:.2f} p99 {np.percentile(solve, 99) * 1e3:.2f} ms, whole "
        f"plan() median {np.median(walls) * 1e3:.2f} p99 {np.percentile(walls, 99) * 1e3:.2f} ms"
    )
    reach = qm <= 5.0 and qp <= 10.0
    print(
        f"'CA-MPC solver median <= 5 ms, p99 <= 10 ms': the solve measures {cm:.2f} / {cp:.2f} "
        f"ms; the QPs alone {qm:.2f} / {qp:.2f} ms: "
        + (
            "reachable in principle (the QPs leave room), by cutting the rest"
            if reach
            else "not reachable without changing the problem (or hpipm): the QPs alone exceed it"
        )
    )
    v.check("EXP1 CA-MPC solver (CPU, replayed) median", "<= 5 ms", cm, "ms", cm <= 5.0)
    v.check("EXP1 CA-MPC solver (CPU, replayed) p99", "<= 10 ms", cp, "ms", cp <= 10.0)
    v.check("EXP1 CA-MPC QPs alone median (floor of the solver)", "<= 5 ms", qm, "ms", qm <= 5.0)
    v.check("EXP1 CA-MPC QPs alone p99 (floor of the solver)", "<= 10 ms", qp, "ms", qp <= 10.0)
    k, cores = args.planners, args.cores
    rng = np.random.default_rng(2026)
    draws = rng.integers(0, cyc["cpu"].size, size=(20000, k))
    print(
        f"T-MPC lower bound ({k} solves per cycle on {cores} cores, max(sum / {cores}, largest); "
        f"prepare, guidance, choice and transport free):"
    )
    bounds = {}
    for what in ("cpu", "QP"):
        t = cyc[what]
        alike = floor(np.repeat(t[:, None], k, axis=1), cores)  # every planner as the recorded one
        indep = floor(t[draws], cores)  # independent draws from the recorded cycles
        (am, ap_), (im, ip) = med_p99(alike), med_p99(indep)
        bounds[what] = (am, ap_, im, ip)
        label = "the solves" if what == "cpu" else "the QPs alone"
        print(
            f"  {label}: the cycle's {k} alike median {am:.1f} p99 {ap_:.1f} ms; "
            f"independent draws median {im:.1f} p99 {ip:.1f} ms"
        )
    am, ap_, _, ip = bounds["cpu"]
    print(
        f"'T-MPC cycle p99 <= 30 ms on {cores} cores with 4 + 1 planners': at least "
        f"{min(ap_, ip):.1f} ms from the solves alone ("
        + (
            "reachable only if everything else in the cycle fits in the rest"
            if min(ap_, ip) <= 30
            else "not reachable without changing the problem"
        )
        + f"); from the QPs alone at least {min(bounds['QP'][1], bounds['QP'][3]):.1f} ms"
    )
    v.check(
        f"T-MPC cycle p99 floor, {k} solves on {cores} cores (alike)",
        "<= 30 ms",
        ap_,
        "ms",
        ap_ <= 30,
    )
    v.check(
        f"T-MPC cycle p99 floor, {k} QPs-only solves on {cores} cores (alike)",
        "<= 30 ms",
        bounds["QP"][1],
        "ms",
        bounds["QP"][1] <= 30,
    )
    if args.blasfeo:
        try:
            _libraries(cfg, problems, args, v)
        except LibraryError as exc:
            v.unreached("BLASFEO comparison", "--blasfeo", str(exc))
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
