"""The batch table: one row per variant, the variant parameters and the run's metrics as columns:
the core's (`METRIC_COLUMNS`) and those of every feature the scenario turns on (`<name>_<column>`,
`cosim.features.base.Feature.batch_columns`).

Only quantities that are a pure function of (scenario, variant, seed, planner settings) are in
it, so the same batch gives the same table with 1 job, K jobs or a Dask cluster; wall-clock
figures (run time, planner solve times) go to `timings.csv` beside it. Rows are sorted by
variant index; every metric column is float64 (counts and flags as numbers, a metric a run
cannot measure -- e.g. min_dist_vru without VRUs -- as NaN).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable

import numpy as np
import pandas as pd

from .space import VariantSpace, key_spec

METRIC_COLUMNS: dict[str, str] = {
    "collisions": "ego collisions (SUMO's and footprint overlaps) [-]",
    "background_collisions": "collisions between SUMO road users [-]",
    "all_reached_goal": "1 when every ego reached the end of its route [-]",
    "sim_time": "simulated time [s]",
    "a_lat_max": "largest |lateral acceleration| of any ego [m/s^2]",
    "jerk_max": "largest |jerk| of any ego while moving [m/s^3]",
    "e_lat_max": "largest lateral error to the reference path [m]",
    "e_lat_avg": "mean over egos of the mean lateral error [m]",
    "min_dist": "smallest clearance of any ego to any road user [m]",
    "min_dist_vru": "smallest clearance of any ego to a VRU [m]",
    "time_to_goal_max": "longest time to goal over the egos that reached it [s]",
    "speed_avg": "mean ego speed [m/s]",
    "invalid_trajectories": "trajectories rejected by validation [-]",
    "fallback_stops": "fallback stops [-]",
    "fallback_steps": "steps driven on a fallback [-]",
    "v2x_loss_measured": "measured V2X loss [-]",
    "no_trajectories": "planner cycles answered with nothing (exception, failed solve) [-]",
    "infeasible_solves": "answers the planner marked failed (no feasible solve) [-]",
    "ttc_min": "smallest time to collision of any ego (footprints) [s]",
    "ttc_below_time": "longest time any ego spent under the TTC threshold [s]",
    "thw_min": "smallest time headway of any ego to its leader [s]",
    "drac_max": "largest deceleration rate to avoid a crash of any ego [m/s^2]",
    "decel_vru_max": "largest deceleration any ego needed to stop before the path of a VRU in "
    "conflict with it in time (predicted PET < 1.5 s); 9.81 (1 g, the bound) = unavoidable by "
    "braking [m/s^2]",
    "decel_vru_unavoidable_time": "longest time any ego spent in a VRU conflict it could not "
    "brake out of (decel_vru at its 9.81 bound) [s]",
    "pet_min": "smallest post-encroachment time of any ego at a conflict area [s]",
    "chance_outside_rate": "largest share of realised positions outside the region a planner "
    "believed it kept clear (its declared risk: metrics.json chance_audit) [-]",
    "chance_declared_risk": "the risk that planner declares (epsilon, 1 - p) [-]",
    "chance_samples": "predictions the chance-constraint audit checked, over the egos [-]",
    "chance_outside": "... of them outside the believed kept-clear region (pool a batch's "
    "rate as sum(chance_outside) / sum(chance_samples)) [-]",
    "missed_answers": "planner answers that missed their deadline [-]",
    "planner_down_cycles": "planner cycles with the planner down [-]",
}
"""The core's metric columns of the table, with their meaning and unit."""

SMALLER_IS_WORSE = frozenset(
    {"all_reached_goal", "min_dist", "min_dist_vru", "ttc_min", "thw_min", "pet_min"}
)
"""Core columns whose worse side is the smaller value (the rest: larger is worse)."""


def smaller_is_worse(column: str) -> bool:
    """Whether the table column's worse side is its smaller value (a feature's column by its
    feature's `smaller_is_worse`)."""
    from ..features import FEATURES

    if column in METRIC_COLUMNS:
        return column in SMALLER_IS_WORSE
    for name, f in FEATURES.items():
        if column.startswith(f"{name}_"):
            return column[len(name) + 1 :] in f.smaller_is_worse
    raise KeyError(column)


BASE_COLUMNS = ("variant", "scenario", "status", "error")
TIMING_COLUMNS = (
    "variant",
    "wall_s",
    "solve_time_p50",
    "solve_time_p99",
    "solve_time_max",
    "deadline_misses",
    "planner_down_cycles",
    "retries",
    "fallbacks",
)
"""timings.csv: the run's wall time [s] and its planners' compute (the worst ego's solve time
p50 / p99 / max [s]; deadline misses, cycles with the planner down, retries and fallbacks summed
over the egos; retries NaN where no planner counts them)."""


def feature_columns(name: str) -> dict[str, str]:
    """The batch columns of feature `name`, prefixed."""
    from ..features import FEATURES

    return {f"{name}_{c}": d for c, d in FEATURES[name].batch_columns.items()}


def metric_columns(features=()) -> dict[str, str]:
    """The table's metric columns for a scenario whose features are `features` (names)."""
    out = dict(METRIC_COLUMNS)
    for name in features:
        out.update(feature_columns(name))
    return out


def all_metric_columns() -> dict[str, str]:
    """Every metric column any scenario's table may hold (the core's and every feature's)."""
    from ..features import FEATURES

    return metric_columns(FEATURES)


def _num(v) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool):
        return 1.0 if v else 0.0
    return float(v)


PLANNER_FAULTS = (
    "no_trajectories",
    "invalid_trajectories",
    "missed_answers",
    "planner_down_cycles",
)
"""Run figures that are 0 when every planner answered every cycle with a valid trajectory (the
same names in a run's metrics.json `run` and in the table's row). A planner that raises every
cycle leaves its car standing under the co-simulator's fallback stop: 0 collisions and a large
clearance, which must not pass for a safe or benign run."""


def planner_faults(figures: dict) -> dict[str, int]:
    """The `PLANNER_FAULTS` above 0 of a run's figures (metrics.json's `run`, or a table row)."""
    out = {}
    for k in PLANNER_FAULTS:
        v = figures.get(k)
        if v is not None and v > 0:  # (NaN > 0 is False)
            out[k] = int(v)
    return out


def flatten_metrics(metrics: dict) -> dict[str, float]:
    """The table's metric columns from a run's metrics.json content."""
    run, egos = metrics["run"], metrics["egos"]

    def over(key, fn):
        vals = [m[key] for m in egos.values() if m.get(key) is not None]
        return fn(vals) if vals else None

    out = {
        k: _num(run.get(k))
        for k in (
            "collisions",
            "background_collisions",
            "all_reached_goal",
            "sim_time",
            "a_lat_max",
            "jerk_max",
            "e_lat_max",
            "min_dist",
            "min_dist_vru",
            "invalid_trajectories",
            "fallback_stops",
            "no_trajectories",
            "infeasible_solves",
            "ttc_min",
            "ttc_below_time",
            "thw_min",
            "drac_max",
            "decel_vru_max",
            "decel_vru_unavoidable_time",
            "pet_min",
            "chance_outside_rate",
        )
    }
    out["e_lat_avg"] = _num(over("e_lat_avg", lambda v: sum(v) / len(v)))
    out["time_to_goal_max"] = _num(over("time_to_goal", max))
    out["speed_avg"] = _num(over("speed_avg", lambda v: sum(v) / len(v)))
    out["fallback_steps"] = _num(over("fallback_steps", sum))
    out["v2x_loss_measured"] = _num((run.get("v2x") or {}).get("loss_measured"))
    out["missed_answers"] = _num(run.get("missed_answers"))
    out["planner_down_cycles"] = _num(run.get("planner_down_cycles"))
    audits = [m["chance_audit"] for m in egos.values() if m.get("chance_audit")]
    worst = max((a for a in audits if a["samples"]), key=lambda a: a["outside_rate"], default=None)
    out["chance_declared_risk"] = _num(worst["declared_risk"] if worst else None)
    out["chance_samples"] = _num(sum(a["samples"] for a in audits) if audits else None)
    out["chance_outside"] = _num(sum(a["outside"] for a in audits) if audits else None)
    from ..features import FEATURES

    for name, f in FEATURES.items():
        if run.get(name) is not None:
            for col, v in f.batch_row(run[name]).items():
                out[f"{name}_{col}"] = _num(v)
    return out


def wall_figures(metrics: dict) -> dict[str, float]:
    """Wall-clock and planner-compute figures of a run (not part of the deterministic table)."""
    egos = metrics["egos"].values()

    def over(key, fn):
        vals = [m[key] for m in egos if m.get(key) is not None]
        return float(fn(vals)) if vals else math.nan

    return {
        "solve_time_p50": over("solve_time_p50", max),
        "solve_time_p99": over("solve_time_p99", max),
        "solve_time_max": over("solve_time_max", max),
        "deadline_misses": over("deadline_misses", sum),
        "planner_down_cycles": over("planner_down_cycles", sum),
        "retries": over("retries", sum),
        "fallbacks": over("fallbacks", sum),
    }


def param_columns(space: VariantSpace) -> list[str]:
    return list(space.keys)


def build_table(rows: Iterable[dict], space: VariantSpace, features=()) -> pd.DataFrame:
    """The batch table from result rows (any order), sorted by variant; `features` names the
    scenario's features, whose columns follow the core's."""
    params = param_columns(space)
    columns = metric_columns(features)
    cols = [*BASE_COLUMNS, *params, *columns]
    rows = sorted(rows, key=lambda r: r["variant"])
    data = {c: [r.get(c) for r in rows] for c in cols}
    df = pd.DataFrame(
        {
            "variant": pd.Series(data["variant"], dtype="int64"),
            "scenario": pd.Series(data["scenario"], dtype="object"),
            "status": pd.Series(data["status"], dtype="object"),
            "error": pd.Series([e or "" for e in data["error"]], dtype="object"),
        }
    )
    for p in params:
        dtype = "int64" if key_spec(p).kind == "int" else "float64"
        df[p] = pd.Series(data[p], dtype=dtype)
    for m in columns:
        df[m] = pd.Series([_num(v) for v in data[m]], dtype="float64")
    return df


def timings_table(rows: Iterable[dict]) -> pd.DataFrame:
    rows = sorted(rows, key=lambda r: r["variant"])
    return pd.DataFrame(
        {
            c: pd.Series(
                [r.get(c, math.nan) if c != "variant" else r[c] for r in rows],
                dtype="int64" if c == "variant" else "float64",
            )
            for c in TIMING_COLUMNS
        }
    )


def write_table(df: pd.DataFrame, out: Path, stem: str = "results") -> tuple[Path, Path]:
    """Write `stem.parquet` and `stem.csv` (full float precision) into `out`."""
    out = Path(out)
    pq, csv = out / f"{stem}.parquet", out / f"{stem}.csv"
    tmp_pq, tmp_csv = out / f".{stem}.parquet.tmp", out / f".{stem}.csv.tmp"
    df.to_parquet(tmp_pq, index=False)
    df.to_csv(tmp_csv, index=False)
    tmp_pq.replace(pq)
    tmp_csv.replace(csv)
    return pq, csv


def read_table(path: Path) -> pd.DataFrame:
    """A batch table from parquet or CSV."""
    path = Path(path)
    if path.suffix == ".parquet":
        return pd.read_parquet(path)
    df = pd.read_csv(path, keep_default_na=False, na_values=[""])
    if "error" in df:
        df["error"] = df["error"].astype(object).where(df["error"].notna(), "").astype(str)
    for m in all_metric_columns():
        if m in df:
            df[m] = df[m].astype("float64")
    return df


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """min / median / p95 / max of each metric over the successful variants."""
    ok = df[df["status"] == "ok"]
    rows = {}
    for m in [c for c in all_metric_columns() if c in df]:
        v = ok[m].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        if v.size:
            rows[m] = {
                "n": v.size,
                "min": v.min(),
                "median": float(np.median(v)),
                "p95": float(np.percentile(v, 95)),
                "max": v.max(),
            }
    return pd.DataFrame.from_dict(rows, orient="index")
