"""EXP1 under stress (issue 21): `cosim batch urban-vru --space stress` with the default ca-mpc,
and a verdict per target.

Runs N (default 50) variants of urban-vru's `[spaces.stress]` (1.5-3x traffic, walkers and
cyclists 1.2-1.8x faster, a walker stepping out over the junction's east arm, 30-60 % V2X loss,
0.1-0.3 s latency, 90 s each) on K jobs (default 2) through the batch machinery, keeping each
variant's run directory, and prints from the runs' metrics.json (`run.vru.EGO`):

- collisions (sum over the variants);
- the smallest VRU clearance while moving (`min_dist_vru_moving`, speed > 0.1 m/s);
- time to pass (the closest VRU encounter, 30 m before to 10 m after), median and p95 over the
  variants (a variant that never passed counts as infinite);
- emergency-braking cycles while moving and while standing (sums);
- planner time p50 / p99: the whole `plan()` call's wall clock per cycle (the log's
  solve_time), with the solver's share beside it (`solver_time_*`: the NLP solves alone); each
  the median over the variants of the per-variant percentile;

and one verdict line per target: 0 collisions; clearance while moving >= the planner's margin
(`vru_clearance`, 0.5 m) in every variant; time to pass p95 <= 30 s; 0 emergency cycles while
standing. Exit status (benchmarks/verdict.py): 0 once every verdict was reached, met or missed;
1 when one could not be (a variant failed to run). `--quick`: 2 variants.

    python benchmarks/bench_exp1_stress.py [--variants 50] [--jobs 2] [--seed 0] [--out runs/bench-exp1-stress] [--resume] [--quick] [--json FILE] [--planner-option KEY=VALUE ...]

`--resume` completes a batch directory that was interrupted (the finished variants are kept).
Wall-clock figures depend on the machine's load, printed with them.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from verdict import Verdicts, add_arguments  # noqa: E402

TTP_TARGET = 30.0
"""Time to pass, p95 over the variants, at most [s]."""


def _metrics(directory: Path) -> dict[int, dict]:
    """{variant: run.vru.EGO of its metrics.json} of the batch's kept runs."""
    out = {}
    for row in sorted((directory / "rows").glob("v*.json")):
        r = json.loads(row.read_text(encoding="utf-8"))
        if r.get("status") != "ok":
            out[int(r["variant"])] = None
            continue
        m = json.loads((Path(r["run_dir"]) / "metrics.json").read_text(encoding="utf-8"))
        out[int(r["variant"])] = m["run"]["vru"]["EGO"]
    return out


def _run_walls(directory: Path) -> list[float]:
    """Wall clock of each finished variant [s] (its row's wall_s)."""
    out = []
    for row in (directory / "rows").glob("v*.json"):
        w = json.loads(row.read_text(encoding="utf-8")).get("wall_s")
        if w is not None:
            out.append(float(w))
    return out


def _s(v: float) -> str:
    return "inf" if v >= 1e9 else f"{v:.1f} s"


def _median(values) -> float:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else float("nan")


def summary(per: dict[int, dict], margin: float, verdicts: Verdicts | None = None) -> list[str]:
    """The printed lines; each target's verdict into `verdicts`."""
    ok_runs = {i: m for i, m in per.items() if m is not None}
    failed = sorted(i for i, m in per.items() if m is None)
    coll = sum(int(m["collisions"]) for m in ok_runs.values())
    clear = {
        i: (m["min_dist_vru_moving"] if m["min_dist_vru_moving"] is not None else math.inf)
        for i, m in ok_runs.items()
    }
    worst = min(clear, key=clear.get) if clear else None
    ttp = np.array(
        [m["time_to_pass"] if m["time_to_pass"] is not None else math.inf for m in ok_runs.values()]
    )
    em_mov = sum(int(m["emergency_moving"] or 0) for m in ok_runs.values())
    em_std = sum(int(m["emergency_standing"] or 0) for m in ok_runs.values())
    below = sorted(i for i, c in clear.items() if c < margin)
    finite = np.where(np.isfinite(ttp), ttp, 1e9)  # a variant that never passed: above all
    pct = {q: float(np.percentile(finite, q, method="higher")) for q in (50, 95)}
    p95 = pct[95] if ttp.size else math.nan
    lines = [
        f"variants: {len(per)} ({len(failed)} failed to run{': ' + str(failed) if failed else ''})",
        f"collisions: {coll}",
        f"min VRU clearance while moving: {clear[worst]:.3f} m (variant {worst}); "
        f"variants below {margin:g} m: {len(below)} {below if below else ''}".rstrip(),
        f"time to pass: median {_s(pct[50])}, p95 {_s(p95)}, max {_s(float(np.max(finite)))}"
        f" (never passed: {sorted(i for i, m in ok_runs.items() if m['time_to_pass'] is None)})",
        f"emergency-braking cycles: {em_mov} while moving, {em_std} while standing",
        f"hold cycles (vru-hold, standing-hold): {sum(int(m['hold_cycles'] or 0) for m in ok_runs.values())}",
        "planner time = the whole plan() call's wall clock per cycle; solver = its NLP solves "
        "alone (medians over the variants of each variant's percentile):",
        f"  planner time p50 {_median(m['solve_time_p50'] for m in ok_runs.values()) * 1e3:.1f} ms, "
        f"p99 {_median(m['solve_time_p99'] for m in ok_runs.values()) * 1e3:.1f} ms; "
        f"solver p50 {_median(m['solver_time_p50'] for m in ok_runs.values()) * 1e3:.1f} ms, "
        f"p99 {_median(m['solver_time_p99'] for m in ok_runs.values()) * 1e3:.1f} ms",
    ]
    if verdicts is not None:
        v = verdicts
        v.check("collisions", "0", coll, "", coll == 0)
        worst_clear = clear[worst] if clear else math.nan
        v.check(
            "min VRU clearance while moving",
            f">= {margin:g} m in every variant",
            worst_clear,
            "m",
            not below,
            f"{len(below)} variants below",
        )
        v.check("time to pass p95", f"<= {TTP_TARGET:g} s", min(p95, 1e9), "s", p95 <= TTP_TARGET)
        v.check("emergency cycles while standing", "0", em_std, "", em_std == 0)
        if failed:
            v.unreached("every variant ran", "all", f"variants {failed} failed to run")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=50)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/bench-exp1-stress")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument(
        "--planner-option",
        action="append",
        metavar="KEY=VALUE",
        help="a ca-mpc option over the scenario's (VALUE as JSON: true, 0.5, ...); repeatable",
    )
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.variants = 2

    from cosim.batch.execute import LocalPool
    from cosim.batch.run import BatchConfig, run_batch
    from planners.ca_mpc.settings import CaMpcSettings

    options = {}
    for item in args.planner_option or ():
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--planner-option needs KEY=VALUE, got '{item}'")
        try:
            options[key] = json.loads(value)
        except json.JSONDecodeError:
            options[key] = value
    cfg = BatchConfig(
        scenario="urban-vru",
        planner_options=options,
        variants=args.variants,
        out=Path(args.out),
        seed=args.seed,
        space="stress",
        keep_runs=True,
        resume=args.resume,
    )
    load0 = os.getloadavg()
    wall0 = time.perf_counter()
    pool = LocalPool(args.jobs)
    try:
        run_batch(cfg, pool)
    finally:
        pool.close()
    wall = time.perf_counter() - wall0
    per = _metrics(Path(args.out))
    runs = _run_walls(Path(args.out))
    verdicts = Verdicts("bench_exp1_stress", planner_time=True)
    lines = summary(per, CaMpcSettings().vru_clearance, verdicts)
    print(
        f"bench_exp1_stress: urban-vru --space stress, {args.variants} variants (seed "
        f"{args.seed}), {args.jobs} jobs{f', planner options {options}' if options else ''}: wall {wall:.0f} s (per variant: median "
        f"{_median(runs):.0f} s, max {max(runs, default=float('nan')):.0f} s); load "
        f"{load0[0]:.2f} at start, {os.getloadavg()[0]:.2f} at end"
    )
    for line in lines:
        print(line)
    return verdicts.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
