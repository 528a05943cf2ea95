"""What every benchmark shares: its verdict, the definition of planner time, `--quick` and
`--json FILE`.

A benchmark collects one `Verdicts` row per target (figure, target, measured, met) and ends with
`finish()`, which prints the rows, writes them to `--json FILE` for `benchmarks/run_all.py`, and
gives the exit status: 0 once every verdict was reached (met or missed), 1 when one could not be
reached (a candidate that never ran, a figure that could not be measured); the reason is printed.
Not a benchmark itself (no `bench_` prefix).
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

PLANNER_TIME = (
    "planner time = the whole plan() wall time, from receiving the request to returning the "
    "trajectory (the solver's share printed beside it); targets are judged on it"
)
"""The one definition of planner time: benchmarks judge on it, run metrics report it (the log's
`solve_time` column, measured by the caller of plan(): `cosim.links.InProcessLink`,
`planners.server.PlannerServer`)."""


@dataclass
class Row:
    figure: str
    target: str
    measured: float | None
    unit: str
    met: bool | None
    """None: the verdict could not be reached (see `note`)."""
    note: str = ""


def add_arguments(ap) -> None:
    """`--quick` (a small configuration for `run_all.py`) and `--json FILE`."""
    ap.add_argument(
        "--quick", action="store_true", help="a small configuration, as run_all.py runs it"
    )
    ap.add_argument("--json", default=None, help="write the verdict rows to this file")


class Verdicts:
    """The verdict rows of one benchmark run."""

    def __init__(self, name: str, planner_time: bool = False) -> None:
        self.name, self.planner_time = name, planner_time
        self.rows: list[Row] = []
        self.load0 = os.getloadavg()
        if planner_time:
            print(PLANNER_TIME)

    def check(
        self, figure: str, target: str, measured: float, unit: str, met: bool, note: str = ""
    ) -> bool:
        """Record a reached verdict; returns `met`."""
        self.rows.append(Row(figure, target, float(measured), unit, bool(met), note))
        return bool(met)

    def unreached(self, figure: str, target: str, why: str) -> None:
        """Record a verdict that could not be reached, and say why."""
        print(f"VERDICT NOT REACHED: {figure} ({target}): {why}")
        self.rows.append(Row(figure, target, None, "", None, why))

    def finish(self, json_path: str | None) -> int:
        """Print the verdicts, write `json_path`, and return the exit status."""
        print(f"\nverdicts of {self.name}:")
        for r in self.rows:
            got = "-" if r.measured is None else f"{r.measured:.4g} {r.unit}".strip()
            met = {True: "met", False: "MISSED", None: "NOT REACHED"}[r.met]
            print(f"  {r.figure}: {got} (target {r.target}): {met}")
        if not self.rows:
            print("  none: this run reached no verdict")
        failed = not self.rows or any(r.met is None for r in self.rows)
        if json_path:
            Path(json_path).write_text(
                json.dumps(
                    {
                        "benchmark": self.name,
                        "argv": sys.argv[1:],
                        "planner_time": PLANNER_TIME if self.planner_time else None,
                        "load_start": self.load0,
                        "load_end": os.getloadavg(),
                        "cores": os.cpu_count(),
                        "rows": [asdict(r) for r in self.rows],
                        "reached": not failed,
                    },
                    indent=1,
                )
                + "\n"
            )
        return 1 if failed else 0
