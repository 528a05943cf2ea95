"""`cosim bench trajectories`: D4.2's Table 2 benchmark of the trajectory generators (EXP2)."""

from __future__ import annotations

import sys
from pathlib import Path

from ...errors import ScenarioError


def add_bench_parser(bench) -> None:
    q = bench.add_parser(
        "trajectories",
        help="EXP2 trajectory-generator benchmark (D4.2 Table 2)",
        description="Run the follower behind the leader in the roundabout with each "
        "trajectory generator at 8.3 m/s and write D4.2's Table 2 "
        "(CSV, markdown, plots).",
    )
    q.add_argument(
        "--duration", type=float, default=60.0, metavar="S", help="simulated time per generator [s]"
    )
    q.add_argument("--generators", metavar="A,B,...", help="generators to run (default: all)")
    q.add_argument("--out", default="runs", metavar="DIR", help="parent of the output directory")
    q.add_argument(
        "--golden", metavar="CSV", help="compare with a golden table (exit 1 on a difference)"
    )
    q.add_argument("--write-golden", metavar="CSV", help="write the table as a golden file")
    q.add_argument("--quiet", action="store_true", help="no progress bar")
    q.set_defaults(func=_cmd_bench_trajectories)


def _cmd_bench_trajectories(args) -> int:
    import pandas as pd
    from tqdm import tqdm

    from planners.trajgen.catalog import generator_names

    from ...rundir import run_directory
    from .bench_trajectories import compare_to_golden, markdown, run_benchmark, write_outputs

    names = (
        [n.strip() for n in args.generators.split(",")] if args.generators else generator_names()
    )
    unknown = [n for n in names if n not in generator_names()]
    if unknown:
        raise ScenarioError(
            f"unknown generator '{unknown[0]}'; valid generators: {', '.join(generator_names())}"
        )
    with run_directory(Path(args.out), "bench-trajectories") as holder:
        bar = tqdm(total=len(names), unit="generator", disable=args.quiet)
        table, runs = run_benchmark(
            names,
            duration=args.duration,
            progress=lambda n: (bar.set_postfix_str(n), bar.update(1)),
        )
        bar.close()
        write_outputs(table, runs, holder[0])
    print(markdown(table))
    print(f"benchmark directory: {holder[0]}")
    if args.write_golden:
        table.to_csv(args.write_golden, float_format="%.9g")
        print(f"wrote golden table {args.write_golden}")
    if args.golden:
        problems = compare_to_golden(table, pd.read_csv(args.golden, index_col=0))
        if problems:
            print(
                f"cosim: error: {len(problems)} differences to {args.golden}: {problems[0]}",
                file=sys.stderr,
            )
            return 1
        print(f"matches the golden table {args.golden}")
    return 0
