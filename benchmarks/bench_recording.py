"""Recording overhead (issue 19: target <= 10 % of the run's time).

Runs `roundabout-platoon` in this process with its own platoon planners in-process, the same
simulated time each run, without and with the MCAP recording (`cosim.recording`, the
`RunRecorder` observer writing run.mcap into a temporary folder); the run directory's other
files are not written in either. After a warm-up run of each, the pairs alternate in ABBA order
(plain-recorded, recorded-plain, ...), so that a drift of the machine's speed hits both alike.
The timed region of a run is `CoSimulation.run()` and, when recording, `RunRecorder.close()`
(the last flush, the last chunk's compression, the summary); the recorder's construction
(opening the file) is timed apart and printed as setup.

Figures, all on CPU time (time.process_time: the machine is shared):

1. the overhead of each pair, recorded / plain - 1, and their median: the issue's figure and
   the first verdict. On this shared 2-core machine the CPU time of the same run spreads by
   10-50 % from run to run (printed as the plain runs' spread), so one pair, or the ratio of
   the best of three of each, moves by more than the recording costs; the median of the paired
   ratios does not follow one outlier;
2. the account of that overhead, each a share of the paired plain run, medians over the pairs:
   the recorder's own CPU (`RunRecorder.cpu_time`, every hook and `close`, in the one thread
   where the SDK's writer also compresses and writes; by part: `cpu_parts`), the garbage
   collector's time outside the recorder's hooks (gc.callbacks; inside them it is already in
   the own CPU) beyond the plain run's, and the residual: what the recorded run spent besides
   both, over the plain run (indirect costs -- the loop's observer calls, caches, allocator --
   plus the run-to-run spread; zero when the recorder's own CPU is the whole cost). own + gc
   + residual = the pair's overhead;
3. the recorder's own CPU over the rest of its run (median; the second verdict): measured
   inside one run, so not subject to the spread between runs.

4. the main job as the README runs it, `cosim run roundabout-platoon` (its embedded default:
   the whole scenario, each ego's planner a separate process over loopback Zenoh), without and
   with `--mcap`, as child processes in ABBA pairs after one warm-up: the wall time and the CPU
   time of the whole process tree (the co-simulator and its planners: RUSAGE_CHILDREN) of each
   run, and the medians of the pairs' with / without ratios (`--cli-pairs N`, 0 to skip). This
   is the run a user times; figures 1-3 are the worst case, where the cheapest planners share
   the recorder's process and the recording is the largest share of the run.

Exit status (`benchmarks/verdict.py`): 0 when the verdicts were reached (target met or missed),
1 when not (a run failed, or the recording stopped mid-run). `--quick`: 20 s simulated, 2 pairs.
Usage:

    python benchmarks/bench_recording.py [--duration 30] [--repeat 4] [--cli-pairs 3] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import os
import resource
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
    cpu: float
    """CPU time of the timed region [s]."""
    wall: float
    gc_outside: float
    """GC CPU time outside the recorder's code [s]."""
    gc_inside: float
    collections: list
    own: float = 0.0
    """The recorder's CPU time (`RunRecorder.cpu_time`) [s]."""
    parts: dict = dataclasses.field(default_factory=dict)
    setup: float = 0.0
    """CPU time of making the recorder (opening run.mcap), outside the timed region [s]."""
    bytes: int = 0
    messages: int = 0


def one_run(scen, record: Path | None, gclock: GcClock) -> Run:
    """One run of the loop; with a recording at `record`."""
    from cosim.recording import RunRecorder

    s0 = time.process_time()
    rec = None if record is None else RunRecorder(record)
    setup = time.process_time() - s0
    sim = CoSimulation(scen, observer=rec)
    if rec is not None:
        rec.project = sim.v2x.project
    gclock.reset()
    c0, w0 = time.process_time(), time.perf_counter()
    sim.run()
    if rec is not None:
        rec.close()
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    run = Run(cpu, wall, gclock.outside, gclock.inside, list(gclock.collections))
    if rec is not None:
        if rec.failure is not None:
            raise RuntimeError(f"the recording stopped: {rec.failure}")
        run.own, run.parts, run.setup = rec.cpu_time, dict(rec.cpu_parts), setup
        run.bytes, run.messages = record.stat().st_size, sum(rec.counts.values())
    return run


def abba(i: int, plain, recorded) -> tuple:
    """Pair i of an ABBA sequence: (plain(), recorded()), run plain first in even pairs and
    recorded first in odd ones, so that a drift of the machine's speed hits both alike."""
    if i % 2 == 0:
        p = plain()
        return p, recorded()
    r = recorded()
    return plain(), r


@dataclasses.dataclass
class CliRun:
    wall: float
    """Wall time of the `cosim run` process [s]."""
    cpu: float
    """CPU time of it and its planner processes (user + system) [s]."""


def cli_run(out: Path, mcap: bool) -> CliRun:
    """`cosim run roundabout-platoon` as a child process (the README's main job), with or
    without `--mcap`; its run directory is removed afterwards."""
    exe = Path(sys.executable).with_name("cosim")
    cmd = [str(exe) if exe.exists() else "cosim", "run", "roundabout-platoon", "--out", str(out)]
    cmd += ["--quiet"] + (["--mcap"] if mcap else [])
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - w0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode != 0:
        tail = (res.stderr or res.stdout).strip().splitlines()[-1:] or ["(no output)"]
        raise RuntimeError(f"`{' '.join(cmd[1:])}` exited {res.returncode}: {tail[0]}")
    (run_dir,) = list(out.iterdir())
    if mcap and not (run_dir / "run.mcap").is_file():
        raise RuntimeError(f"`{' '.join(cmd[1:])}` wrote no run.mcap")
    shutil.rmtree(run_dir)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return CliRun(wall, cpu)


def cli_pairs(v: Verdicts, pairs: int, tmp: Path) -> None:
    """Figure 4: the main job without / with `--mcap`, ABBA pairs after a warm-up."""
    out = tmp / "cli"
    out.mkdir()
    print(
        f"the main job, `cosim run roundabout-platoon` (planners as processes over loopback "
        f"Zenoh), without / with --mcap: {pairs} pairs in ABBA order after a warm-up, "
        f"load {os.getloadavg()[0]:.2f}",
        flush=True,
    )
    figure = "recording overhead of the main job (wall time, median of pairs)"
    try:
        cli_run(out, False)  # warm-up: the planners' first start, the OS caches
        got = []
        for i in range(pairs):
            p, r = abba(i, lambda: cli_run(out, False), lambda: cli_run(out, True))
            got.append((p, r))
            print(
                f"  pair {i + 1}: plain {p.wall:6.2f} s wall / {p.cpu:6.2f} s CPU, recorded "
                f"{r.wall:6.2f} s / {r.cpu:6.2f} s: wall {r.wall / p.wall - 1.0:+.1%}, CPU "
                f"{r.cpu / p.cpu - 1.0:+.1%}, load {os.getloadavg()[0]:.2f}",
                flush=True,
            )
    except Exception as exc:  # noqa: BLE001 - a benchmark reports, never hides, a failure
        v.unreached(figure, f"<= {TARGET:.0%}", f"{type(exc).__name__}: {exc}")
        return
    med = statistics.median
    wall = med(r.wall / p.wall - 1.0 for p, r in got)
    cpu = med(r.cpu / p.cpu - 1.0 for p, r in got)
    print(f"  median of the pairs: wall {wall:+.1%}, CPU of the process tree {cpu:+.1%}")
    note = f"CPU of the process tree {cpu:+.1%}; load {os.getloadavg()[0]:.2f}"
    v.check(figure, f"<= {TARGET:.0%}", 100.0 * wall, "%", wall <= TARGET, note=note)


def _pct(xs) -> str:
    return ", ".join(f"{x:+.1%}" for x in xs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated time per run [s]")
    ap.add_argument("--repeat", type=int, default=4, help="pairs of runs (plain, recorded)")
    ap.add_argument(
        "--cli-pairs",
        type=int,
        default=3,
        help="pairs of the main job, `cosim run roundabout-platoon` without / with --mcap (0: skip)",
    )
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.duration, args.repeat, args.cli_pairs = 20.0, 2, 0
    v = Verdicts("bench_recording")
    load0 = v.load0
    scen = load_scenario("roundabout-platoon")
    scen = dataclasses.replace(
        scen.with_overrides(duration=args.duration),
        sim=dataclasses.replace(scen.sim, end_when_egos_done=False),
    )
    print(
        f"scenario roundabout-platoon ({len(scen.egos)} egos, platoon planners in-process), "
        f"{args.duration:.0f} s simulated, {args.repeat} pairs in ABBA order, "
        f"load {load0[0]:.2f} on {os.cpu_count()} cores"
    )
    figure, target = (
        "recording overhead (CPU time, median of pairs), roundabout-platoon",
        (f"<= {TARGET:.0%}"),
    )
    try:
        pairs: list[tuple[Run, Run]] = []
        with tempfile.TemporaryDirectory() as tmp, GcClock() as gclock:
            one_run(scen, None, gclock)  # warm-up: imports, SUMO's first start
            one_run(scen, Path(tmp) / "warm-up.mcap", gclock)  # the recorder's first use
            for i in range(args.repeat):
                path = Path(tmp) / f"run-{i}.mcap"
                plain, rec = abba(
                    i, lambda: one_run(scen, None, gclock), lambda: one_run(scen, path, gclock)
                )
                pairs.append((plain, rec))
                print(
                    f"  pair {i + 1}: plain {plain.cpu:6.2f} s, recorded {rec.cpu:6.2f} s "
                    f"(own {rec.own:.2f} s), {rec.cpu / plain.cpu - 1.0:+.1%}, "
                    f"load {os.getloadavg()[0]:.2f}",
                    flush=True,
                )
    except Exception as exc:  # noqa: BLE001 - a benchmark reports, never hides, a failure
        v.unreached(figure, target, f"{type(exc).__name__}: {exc}")
        return v.finish(args.json)
    plains, recs = [p for p, _ in pairs], [r for _, r in pairs]
    med = statistics.median
    base_cpu, rec_cpu = min(r.cpu for r in plains), min(r.cpu for r in recs)
    print(
        f"{'without recording':<22}: CPU best {base_cpu:7.2f} s, median "
        f"{med(r.cpu for r in plains):7.2f} s; wall best {min(r.wall for r in plains):7.2f} s"
    )
    print(
        f"{'with run.mcap':<22}: CPU best {rec_cpu:7.2f} s, median "
        f"{med(r.cpu for r in recs):7.2f} s; wall best {min(r.wall for r in recs):7.2f} s"
    )
    last = recs[-1]
    print(
        f"recording: {last.bytes / 1e6:.2f} MB, {last.messages} messages "
        f"({last.bytes / args.duration / 1e3:.0f} kB per simulated s)"
    )
    spread = max(r.cpu for r in plains) / base_cpu - 1.0
    print(f"spread of the plain runs' CPU time (worst / best - 1): {spread:+.1%}")
    overheads = [r.cpu / p.cpu - 1.0 for p, r in pairs]
    overhead = med(overheads)
    print(f"overhead of each pair: {_pct(overheads)}")
    print(f"ratio of the best CPU times (the earlier figure): {rec_cpu / base_cpu - 1.0:+.1%}")
    # the account, each a share of the pair's plain run: own + gc + residual = overhead
    own = [r.own / p.cpu for p, r in pairs]
    gcx = [(r.gc_outside - p.gc_outside) / p.cpu for p, r in pairs]
    residual = [o - a - b for o, a, b in zip(overheads, own, gcx)]
    print("account of each pair's overhead, shares of its plain run (own + gc + residual):")
    print(f"  recorder's own CPU (hooks and close) {_pct(own)}")
    print(f"  extra GC outside the recorder        {_pct(gcx)}")
    print(f"  residual (indirect + run-to-run)     {_pct(residual)}")
    parts: dict[str, list[float]] = {}
    for p, r in pairs:
        for name, cpu in r.parts.items():
            parts.setdefault(name, []).append(cpu / p.cpu)
    flush = parts.pop("flush", [0.0] * len(pairs))
    step = parts.pop("step", [0.0] * len(pairs))
    print(
        "  own CPU by part (median share of the plain run): "
        f"per-step scenes / fixes / paths {med(s - f for s, f in zip(step, flush)):.2%}, "
        f"flushes (V2X / request / trajectory encoding and every SDK log call) {med(flush):.2%}, "
        + ", ".join(f"{name} {med(xs):.2%}" for name, xs in sorted(parts.items()))
    )
    print(
        f"  setup outside the timed region (making the recorder, opening run.mcap): "
        f"{med(r.setup for r in recs) * 1e3:.1f} ms"
    )
    print(
        "  GC: plain runs "
        + ", ".join(f"{r.gc_outside:.3f} s {r.collections}" for r in plains)
        + "; recorded runs outside / inside the recorder "
        + ", ".join(f"{r.gc_outside:.3f} / {r.gc_inside:.3f} s {r.collections}" for r in recs)
    )
    print(
        f"median overhead {overhead:+.1%} = own {med(own):+.1%} + gc {med(gcx):+.1%} + "
        f"residual {med(residual):+.1%} (medians of each; they add up pair by pair)"
    )
    own_rest = [r.own / (r.cpu - r.own) for r in recs]
    own_med = med(own_rest)
    print(
        "the recorder's own CPU over the rest of its run: "
        + ", ".join(f"{x:.1%}" for x in own_rest)
    )
    load = f"load {load0[0]:.2f} -> {os.getloadavg()[0]:.2f}"
    print(load)
    v.check(figure, target, 100.0 * overhead, "%", overhead <= TARGET, note=load)
    v.check(
        "recorder's own CPU over the rest of its run (median), roundabout-platoon",
        target,
        100.0 * own_med,
        "%",
        own_med <= TARGET,
        note=f"{load}; same-run measure, insensitive to the run-to-run spread",
    )
    if args.cli_pairs > 0:
        with tempfile.TemporaryDirectory() as tmp:
            cli_pairs(v, args.cli_pairs, Path(tmp))
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
