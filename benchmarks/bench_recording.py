"""Recording overhead (issue 19: target <= 10 % of the run's time).

Runs `roundabout-platoon` in this process with its own platoon planners in-process, the same
simulated time each run, alternately without and with the MCAP recording (`cosim.recording`,
the `RunRecorder` observer writing run.mcap into a temporary folder); the run directory's other
files are not written in either. Prints each variant's CPU time and wall time (best of the
repeats), the overhead ratio (with / without - 1, on CPU time: the machine is shared, and the
recording's compression runs in the logging thread) against the 10 % target, the recording's
size and message count. Two verdicts against the same target:

1. the overhead ratio of the best CPU times, with / without (the issue's figure); on this shared
   2-core machine a 20-30 s run's CPU time spreads by +-15 % from run to run (the same run,
   nothing else changed), so this figure needs repeats;
2. the recorder's own CPU time measured inside each recorded run (`RunRecorder.cpu_time`: every
   hook and `close`, in the calling thread, where the SDK's MCAP writer also compresses and
   writes), over the rest of that run's CPU time: the median over the repeats. It is not
   affected by the spread between runs, but leaves out indirect costs (cache, allocator).

Exit status (`benchmarks/verdict.py`): 0 when the verdict was reached (target met or missed), 1
when it could not be (a run failed, or the recording stopped mid-run). `--quick`: 20 s simulated,
2 repeats. Usage:

    python benchmarks/bench_recording.py [--duration 60] [--repeat 3] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from verdict import Verdicts, add_arguments

from cosim.loop import CoSimulation
from cosim.scenario import load_scenario

TARGET = 0.10
"""Largest recording overhead, as a share of the run's time."""


def one_run(scen, record: Path | None) -> tuple[float, float, dict]:
    """(CPU s, wall s, recording facts) of one run of the loop; with a recording at `record`."""
    from cosim.recording import RunRecorder

    rec = None if record is None else RunRecorder(record)
    sim = CoSimulation(scen, observer=rec)
    if rec is not None:
        rec.project = sim.v2x.project
    c0, w0 = time.process_time(), time.perf_counter()
    sim.run()
    if rec is not None:
        rec.close()
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    facts = {}
    if rec is not None:
        if rec.failure is not None:
            raise RuntimeError(f"the recording stopped: {rec.failure}")
        facts = {
            "bytes": record.stat().st_size,
            "messages": sum(rec.counts.values()),
            "recorder_cpu": rec.cpu_time,
        }
    return cpu, wall, facts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated time per run [s]")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each, best taken")
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.duration, args.repeat = 20.0, 2
    v = Verdicts("bench_recording")
    load0 = v.load0
    scen = load_scenario("roundabout-platoon")
    scen = dataclasses.replace(
        scen.with_overrides(duration=args.duration),
        sim=dataclasses.replace(scen.sim, end_when_egos_done=False),
    )
    print(
        f"scenario roundabout-platoon ({len(scen.egos)} egos, platoon planners in-process), "
        f"{args.duration:.0f} s simulated, best of {args.repeat}, load {load0[0]:.2f} "
        f"on {os.cpu_count()} cores"
    )
    figure, target = "recording overhead (CPU time), roundabout-platoon", f"<= {TARGET:.0%}"
    try:
        plain, recorded, own, facts = [], [], [], {}
        with tempfile.TemporaryDirectory() as tmp:
            one_run(scen, None)  # warm-up: imports, SUMO's first start
            for i in range(args.repeat):  # alternate, so that a load change hits both
                plain.append(one_run(scen, None)[:2])
                path = Path(tmp) / f"run-{i}.mcap"
                cpu, wall, facts = one_run(scen, path)
                recorded.append((cpu, wall))
                own.append(facts["recorder_cpu"] / (cpu - facts["recorder_cpu"]))
        base_cpu, base_wall = min(c for c, _ in plain), min(w for _, w in plain)
        rec_cpu, rec_wall = min(c for c, _ in recorded), min(w for _, w in recorded)
    except Exception as exc:  # noqa: BLE001 - a benchmark reports, never hides, a failure
        v.unreached(figure, target, f"{type(exc).__name__}: {exc}")
        return v.finish(args.json)
    overhead = rec_cpu / base_cpu - 1.0
    print(f"{'without recording':<22}: CPU {base_cpu:7.2f} s  wall {base_wall:7.2f} s")
    print(f"{'with run.mcap':<22}: CPU {rec_cpu:7.2f} s  wall {rec_wall:7.2f} s")
    print(
        f"recording: {facts['bytes'] / 1e6:.2f} MB, {facts['messages']} messages "
        f"({facts['bytes'] / args.duration / 1e3:.0f} kB per simulated s)"
    )
    print(f"wall-time overhead {rec_wall / base_wall - 1.0:+.1%} (informative; shared machine)")
    print(f"recording overhead (CPU): {overhead:+.1%} against the target {target}")
    own_med = statistics.median(own)
    print(
        "the recorder's own CPU time (RunRecorder.cpu_time: its hooks and close) in each "
        "recorded run, over the rest of that run: " + ", ".join(f"{x:.1%}" for x in own)
    )
    load = f"load {load0[0]:.2f} -> {os.getloadavg()[0]:.2f}"
    v.check(figure, target, 100.0 * overhead, "%", overhead <= TARGET, note=load)
    v.check(
        "recorder's own CPU over the rest of its run (median), roundabout-platoon",
        target,
        100.0 * own_med,
        "%",
        own_med <= TARGET,
        note=f"{load}; same-run measure, insensitive to the run-to-run spread",
    )
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
