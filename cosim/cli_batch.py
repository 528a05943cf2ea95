"""`cosim batch`: run N traffic variants of a scenario as a regression suite.

Parser set-up and handler; the work is in `cosim.batch`. Exit status: 0 when every variant ran
and no check failed, 1 on a regression or a failed run, 2 (cli.EXIT_ERROR) on bad input, 130 on
Ctrl-C (the finished variants are kept; `--resume` completes the batch).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

EXIT_REGRESSION = 1
EXIT_INTERRUPTED = 130


def _options(items: list[str] | None) -> dict[str, float | str]:
    """--planner-option KEY=VALUE: numbers as numbers (as batch.json records them), other
    values as text; each ego's planner types them by its settings (`planners.options`)."""
    from .batch.errors import BatchError

    out: dict[str, float | str] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise BatchError(f"--planner-option takes KEY=VALUE, got '{item}'")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            out[key.strip()] = value.strip()
    return out


def _default_out(scenario: str, seed: int, space: str | None = None) -> Path:
    p = Path(scenario)
    name = p.parent.name if p.suffix == ".toml" else p.name
    return Path("runs") / f"batch-{name}{'-' + space if space else ''}-s{seed}"


def cmd_batch(args) -> int:
    from tqdm import tqdm

    from .batch.errors import BatchError, BatchInterrupted
    from .batch.execute import DaskCluster, LocalPool
    from .batch.regression import check_baseline, compare, failures
    from .batch.report import write_junit, write_report
    from .batch.run import BatchConfig, plan_batch, run_batch

    if args.jobs is not None and args.dask_scheduler is not None:
        raise BatchError("give either --jobs or --dask-scheduler, not both")
    if args.retry_failed and not args.resume:
        raise BatchError("--retry-failed goes with --resume")
    if args.run_timeout is not None and not args.run_timeout > 0:
        raise BatchError(f"--run-timeout must be > 0 s, got {args.run_timeout:g}")
    if args.duration is not None and not args.duration > 0:
        raise BatchError(f"--duration must be > 0 s, got {args.duration:g}")
    thresholds = _thresholds(args)
    out = Path(args.out) if args.out else _default_out(args.scenario, args.seed, args.space)
    cfg = BatchConfig(
        scenario=args.scenario,
        variants=args.variants,
        out=out,
        seed=args.seed,
        space=args.space,
        duration=args.duration,
        planner=args.planner,
        planner_options=_options(args.planner_option),
        planners="process" if args.planner_processes else "in-process",
        keep_runs=args.keep_runs,
        resume=args.resume,
        retry_failed=args.retry_failed,
        timeout=args.run_timeout or 600.0,
    )
    if args.dry_run:
        return _dry_run(cfg)
    if thresholds is not None:  # a baseline of another seed or space: refused before running
        scen, variants, _ = plan_batch(cfg)
        check_baseline(thresholds, scen.name, {v.index: v.params for v in variants})
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    executor = (
        DaskCluster(args.dask_scheduler, timeout=args.dask_timeout)
        if args.dask_scheduler
        else LocalPool(jobs)
    )
    bars: list = []

    def progress(finished: int, failed: int, remaining: int) -> None:
        if not bars:
            bars.append(
                tqdm(
                    total=finished + remaining,
                    initial=finished,
                    unit="run",
                    desc=f"batch {out.name}",
                    disable=args.quiet,
                    dynamic_ncols=True,
                )
            )
        bar = bars[0]
        bar.set_postfix_str(
            f"finished {finished}, failed {failed}, remaining {remaining}", refresh=False
        )
        bar.update(finished - bar.n)

    try:
        result = run_batch(cfg, executor, progress=progress)
    except BatchInterrupted as exc:
        if bars:
            bars[0].close()
        print(f"cosim: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if bars:
            bars[0].close()
        executor.close()
    table, directory = result.table, result.directory
    params = _params(table)
    checks = None
    if thresholds is not None:
        checks = compare(table, thresholds, params)
        checks.to_csv(directory / "regression.csv", index=False)
    write_junit(
        table,
        checks,
        params,
        directory / "junit.xml",
        suite=str(table["scenario"].iloc[0]),
        timings=_timings(directory),
    )
    report = write_report(
        table,
        checks,
        params,
        directory,
        fmt=args.report,
        title=f"cosim batch: {table['scenario'].iloc[0]}",
        baseline=None if thresholds is None else thresholds.baseline,
        header={
            "scenario": table["scenario"].iloc[0],
            "seed": args.seed,
            "variant space": args.space or "variants",
            "executor": executor.description,
            "baseline": thresholds.source if thresholds else "none",
        },
        timings=_timings(directory),
    )
    n_fail_variants = 0 if checks is None else int(failures(checks)["variant"].nunique())
    print(
        f"{len(table)} variants ({result.ran} run now): {len(table) - result.failed} ok, "
        f"{result.failed} failed runs"
        + ("" if checks is None else f", {n_fail_variants} with regressions")
    )
    print(f"table: {directory / 'results.parquet'} (and .csv)")
    print(f"report: {report}; JUnit: {directory / 'junit.xml'}")
    if result.failed or n_fail_variants:
        if n_fail_variants:
            first = failures(checks).iloc[0]
            print(
                f"cosim: regression: variant {int(first['variant'])} {first['metric']} "
                f"{first['rule']}: {first['message']}",
                file=sys.stderr,
            )
        return EXIT_REGRESSION
    return 0


def default_thresholds(folder: Path, space: str | None) -> Path | None:
    """The thresholds file a scenario folder ships for `space`: `thresholds.<space>.toml`, else
    `thresholds.toml` (None when it ships neither)."""
    for name in ([f"thresholds.{space}.toml"] if space else []) + ["thresholds.toml"]:
        if (folder / name).is_file():
            return folder / name
    return None


def _thresholds(args):
    """--baseline, else the scenario's own thresholds file (unless --no-thresholds)."""
    from .batch.errors import BatchError
    from .batch.regression import load_thresholds
    from .batch.table import metric_columns
    from .scenario import load_scenario

    if args.baseline and args.no_thresholds:
        raise BatchError("give either --baseline or --no-thresholds, not both")
    scen = load_scenario(args.scenario)
    path = Path(args.baseline) if args.baseline else None
    if path is None and not args.no_thresholds:
        path = default_thresholds(scen.folder, args.space)
    if path is None:
        return None
    thresholds = load_thresholds(path)
    columns = metric_columns(scen.features)
    missing = [m for m in thresholds.rules if m not in columns]
    if missing:
        raise BatchError(
            f"{path}: metric '{missing[0]}' is not a column of {scen.name}'s table "
            f"(its features: {', '.join(scen.features) or 'none'})"
        )
    return thresholds


def _dry_run(cfg) -> int:
    """Check the batch and print its variants (CSV) without running anything."""
    import pandas as pd

    from .batch.run import plan_batch

    scen, variants, _ = plan_batch(cfg)
    df = pd.DataFrame([{"variant": v.index, **v.params} for v in variants])
    print(df.to_csv(index=False), end="")
    print(
        f"{len(variants)} variants of {scen.name} (seed {cfg.seed}); nothing was run",
        file=sys.stderr,
    )
    return 0


def _params(table) -> list[str]:
    """The variant parameter columns of a batch table."""
    from .batch.table import BASE_COLUMNS, all_metric_columns

    metrics = all_metric_columns()
    return [c for c in table.columns if c not in BASE_COLUMNS and c not in metrics]


def _timings(directory: Path):
    import pandas as pd

    path = directory / "timings.csv"
    return pd.read_csv(path) if path.is_file() else None


def add_parser(sub) -> None:
    """Add `cosim batch` to the CLI's sub-parsers."""
    p = sub.add_parser(
        "batch",
        help="run N traffic variants of a scenario as a regression suite",
        description="Draw N variants from the scenario's [variants] table (scenario.toml), run "
        "each as its own simulation in its own process, collect the metrics into "
        "OUT/results.parquet and .csv with the variant parameters as columns, and "
        "check them against a baseline (OUT/regression.csv, OUT/junit.xml, "
        "OUT/report.md). Exit 1 on a regression or a failed run.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="built-in scenario name (see `cosim scenarios`) or a folder with a scenario.toml",
    )
    p.add_argument("--variants", type=int, required=True, metavar="N", help="number of variants")
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="seed of the variant draws (variant i is the same in any batch size)",
    )
    p.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulated time per run [s] (default: the scenario's)",
    )
    p.add_argument(
        "--space",
        metavar="NAME",
        help="draw from the scenario's [spaces.NAME] instead of its [variants]",
    )
    p.add_argument("--out", metavar="DIR", help="batch directory (default: runs/batch-SCENARIO-sS)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="complete the batch in --out: run only the variants it has no result for",
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="with --resume: run the variants that failed again",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="check everything and print the variants (CSV) without running them",
    )
    g = p.add_argument_group("planners")
    g.add_argument("--planner", metavar="NAME", help="planner for every ego (see `cosim planners`)")
    g.add_argument(
        "--planner-option",
        action="append",
        metavar="KEY=VALUE",
        help="planner setting for every ego whose planner has it (repeatable)",
    )
    g.add_argument(
        "--planner-processes",
        action="store_true",
        help="one planner process per ego over Zenoh, as `cosim run` (default: "
        "planners inside each simulation's process)",
    )
    g = p.add_argument_group("execution")
    g.add_argument(
        "--jobs",
        type=int,
        metavar="K",
        help="simulations at a time on this machine (default: the number of cores)",
    )
    g.add_argument(
        "--dask-scheduler",
        metavar="tcp://HOST:PORT",
        help="run the variants on a Dask distributed cluster instead",
    )
    g.add_argument(
        "--dask-timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="how long to try to reach the scheduler [s]",
    )
    g.add_argument(
        "--run-timeout",
        type=float,
        metavar="S",
        help="wall-clock limit per run [s] (default: 600); a run over it is an error row",
    )
    g.add_argument(
        "--keep-runs",
        action="store_true",
        help="keep each variant's run directory (log, plot, ...) under OUT/runs/",
    )
    g = p.add_argument_group("regression")
    g.add_argument(
        "--baseline",
        metavar="FILE",
        help="a previous batch's results.parquet/.csv, or a thresholds .toml (default: the "
        "scenario folder's thresholds[.SPACE].toml, if it ships one)",
    )
    g.add_argument(
        "--no-thresholds",
        action="store_true",
        help="check against nothing, not even the scenario's own thresholds file",
    )
    g.add_argument("--report", choices=("md", "html"), default="md", help="report format")
    p.set_defaults(func=cmd_batch)
