"""Falsification search against random sampling: on urban-vru and wet-evasion, the worst
objective found by `cosim search` (Optuna TPE, seeded) and by the batch's random draws after the
same number of runs, both in one run of the script.

Defaults are small enough for a few minutes on a shared 2-core machine (budget 6 per method,
2 jobs); the issue's comparison is `--budget 50`. Each scenario's searched space and objective:

- urban-vru, space `zebra` (the ego meets the zebra pedestrians), `ttc_min` (smaller is worse);
- wet-evasion, space `variants` (when and how fast the pedestrian steps out, friction),
  `min_dist_vru` (smaller is worse).

    python benchmarks/bench_search.py [--budget 6] [--jobs 2] [--seed 0] [--out DIR] [--quick] [--json FILE]

Prints one line per scenario and method (worst found, after how many runs) and writes each
search's directory (report.md, search.png, the worst variants' folders) under --out. Verdicts
(benchmarks/verdict.py), one per scenario: the search's worst at least as bad as random
sampling's at the same budget; not reached when a method measured nothing. `--quick`: budget 3.

Measured 2026-12-17 on the shared 2-core machine (seed 0, 2 jobs, in-process planners):

    budget  scenario     objective     search            random            wall
    6       urban-vru    ttc_min       1.268 s (run 2)   1.296 s (run 1)     61 s
    6       wet-evasion  min_dist_vru  0.9605 m (run 1)  1.017 m (run 1)    166 s
    20      urban-vru    ttc_min       1.052 s (run 9)   1.204 s (run 11)   271 s
    20      wet-evasion  min_dist_vru  0.1947 m (run 3)  0.00079 m (run 9)  679 s
    50      urban-vru    ttc_min       1.016 s (run 26)  1.146 s (run 27)   690 s
    50      wet-evasion  min_dist_vru  0 m (run 23)      0.00079 m (run 9) 2708 s

At 6 and 20 neither method dominates. At the issue's budget of 50 (one run of the script,
load 4-15 from other work) TPE finds the lower TTC on urban-vru and a touching pass on
wet-evasion (friction 0.31, the pedestrian 1.24x faster), and spends its runs where the
objective is bad: 32 of 50 urban-vru runs under 1.2 s TTC against 3 of 50 random ones, 3 of
50 wet-evasion runs within 0.1 m against 1.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from verdict import Verdicts, add_arguments  # noqa: E402

CASES = (("urban-vru", "zebra", "ttc_min"), ("wet-evasion", None, "min_dist_vru"))


def main(argv: list[str] | None = None) -> int:
    from cosim.batch.execute import LocalPool
    from cosim.search import SearchConfig, run_search

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=6, help="runs per method and scenario")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.budget = 3
    verdicts = Verdicts("bench_search")
    out = args.out or Path(tempfile.mkdtemp(prefix="bench-search-"))
    pool = LocalPool(args.jobs)
    print(f"budget {args.budget} runs per method, {args.jobs} jobs, seed {args.seed}; out {out}")
    print(f"{'scenario':<12} {'space':<9} {'objective':<13} {'method':<7} {'worst':>10} "
          f"{'at run':>6} {'wall s':>7}")  # fmt: skip
    for name, space, objective in CASES:
        cfg = SearchConfig(
            name, objective, args.budget, out / name, space=space, seed=args.seed, jobs=args.jobs
        )
        t0 = time.perf_counter()
        res = run_search(cfg, pool)
        wall = time.perf_counter() - t0
        worst = {}
        for method in ("search", "random"):
            best = res.best_so_far(method)
            worst[method] = best[-1] if best else math.nan
            at = next((i + 1 for i, b in enumerate(best) if b == best[-1]), 0)
            print(
                f"{name:<12} {space or 'variants':<9} {objective:<13} {method:<7} "
                f"{worst[method]:>10.4g} {at:>6} {wall:>7.0f}"
            )
        figure = f"{name} {objective}: worst found by the search"
        target = f"as bad as random's ({worst['random']:.4g}) at budget {args.budget}"
        if not all(math.isfinite(v) for v in worst.values()):
            verdicts.unreached(figure, target, "a method found no finite objective")
        else:
            a, b = worst["search"], worst["random"]
            verdicts.check(figure, target, a, "", a <= b if res.minimise else a >= b)
    return verdicts.finish(args.json)


if __name__ == "__main__":
    raise SystemExit(main())
