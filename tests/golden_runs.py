"""Golden outputs of the four built-in scenarios: what `tests/test_golden_runs.py` pins.

Each scenario runs in process at its own seed for `DURATIONS[name]` simulated seconds, long
enough to reach its experiment's event (the platoon split, the zebra, the bollards, the
pedestrian stepping out). The pinned files are `metrics.json` without its wall-clock figures and
`log.parquet` without its wall-clock columns.

Regenerate (after a change that moves a number on purpose; say which and why in the commit):

    python tests/golden_runs.py            # all four
    python tests/golden_runs.py urban-vru  # one
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

import pandas as pd

GOLDEN = Path(__file__).parent / "golden" / "scenarios"
DURATIONS = {"roundabout-platoon": 40.0, "urban-vru": 30.0, "roadworks": 20.0, "wet-evasion": 22.0}
WALL_CLOCK_KEYS = {
    "solve_time_avg",
    "solve_time_max",
    "solve_time_p50",
    "solve_time_p99",
    "solve_time_median",
    "solved_in_period",
    "perception_time_mean",
    "perception_time_max",
    "planner_links",
    "solver_status",
    "failed_cycles",
    "homotopy_chosen",
    "solver_time_p50",
    "solver_time_p99",
}
"""metrics.json keys that hold (or depend on) wall-clock measurements."""
WALL_CLOCK_COLUMNS = ("solve_time",)


def strip_wall_clock(obj):
    """`obj` (metrics.json content) without the wall-clock keys, floats rounded to 12 digits."""
    if isinstance(obj, dict):
        return {k: strip_wall_clock(v) for k, v in obj.items() if k not in WALL_CLOCK_KEYS}
    if isinstance(obj, list):
        return [strip_wall_clock(v) for v in obj]
    if isinstance(obj, float) and math.isfinite(obj):
        return float(f"{obj:.12g}")
    return obj


def run_golden(name: str, out: Path) -> tuple[dict, pd.DataFrame]:
    """(metrics without wall-clock keys, log without wall-clock columns) of one golden run."""
    from cosim.runner import run_scenario
    from cosim.scenario import load_scenario

    scen = load_scenario(name).with_overrides(duration=DURATIONS[name])
    _, result, metrics = run_scenario(scen, out, planners="in-process")
    log = result.log.drop(columns=list(WALL_CLOCK_COLUMNS))
    return strip_wall_clock(metrics), log.reset_index(drop=True)


def write_golden(name: str) -> None:
    GOLDEN.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        metrics, log = run_golden(name, Path(tmp))
    (GOLDEN / f"{name}.metrics.json").write_text(
        json.dumps(metrics, indent=1, sort_keys=True) + "\n"
    )
    log.to_parquet(GOLDEN / f"{name}.log.parquet", index=False)
    print(f"wrote {GOLDEN / name}.*: {len(log)} log rows")


if __name__ == "__main__":
    for n in sys.argv[1:] or list(DURATIONS):
        write_golden(n)
