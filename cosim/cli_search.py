"""`cosim search`: find the worst variants of a scenario on one batch-table column (Optuna TPE,
seeded), and compare with random sampling at the same budget. The work is in `cosim.search`.
Exit status 0, or 2 (cli.EXIT_ERROR) on bad input with nothing written."""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def cmd_search(args) -> int:
    from .batch.errors import BatchError
    from .batch.execute import DaskCluster, LocalPool
    from .search import SearchConfig, check_search, run_search

    if args.jobs is not None and args.dask_scheduler is not None:
        raise BatchError("give either --jobs or --dask-scheduler, not both")
    name = Path(args.scenario).name
    out = Path(args.out) if args.out else Path("runs") / f"search-{name}-{args.objective}"
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    cfg = SearchConfig(
        scenario=args.scenario,
        objective=args.objective,
        budget=args.budget,
        out=out,
        space=args.space,
        seed=args.seed,
        jobs=jobs if not args.dask_scheduler else args.dask_parallel,
        top=args.top,
        random=not args.no_random,
        duration=args.duration,
    )
    check_search(cfg)  # bad input: one line, nothing written, no executor started
    executor = DaskCluster(args.dask_scheduler) if args.dask_scheduler else LocalPool(jobs)
    try:
        res = run_search(cfg, executor)
    finally:
        executor.close()
    side = "smallest" if res.minimise else "largest"
    for method in ("search", "random"):
        best = res.best_so_far(method)
        if best:
            print(f"{method}: {side} {args.objective} {best[-1]:.6g} after {len(best)} runs")
    print(f"worst variants: {', '.join(str(p) for p in res.worst) or 'none'}")
    print(f"report: {out / 'report.md'}; plot: {out / 'search.png'}")
    return 0


def add_parser(sub) -> None:
    """Add `cosim search` to the CLI's sub-parsers."""
    p = sub.add_parser(
        "search",
        help="search a scenario's variant space for its worst variants (Optuna)",
        description="Search the scenario's variant space (the one `cosim batch` draws from) "
        "with Optuna TPE for the variants worst on one batch-table column, run the same "
        "number of random draws beside it, and write OUT/report.md, OUT/search.png (best so "
        "far against runs), search.csv, random.csv and the worst variants as scenario folders "
        "(OUT/worst/*) that `cosim run FOLDER` reproduces.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name or folder")
    p.add_argument("--objective", required=True, metavar="NAME", help="a batch-table column")
    p.add_argument("--budget", type=int, required=True, metavar="N", help="runs per method")
    p.add_argument("--space", metavar="NAME", help="search [spaces.NAME] instead of [variants]")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampler and random draws")
    p.add_argument("--top", type=int, default=3, help="worst variants written as folders")
    p.add_argument("--duration", type=float, metavar="S", help="simulated time per run [s]")
    p.add_argument("--no-random", action="store_true", help="no random-sampling comparison")
    p.add_argument("--out", metavar="DIR", help="default: runs/search-SCENARIO-OBJECTIVE")
    p.add_argument("--jobs", type=int, metavar="K", help="simulations at a time (default: cores)")
    p.add_argument("--dask-scheduler", metavar="tcp://HOST:PORT", help="run on a Dask cluster")
    p.add_argument(
        "--dask-parallel",
        type=int,
        default=4,
        metavar="K",
        help="with --dask-scheduler: trials asked for at once",
    )
    p.set_defaults(func=cmd_search)
