"""Regression checks of a batch table against a baseline and per-metric thresholds.

`--baseline FILE` is either

- a previous batch's table (`results.parquet` or `results.csv`): each variant is compared with
  the baseline's row of the same index (the variant parameters must agree, else the baseline was
  drawn from another space or seed) under `DEFAULT_RULES`; or
- a thresholds file (TOML) with one table per metric, and optionally the baseline table it
  compares against (`baseline = "path"`, relative to the file)::

      baseline = "ref/results.parquet"
      [metrics.collisions]
      max = 0                  # absolute: at most 0
      [metrics.min_dist_vru]
      max_drop = 0.5           # may not fall more than 0.5 m below the baseline
      [metrics.a_lat_max]
      max_rise_pct = 10        # may not rise more than 10 % above the baseline

Rules per metric: `max`, `min` (absolute bounds), `max_rise`, `max_drop` (absolute change from
the baseline, in the metric's unit), `max_rise_pct`, `max_drop_pct` (relative change in % of
|baseline|). A rule that compares with the baseline is skipped (not failed) where the baseline
variant is missing or failed, or where the baseline value is NaN. A metric that a run could
not measure (NaN) passes when the baseline is NaN too and fails otherwise. A variant whose run
failed fails every rule.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import BatchError
from .table import all_metric_columns, read_table

RULE_KINDS = ("max", "min", "max_rise", "max_drop", "max_rise_pct", "max_drop_pct")

DEFAULT_RULES: dict[str, dict[str, float]] = {
    "collisions": {"max_rise": 0.0},
    "min_dist_vru": {"max_drop": 0.5},
    "min_dist": {"max_drop": 0.5},
    "a_lat_max": {"max_rise_pct": 10.0},
    "jerk_max": {"max_rise_pct": 25.0},
    "e_lat_max": {"max_rise": 0.2},
    "invalid_trajectories": {"max_rise": 0.0},
    "fallback_stops": {"max_rise": 0.0},
    "all_reached_goal": {"max_drop": 0.0},
}
"""Rules used when the baseline is a table alone: collisions must not appear, minimum distances
may not drop by more than 0.5 m, a_lat_max may not rise by more than 10 %, ..."""


@dataclass(frozen=True)
class Thresholds:
    """Rules per metric and the baseline table they compare with (if any)."""

    rules: dict[str, dict[str, float]]
    baseline: pd.DataFrame | None = None
    source: str = ""


def load_thresholds(path: Path) -> Thresholds:
    """A baseline table (parquet / CSV) with the default rules, or a thresholds TOML file."""
    path = Path(path)
    if not path.is_file():
        raise BatchError(f"baseline file '{path}' does not exist")
    if path.suffix in (".parquet", ".csv"):
        return Thresholds(DEFAULT_RULES, _read_baseline(path), str(path))
    if path.suffix != ".toml":
        raise BatchError(
            f"baseline '{path}': give a batch table (.parquet, .csv) or a thresholds file (.toml)"
        )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise BatchError(f"{path}: malformed TOML: {exc}") from None
    unknown = [k for k in data if k not in ("baseline", "metrics")]
    if unknown:
        raise BatchError(f"{path}: unknown key '{unknown[0]}'; allowed: baseline, metrics")
    metrics = data.get("metrics", {})
    if not isinstance(metrics, dict) or not metrics:
        raise BatchError(f"{path}: needs at least one [metrics.NAME] table")
    rules: dict[str, dict[str, float]] = {}
    for name, table in metrics.items():
        known = all_metric_columns()
        if name not in known:
            raise BatchError(f"{path}: unknown metric '{name}'; metrics: {', '.join(known)}")
        if not isinstance(table, dict) or not table:
            raise BatchError(
                f"{path} [metrics.{name}] must be a table of rules ({', '.join(RULE_KINDS)})"
            )
        for kind, value in table.items():
            if kind not in RULE_KINDS:
                raise BatchError(
                    f"{path} [metrics.{name}]: unknown rule '{kind}'; rules: "
                    f"{', '.join(RULE_KINDS)}"
                )
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                raise BatchError(f"{path} [metrics.{name}] {kind} must be a number, got {value!r}")
            if kind not in ("max", "min") and value < 0:
                raise BatchError(f"{path} [metrics.{name}] {kind} must be >= 0, got {value}")
        rules[name] = {k: float(v) for k, v in table.items()}
    baseline = None
    if "baseline" in data:
        if not isinstance(data["baseline"], str):
            raise BatchError(f"{path}: baseline must be a path string")
        bpath = (path.parent / data["baseline"]).resolve()
        if not bpath.is_file():
            raise BatchError(f"{path}: baseline table '{bpath}' does not exist")
        baseline = _read_baseline(bpath)
    needs = [f"{m}.{k}" for m, r in rules.items() for k in r if k not in ("max", "min")]
    if needs and baseline is None:
        raise BatchError(
            f"{path}: rule '{needs[0]}' compares with a baseline, but the file names "
            f'no baseline table (baseline = "results.parquet")'
        )
    return Thresholds(rules, baseline, str(path))


def _read_baseline(path: Path) -> pd.DataFrame:
    try:
        df = read_table(path)
    except Exception as exc:
        raise BatchError(f"baseline table '{path}' cannot be read: {exc}") from None
    missing = [c for c in ("variant", "status") if c not in df]
    if missing:
        raise BatchError(f"baseline table '{path}' has no '{missing[0]}' column: not a batch table")
    return df


def _check(kind: str, limit: float, v: float, b: float) -> tuple[bool | None, str]:
    """(passed or None when skipped, explanation)."""
    if kind == "max":
        return (v <= limit, f"{v:.6g} <= {limit:g}")
    if kind == "min":
        return (v >= limit, f"{v:.6g} >= {limit:g}")
    if not math.isfinite(b):
        return None, "no baseline value"
    if kind == "max_rise":
        return (v - b <= limit + 1e-12, f"{v:.6g} rose {v - b:+.6g} from {b:.6g} (max +{limit:g})")
    if kind == "max_drop":
        return (
            b - v <= limit + 1e-12,
            f"{v:.6g} changed {v - b:+.6g} from {b:.6g} (max -{limit:g})",
        )
    rel = (
        (v - b) / abs(b) * 100.0
        if b != 0.0
        else (0.0 if v == b else math.copysign(math.inf, v - b))
    )
    if kind == "max_rise_pct":
        return (
            rel <= limit + 1e-9,
            f"{v:.6g} changed {rel:+.3g} % from {b:.6g} (max +{limit:g} %)",
        )
    return (-rel <= limit + 1e-9, f"{v:.6g} changed {rel:+.3g} % from {b:.6g} (max -{limit:g} %)")


def check_baseline(
    thresholds: Thresholds, scenario: str, variants: dict[int, dict[str, float | int]]
) -> None:
    """Raise BatchError unless the baseline table is of `scenario` and holds, for every variant
    it shares with this batch, the same parameters ({index: params}): a baseline drawn with
    another seed or variant space is refused before anything runs."""
    base = thresholds.baseline
    if base is None:
        return
    if "scenario" in base and len(base) and set(base["scenario"]) != {scenario}:
        raise BatchError(
            f"baseline {thresholds.source} is a batch of "
            f"{', '.join(sorted(map(str, set(base['scenario']))))}, not {scenario}"
        )
    params = sorted({k for p in variants.values() for k in p})
    missing = [p for p in params if p not in base]
    if missing:
        raise BatchError(
            f"baseline {thresholds.source}: no column '{missing[0]}'; it was drawn "
            f"from another variant space"
        )
    for _, b in base.iterrows():
        i = int(b["variant"])
        if i not in variants:
            continue
        for p in params:
            if not np.isclose(float(b[p]), float(variants[i][p]), rtol=1e-12, atol=0.0):
                raise BatchError(
                    f"baseline {thresholds.source}: variant {i} has {p} = {b[p]!r}, "
                    f"this batch {variants[i][p]!r}; was it drawn with another "
                    f"--seed or variant space?"
                )


def compare(table: pd.DataFrame, thresholds: Thresholds, params: list[str]) -> pd.DataFrame:
    """One row per variant, metric and rule: value, baseline, rule, limit, passed, message.

    `passed` is True, False, or NaN for a rule skipped for want of a baseline value.
    """
    base = thresholds.baseline
    base_rows: dict[int, pd.Series] = {}
    if base is not None:
        check_baseline(
            thresholds,
            str(table["scenario"].iloc[0]) if len(table) else "",
            {int(r["variant"]): {p: r[p] for p in params} for _, r in table.iterrows()},
        )
        base_rows = {int(r["variant"]): r for _, r in base.iterrows()}
    out = []
    for _, row in table.iterrows():
        i = int(row["variant"])
        b = base_rows.get(i)
        ok_base = b is not None and b["status"] == "ok"
        for metric, rules in thresholds.rules.items():
            v = float(row[metric])
            bv = float(b[metric]) if ok_base and metric in b else math.nan
            for kind, limit in rules.items():
                if row["status"] != "ok":
                    passed, msg = False, f"run failed: {row['error']}"
                elif not math.isfinite(v):
                    relative = kind not in ("max", "min")
                    if (relative and (not ok_base or not math.isfinite(bv))) or (
                        not relative and (b is None or not math.isfinite(bv))
                    ):
                        passed, msg = True, "not measured (NaN), as in the baseline"
                    else:
                        passed, msg = False, "not measured (NaN)"
                elif kind not in ("max", "min") and not ok_base:
                    passed, msg = (
                        None,
                        (
                            "baseline variant failed"
                            if b is not None
                            else "variant not in the baseline"
                        ),
                    )
                else:
                    passed, msg = _check(kind, limit, v, bv)
                out.append(
                    {
                        "variant": i,
                        "metric": metric,
                        "rule": kind,
                        "limit": limit,
                        "value": v,
                        "baseline": bv,
                        "passed": np.nan if passed is None else bool(passed),
                        "message": msg,
                    }
                )
    df = pd.DataFrame(
        out,
        columns=["variant", "metric", "rule", "limit", "value", "baseline", "passed", "message"],
    )
    return df


def failures(checks: pd.DataFrame) -> pd.DataFrame:
    """The failed checks."""
    return checks[checks["passed"].astype(object).eq(False)]
