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
    "solver_time_p50",
    "solver_time_p99",
    "solved_in_period",
    "perception_time_mean",
    "perception_time_max",
    "planner_links",
    "solver_status",
    "failed_cycles",
    "homotopy_chosen",
}
"""metrics.json keys that hold (or depend on) wall-clock measurements."""
from cosim.recorder import NONDETERMINISTIC_COLUMNS as WALL_CLOCK_COLUMNS  # noqa: E402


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


NUMERIC_PACKAGES = ("casadi", "numpy", "scipy", "shapely", "libsumo", "pandas")
"""The packages whose floating-point results the golden outputs depend on."""


def environment() -> dict[str, str]:
    """Python, machine and the versions of `NUMERIC_PACKAGES`: where the golden outputs hold."""
    import platform
    from importlib.metadata import version

    env = {"python": platform.python_version(), "machine": platform.machine()}
    env.update({pkg: version(pkg) for pkg in NUMERIC_PACKAGES})
    return env


def environment_note() -> str:
    """'' where this environment is the goldens' own, else which versions differ (for a failure)."""
    path = GOLDEN / "environment.json"
    if not path.exists():
        return "no tests/golden/scenarios/environment.json"
    made = json.loads(path.read_text())
    here = environment()
    moved = [f"{k} {made.get(k)} -> {v}" for k, v in here.items() if made.get(k) != v]
    if not moved:
        return ""
    return (
        "the goldens were made in another environment (" + ", ".join(moved) + "): bit-for-bit "
        "equality holds only where they were made; regenerate them with tests/golden_runs.py"
    )


def write_golden(name: str) -> None:
    GOLDEN.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        metrics, log = run_golden(name, Path(tmp))
    (GOLDEN / f"{name}.metrics.json").write_text(
        json.dumps(metrics, indent=1, sort_keys=True) + "\n"
    )
    log.to_parquet(GOLDEN / f"{name}.log.parquet", index=False)
    (GOLDEN / "environment.json").write_text(json.dumps(environment(), indent=1) + "\n")
    print(f"wrote {GOLDEN / name}.*: {len(log)} log rows")


if __name__ == "__main__":
    for n in sys.argv[1:] or list(DURATIONS):
        write_golden(n)
