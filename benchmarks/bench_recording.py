"""Recording overhead (issue 19: target <= 10 % of the run's time).

Three ways to run `roundabout-platoon`, the same simulated time each: without a recording
("plain"), recorded by `ProcessRecorder` ("process": the recording in a child process, the
default of `cosim run --mcap`), and recorded by the in-thread `RunRecorder` ("thread": the
baseline, `COSIM_RECORDER=thread`). Rounds of the three alternate their
order (plain, process, thread; then thread, process, plain; ...: ABBA for each pair), so that a
drift of the machine's speed hits them alike; each recorded run is compared with the plain run
of its round.

1. The in-process worst case: the loop in this process with its own platoon planners in-process
   (the cheapest planners, so the recording's largest share); the run directory's other files
   are not written. The timed region is `CoSimulation.run()` and the recorder's `close()` (for
   the process recorder: until the child has finished the file and exited); making the
   recorder (for the process recorder: starting the child, which opens run.mcap) is timed
   apart and printed as setup. For each round: the wall time, the CPU time of this process
   (time.process_time: the co-simulator, SUMO in it, and the recorder's hooks), the recorder's
   own CPU in this process (`cpu_time`: for the process recorder its hooks' packing and the
   pipe writes), and the process recorder's child's whole CPU time (its start-up included).
   Figures: the medians of the pairs' with / without ratios of the wall time (the issue's
   figure: the first verdict, for the process recorder) and of the CPU time (this process;
   and this process + the child: the honest total), and the recorder's CPU in the loop's
   process over the rest of its run (the second verdict: a same-run share, insensitive to the
   run-to-run spread, which on this shared 2-core machine is 10-50 % of a run's CPU time).
   Each of these runs in an interpreter of its own (`python bench_recording.py __child__ KIND
   DURATION`, one run, its figures as JSON), so that no run inherits the heap, the caches or the
   garbage of the one before: in one process a run after the in-thread recorder's starts with
   its garbage, which cost the next run about 11 points (2026-12-18); with fresh interpreters
   each recorder costs what its own clock says. Each child first runs `WARM_UP` s plain
   (imports and first-call caches, alike for every kind), then the timed run.
   `--same-process`: all runs in this process after one warm-up of each (the earlier method).

2. The main job as the README runs it, `cosim run roundabout-platoon` (the whole scenario,
   each ego's planner a separate process over loopback Zenoh), plain / `--mcap` (process) /
   `--mcap` with COSIM_RECORDER=thread, as child processes, rounds in the same alternating
   order after one warm-up (`--cli-pairs N` rounds, 0 to skip). Each is started through a
   small launcher that runs `cosim.cli.main` and, at its exit, writes the co-simulator's own
   CPU time (RUSAGE_SELF), its children's (the planners and the recording process) and the
   recording process's own (`ProcessRecorder.child_cpu`). Figures: the medians of the pairs'
   wall-time ratios (the third verdict, for the process recorder) and CPU ratios (the
   co-simulator's process; the whole process tree).

Exit status (`benchmarks/verdict.py`): 0 when the verdicts were reached (target met or missed),
1 when not (a run failed, or the recording stopped mid-run). `--quick`: 20 s simulated, 2 rounds,
no main job. Usage:

    python benchmarks/bench_recording.py [--duration 30] [--repeat 4] [--cli-pairs 3] [--same-process] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from verdict import Verdicts, add_arguments

from cosim.loop import CoSimulation
from cosim.scenario import load_scenario

TARGET = 0.10
"""Largest recording overhead, as a share of the run's time."""

_RECORDING = os.sep + os.path.join("cosim", "recording") + os.sep


class GcClock:
    """The garbage collector's CPU time [s] and collections (gc.callbacks), split into the part
    spent inside the recorder's code (a collection that an allocation of `cosim.recording`
    triggered: already in `RunRecorder.cpu_time`) and the rest."""

    def __init__(self) -> None:
        self.reset()

    def __enter__(self) -> "GcClock":
        gc.callbacks.append(self._callback)
        return self

    def __exit__(self, *exc) -> None:
        gc.callbacks.remove(self._callback)

    def reset(self) -> None:
        self.outside = self.inside = 0.0
        self.collections = [0, 0, 0]
        self._c0 = 0.0
        self._in_recorder = False

    def _callback(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._in_recorder = _in_recorder(sys._getframe(0))
            self._c0 = time.process_time()
            return
        dt = time.process_time() - self._c0
        if self._in_recorder:
            self.inside += dt
        else:
            self.outside += dt
        self.collections[info["generation"]] += 1


def _in_recorder(frame) -> bool:
    while frame is not None:
        if _RECORDING in frame.f_code.co_filename:
            return True
        frame = frame.f_back
    return False


@dataclasses.dataclass
class Run:
    kind: str
    """"plain", "process" or "thread"."""
    cpu: float
    """CPU time of this process in the timed region [s]."""
    wall: float
    gc_outside: float
    """GC CPU time outside the recorder's code [s]."""
    collections: list
    own: float = 0.0
    """The recorder's CPU time in this process (`cpu_time`) [s]."""
    child: float = 0.0
    """The process recorder's child's whole CPU time [s] (0: none)."""
    write_wall: float = 0.0
    """The process recorder's wall time in its pipe writes (pickling, waits included) [s]."""
    close_wall: float = 0.0
    """Wall time of the recorder's `close` (the process recorder: waiting for the child) [s]."""
    setup_wall: float = 0.0
    """Wall time of making the recorder, outside the timed region [s]."""
    bytes: int = 0
    messages: int = 0


KINDS = ("plain", "process", "thread")


def one_run(scen, kind: str, record: Path, gclock: GcClock) -> Run:
    """One run of the loop in this process; recorded to `record` unless plain."""
    from cosim.recording import ProcessRecorder, RunRecorder

    record.unlink(missing_ok=True)
    w0 = time.perf_counter()
    rec = {"plain": None, "process": ProcessRecorder, "thread": RunRecorder}[kind]
    rec = None if rec is None else rec(record)
    setup = time.perf_counter() - w0
    sim = CoSimulation(scen, observer=rec)
    if rec is not None:
        rec.project = sim.v2x.project
    gclock.reset()
    c0, w0 = time.process_time(), time.perf_counter()
    sim.run()
    if rec is not None:
        rec.close()
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    run = Run(kind, cpu, wall, gclock.outside, list(gclock.collections))
    if rec is not None:
        if rec.failure is not None:
            raise RuntimeError(f"the recording stopped: {rec.failure}")
        run.own, run.setup_wall = rec.cpu_time, setup
        run.child = getattr(rec, "child_cpu", None) or 0.0
        run.write_wall, run.close_wall = (
            getattr(rec, "write_wall", 0.0),
            getattr(rec, "close_wall", 0.0),
        )
        run.bytes, run.messages = record.stat().st_size, sum(rec.counts.values())
    return run


CHILD = "__child__"
"""First argument of the script's own child processes (`--fresh`): KIND DURATION."""


def _scenario(duration: float):
    scen = load_scenario("roundabout-platoon")
    return dataclasses.replace(
        scen.with_overrides(duration=duration),
        sim=dataclasses.replace(scen.sim, end_when_egos_done=False),
    )


WARM_UP = 2.0
"""Simulated time of the plain warm-up run before a fresh interpreter's timed run [s]."""


def child_main(kind: str, duration: str) -> int:
    """One run of `kind` in this fresh interpreter, after a short plain warm-up run (imports,
    SUMO's first start, the first-call caches, paid alike by every kind); its `Run` as one
    JSON line on stdout."""
    with tempfile.TemporaryDirectory() as tmp, GcClock() as gclock:
        one_run(_scenario(WARM_UP), "plain", Path(tmp) / "run.mcap", gclock)
        run = one_run(_scenario(float(duration)), kind, Path(tmp) / "run.mcap", gclock)
    print(json.dumps(dataclasses.asdict(run)))
    return 0


def fresh_run(kind: str, duration: float) -> Run:
    """`one_run` of `kind` in an interpreter of its own."""
    proc = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), CHILD, kind, str(duration)],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"the {kind} run failed ({proc.returncode}): {tail}")
    return Run(**json.loads(proc.stdout.strip().splitlines()[-1]))


def rounds(i: int, make) -> dict:
    """Round i: each kind once, in the order plain, process, thread in even rounds and the
    reverse in odd ones (ABBA for each pair with plain)."""
    order = KINDS if i % 2 == 0 else KINDS[::-1]
    return {kind: make(kind) for kind in order}


LAUNCHER = """
import atexit, json, os, resource, sys, time
t_start = time.perf_counter()
from cosim import loop
from cosim.recording import process, writer
stats = {}
real_run = loop.CoSimulation.run
def run(self, *args, **kw):
    stats["t_run0"] = time.perf_counter() - t_start
    try:
        return real_run(self, *args, **kw)
    finally:
        stats["t_run1"] = time.perf_counter() - t_start
loop.CoSimulation.run = run
def wrap(cls, key):
    real = cls.close
    def close(self, keep=True):
        real(self, keep)
        stats[key] = self.cpu_time
        if getattr(self, "child_cpu", None) is not None:
            stats["recording_process_cpu"] = self.child_cpu
    cls.close = close
wrap(process.ProcessRecorder, "recorder_hooks_cpu")
wrap(writer.RunRecorder, "recorder_hooks_cpu")
def dump():
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    stats["self_cpu"] = me.ru_utime + me.ru_stime
    stats["children_cpu"] = kids.ru_utime + kids.ru_stime
    stats["t_exit"] = time.perf_counter() - t_start
    with open(os.environ["BENCH_RECORDING_STATS"], "w") as f:
        json.dump(stats, f)
atexit.register(dump)
from cosim.cli import main
sys.exit(main(sys.argv[1:]))
"""
"""Runs `cosim run ...` in its process and writes its CPU figures at exit (figure 2)."""


@dataclasses.dataclass
class CliRun:
    kind: str
    wall: float
    """Wall time of the `cosim run` process [s]."""
    cpu: float
    """CPU time of the co-simulator's process (user + system) [s]."""
    tree: float
    """CPU time of it and its children: the planners, the recording process [s]."""
    child: float
    """The recording process's own CPU time [s] (0: none)."""
    hooks: float
    """The recorder's CPU time in the co-simulator's process [s]."""
    phases: tuple = (0.0, 0.0, 0.0)
    """Wall time [s] before the loop (imports, SUMO's and the planners' start, the recorder's
    child), of the loop (`CoSimulation.run`), and after it (the run's files, the recorder's
    close, the planners' end), as the `cosim run` process measured them."""


def cli_run(out: Path, kind: str) -> CliRun:
    """`cosim run roundabout-platoon` as a child process (the README's main job): plain, with
    `--mcap` (the process recorder), or with `--mcap` and COSIM_RECORDER=thread; its run
    directory is removed afterwards."""
    stats = out.parent / "stats.json"
    stats.unlink(missing_ok=True)
    cmd = [sys.executable, "-c", LAUNCHER, "run", "roundabout-platoon", "--out", str(out)]
    cmd += ["--quiet"] + (["--mcap"] if kind != "plain" else [])
    env = dict(os.environ, BENCH_RECORDING_STATS=str(stats))
    env["COSIM_RECORDER"] = "thread" if kind == "thread" else "process"
    w0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - w0
    if res.returncode != 0:
        tail = (res.stderr or res.stdout).strip().splitlines()[-1:] or ["(no output)"]
        raise RuntimeError(f"`cosim {' '.join(cmd[3:])}` exited {res.returncode}: {tail[0]}")
    (run_dir,) = list(out.iterdir())
    if kind != "plain" and not (run_dir / "run.mcap").is_file():
        raise RuntimeError(f"`cosim {' '.join(cmd[3:])}` wrote no run.mcap")
    shutil.rmtree(run_dir)
    st = json.loads(stats.read_text())
    return CliRun(
        kind,
        wall,
        st["self_cpu"],
        st["self_cpu"] + st["children_cpu"],
        st.get("recording_process_cpu", 0.0),
        st.get("recorder_hooks_cpu", 0.0),
        (st["t_run0"], st["t_run1"] - st["t_run0"], st["t_exit"] - st["t_run1"]),
    )


def cli_pairs(v: Verdicts, pairs: int, tmp: Path) -> None:
    """Figure 2: the main job plain / process / thread, alternating rounds after a warm-up."""
    out = tmp / "cli" / "runs"
    out.mkdir(parents=True)
    print(
        f"\nthe main job, `cosim run roundabout-platoon` (planners as processes over loopback "
        f"Zenoh), plain / --mcap (process recorder) / --mcap with COSIM_RECORDER=thread: "
        f"{pairs} rounds after a warm-up, load {os.getloadavg()[0]:.2f}",
        flush=True,
    )
    figure = "recording overhead of the main job, process recorder (wall time, median of pairs)"
    try:
        cli_run(out, "plain")  # warm-up: the planners' first start, the OS caches
        got = []
        for i in range(pairs):
            r = rounds(i, lambda kind: cli_run(out, kind))
            got.append(r)
            p = r["plain"]
            print(
                f"  round {i + 1}: plain {p.wall:6.2f} s wall, {p.cpu:6.2f} s CPU (tree "
                f"{p.tree:6.2f} s); load {os.getloadavg()[0]:.2f}",
                flush=True,
            )
            for kind in ("process", "thread"):
                x = r[kind]
                print(
                    f"    {kind:<7}: {x.wall:6.2f} s wall ({x.wall / p.wall - 1.0:+.1%}), "
                    f"co-simulator CPU {x.cpu:6.2f} s ({x.cpu / p.cpu - 1.0:+.1%}; recorder's "
                    f"hooks {x.hooks:5.2f} s), recording process {x.child:5.2f} s, tree "
                    f"{x.tree:6.2f} s ({x.tree / p.tree - 1.0:+.1%})",
                    flush=True,
                )
    except Exception as exc:  # noqa: BLE001 - a benchmark reports, never hides, a failure
        v.unreached(figure, f"<= {TARGET:.0%}", f"{type(exc).__name__}: {exc}")
        return
    med = statistics.median
    fig = {}
    for kind in ("process", "thread"):
        walls = [r[kind].wall / r["plain"].wall - 1.0 for r in got]
        wall = med(walls)
        cpu = med(r[kind].cpu / r["plain"].cpu - 1.0 for r in got)
        tree = med(r[kind].tree / r["plain"].tree - 1.0 for r in got)
        child = med(r[kind].child / r["plain"].cpu for r in got)
        fig[kind] = (wall, cpu, tree, _interval(walls))
        print(
            f"  {kind:<7} median of the pairs: wall {wall:+.1%} ({_interval(walls)}), CPU of the co-simulator's "
            f"process {cpu:+.1%}, of the process tree {tree:+.1%}"
            + (
                f"; the recording process's CPU {child:.1%} of the plain co-simulator's"
                if kind == "process"
                else ""
            )
        )
    for kind in ("process", "thread"):
        d = [
            statistics.median(r[kind].phases[j] - r["plain"].phases[j] for r in got)
            for j in range(3)
        ]
        print(
            f"  {kind:<7} where the wall time went, median difference to plain: before the "
            f"loop {d[0]:+.2f} s, the loop {d[1]:+.2f} s, after it {d[2]:+.2f} s (plain: "
            + ", ".join(
                f"{statistics.median(r['plain'].phases[j] for r in got):.2f}" for j in range(3)
            )
            + " s)"
        )
    wall, cpu, tree, interval = fig["process"]
    note = (
        f"wall: {interval}; co-simulator CPU {cpu:+.1%}, process tree CPU {tree:+.1%}; in-thread recorder: "
        f"wall {fig['thread'][0]:+.1%}, co-simulator CPU {fig['thread'][1]:+.1%}; load "
        f"{os.getloadavg()[0]:.2f}"
    )
    v.check(figure, f"<= {TARGET:.0%}", 100.0 * wall, "%", wall <= TARGET, note=note)


def median_interval(xs, level: float = 0.95):
    """A distribution-free interval of the median of xs: the order statistics x_(k), x_(n+1-k)
    for the largest k whose coverage, 1 - 2 P(Binomial(n, 1/2) <= k - 1), is at least `level`.
    (low, high, coverage), or None when n is too small for the level."""
    xs, n, best = sorted(xs), len(xs), None
    for k in range(1, n // 2 + 1):
        cover = 1.0 - 2.0 * sum(math.comb(n, i) for i in range(k)) / 2.0**n
        if cover >= level:
            best = (xs[k - 1], xs[n - k], cover)
    return best


def _interval(xs) -> str:
    got = median_interval(xs)
    if got is None:
        return "too few pairs for a 95 % interval of the median"
    lo, hi, cover = got
    return f"{cover:.1%} interval of the median [{lo:+.1%}, {hi:+.1%}] (order statistics)"


def _pct(xs) -> str:
    return ", ".join(f"{x:+.1%}" for x in xs)


def in_process(v: Verdicts, args) -> bool:
    """Figure 1: the in-process rounds (the worst case); False if they failed."""
    load0 = v.load0
    scen = _scenario(args.duration)
    print(
        f"scenario roundabout-platoon ({len(scen.egos)} egos, platoon planners in-process), "
        f"{args.duration:.0f} s simulated, {args.repeat} rounds of plain / process / thread"
        f"{', each run in a fresh interpreter' if args.fresh else ''}, "
        f"load {load0[0]:.2f} on {os.cpu_count()} cores"
    )
    figure = (
        "recording overhead, process recorder, in-process worst case (wall time, median of pairs)"
    )
    target = f"<= {TARGET:.0%}"
    try:
        got: list[dict] = []
        with tempfile.TemporaryDirectory() as tmp, GcClock() as gclock:
            path = Path(tmp) / "run.mcap"
            if args.fresh:
                make = lambda kind: fresh_run(kind, args.duration)  # noqa: E731
            else:
                for kind in KINDS:  # warm-up: imports, SUMO's first start, each recorder's use
                    one_run(scen, kind, path, gclock)
                make = lambda kind: one_run(scen, kind, path, gclock)  # noqa: E731
            for i in range(args.repeat):
                r = rounds(i, make)
                got.append(r)
                p = r["plain"]
                print(
                    f"  round {i + 1}: plain {p.wall:6.2f} s wall, {p.cpu:6.2f} s CPU; "
                    f"load {os.getloadavg()[0]:.2f}",
                    flush=True,
                )
                for kind in ("process", "thread"):
                    x = r[kind]
                    extra = (
                        f", child {x.child:5.2f} s CPU, total {x.cpu + x.child:6.2f} s "
                        f"({(x.cpu + x.child) / p.cpu - 1.0:+.1%})"
                        if kind == "process"
                        else ""
                    )
                    print(
                        f"    {kind:<7}: {x.wall:6.2f} s wall ({x.wall / p.wall - 1.0:+.1%}), "
                        f"{x.cpu:6.2f} s CPU ({x.cpu / p.cpu - 1.0:+.1%}; recorder's {x.own:5.2f} s)"
                        + extra,
                        flush=True,
                    )
    except Exception as exc:  # noqa: BLE001 - a benchmark reports, never hides, a failure
        v.unreached(figure, target, f"{type(exc).__name__}: {exc}")
        return False
    med = statistics.median
    plains = [r["plain"] for r in got]
    spread = max(r.cpu for r in plains) / min(r.cpu for r in plains) - 1.0
    print(f"spread of the plain runs' CPU time (worst / best - 1): {spread:+.1%}")
    last = got[-1]["process"]
    print(
        f"recording: {last.bytes / 1e6:.2f} MB, {last.messages} messages "
        f"({last.bytes / args.duration / 1e3:.0f} kB per simulated s)"
    )
    fig = {}
    for kind in ("process", "thread"):
        wall = [r[kind].wall / r["plain"].wall - 1.0 for r in got]
        cpu = [r[kind].cpu / r["plain"].cpu - 1.0 for r in got]
        total = [(r[kind].cpu + r[kind].child) / r["plain"].cpu - 1.0 for r in got]
        own = [r[kind].own / (r[kind].cpu - r[kind].own) for r in got]
        fig[kind] = (med(wall), med(cpu), med(total), med(own), _interval(wall))
        print(f"{kind} recorder:")
        print(
            f"  wall time overhead of each pair   {_pct(wall)}: median {med(wall):+.1%}; "
            f"{_interval(wall)}"
        )
        print(f"  CPU of this process, each pair    {_pct(cpu)}: median {med(cpu):+.1%}")
        if kind == "process":
            print(f"  CPU of this process + the child   {_pct(total)}: median {med(total):+.1%}")
            print(
                "  the child's CPU (start-up included) "
                + ", ".join(f"{r[kind].child:.2f} s" for r in got)
                + "; making the recorder (starting the child, opening the file) "
                + ", ".join(f"{r[kind].setup_wall * 1e3:.0f} ms" for r in got)
                + " wall, outside the timed region"
            )
            print(
                "  the loop's wall time in the pipe writes (pickling and any wait for the child) "
                + ", ".join(f"{r[kind].write_wall:.2f} s" for r in got)
                + "; in close (the last frame, the child finishing the file) "
                + ", ".join(f"{r[kind].close_wall:.2f} s" for r in got)
            )
        print(
            "  the recorder's CPU in the loop's process over the rest of its run "
            + ", ".join(f"{x:.1%}" for x in own)
            + f": median {med(own):.1%}"
        )
        print(
            "  GC collections (young, middle, full): "
            + " ".join(str(r[kind].collections) for r in got)
            + "; plain "
            + " ".join(str(r["plain"].collections) for r in got)
        )
    load = f"load {load0[0]:.2f} -> {os.getloadavg()[0]:.2f}"
    print(load)
    wall, cpu, total, own, interval = fig["process"]
    v.check(
        figure,
        target,
        100.0 * wall,
        "%",
        wall <= TARGET,
        note=(
            f"{load}; wall: {interval}; CPU of the loop's process {cpu:+.1%}, with the child's {total:+.1%}; "
            f"in-thread recorder: wall {fig['thread'][0]:+.1%}, CPU {fig['thread'][1]:+.1%}"
        ),
    )
    v.check(
        "process recorder's CPU in the loop's process over the rest of its run (median)",
        target,
        100.0 * own,
        "%",
        own <= TARGET,
        note=f"{load}; same-run measure; in-thread recorder: {fig['thread'][3]:.1%}",
    )
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated time per run [s]")
    ap.add_argument("--repeat", type=int, default=4, help="rounds of runs (plain, process, thread)")
    ap.add_argument(
        "--cli-pairs",
        type=int,
        default=3,
        help="rounds of the main job, `cosim run roundabout-platoon` plain / --mcap (0: skip)",
    )
    ap.add_argument(
        "--same-process",
        dest="fresh",
        action="store_false",
        help="every in-process run in this process (each inherits the heap of the one before)",
    )
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.duration, args.repeat, args.cli_pairs = 20.0, 2, 0
    v = Verdicts("bench_recording")
    if args.repeat <= 0:
        print("no in-process rounds (--repeat 0)")
    elif not in_process(v, args):
        return v.finish(args.json)
    if args.cli_pairs > 0:
        with tempfile.TemporaryDirectory() as tmp:
            cli_pairs(v, args.cli_pairs, Path(tmp))
    return v.finish(args.json)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == CHILD:
        sys.exit(child_main(*sys.argv[2:]))
    sys.exit(main())
