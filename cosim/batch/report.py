"""What a batch hands to people and CI: a JUnit XML, and a markdown or HTML report with the key
metrics' distributions (plots), the failed checks and the worst variants.

JUnit: one `<testsuite>` per batch, one `<testcase>` per variant (named by its index and
parameters); a failed run is an `<error>`, failed regression checks are one `<failure>` listing
them all. The report is built from blocks once and rendered as markdown or HTML.
"""

from __future__ import annotations

import html
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd

from .regression import failures
from .table import all_metric_columns, summary

KEY_METRICS: dict[str, Literal["high", "low"]] = {
    "collisions": "high",
    "min_dist_vru": "low",
    "min_dist": "low",
    "a_lat_max": "high",
    "jerk_max": "high",
    "e_lat_max": "high",
    "time_to_goal_max": "high",
    "fallback_stops": "high",
}
"""The core's metrics plotted and ranked in the report, with the direction that is worse."""


def key_metrics(table: pd.DataFrame) -> dict[str, Literal["high", "low"]]:
    """The core's key metrics and every feature column the table holds, with their worse side."""
    from ..features import FEATURES

    out = dict(KEY_METRICS)
    for name, f in FEATURES.items():
        for col in f.batch_columns:
            if f"{name}_{col}" in table:
                out[f"{name}_{col}"] = "low" if col in f.smaller_is_worse else "high"
    return out


WORST_N = 5


def _case_name(row: pd.Series, params: list[str]) -> str:
    vals = ", ".join(
        f"{p}={row[p]:.4g}" if isinstance(row[p], float) else f"{p}={row[p]}" for p in params
    )
    return f"v{int(row['variant']):05d} ({vals})" if vals else f"v{int(row['variant']):05d}"


def write_junit(
    table: pd.DataFrame,
    checks: pd.DataFrame | None,
    params: list[str],
    path: Path,
    suite: str,
    timings: pd.DataFrame | None = None,
) -> None:
    """JUnit XML: a test case per variant."""
    wall = {} if timings is None else dict(zip(timings["variant"], timings["wall_s"]))
    fails = failures(checks) if checks is not None else None
    n_err = int((table["status"] != "ok").sum())
    n_fail = 0
    cases = []
    for _, row in table.iterrows():
        i = int(row["variant"])
        case = ET.Element(
            "testcase",
            classname=f"cosim.batch.{suite}",
            name=_case_name(row, params),
            time=f"{wall.get(i, 0.0) if math.isfinite(wall.get(i, 0.0)) else 0.0:.3f}",
        )
        if row["status"] != "ok":
            e = ET.SubElement(case, "error", message=row["error"] or "run failed", type="RunError")
            e.text = row["error"]
        elif fails is not None:
            mine = fails[fails["variant"] == i]
            if len(mine):
                n_fail += 1
                lines = [f"{r.metric} {r.rule}: {r.message}" for r in mine.itertuples()]
                f = ET.SubElement(
                    case,
                    "failure",
                    message=lines[0] + (f" (+{len(lines) - 1} more)" if len(lines) > 1 else ""),
                    type="Regression",
                )
                f.text = "\n".join(lines)
        cases.append(case)
    total = sum(
        wall.get(int(i), 0.0) for i in table["variant"] if math.isfinite(wall.get(int(i), 0.0))
    )
    root = ET.Element(
        "testsuites",
        name="cosim batch",
        tests=str(len(cases)),
        failures=str(n_fail),
        errors=str(n_err),
        time=f"{total:.3f}",
    )
    ts = ET.SubElement(
        root,
        "testsuite",
        name=f"cosim.batch.{suite}",
        tests=str(len(cases)),
        failures=str(n_fail),
        errors=str(n_err),
        skipped="0",
        time=f"{total:.3f}",
    )
    ts.extend(cases)
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="UTF-8", xml_declaration=True)


def plot_distributions(table: pd.DataFrame, baseline: pd.DataFrame | None, path: Path) -> list[str]:
    """One histogram per key metric (this batch, and the baseline in outline); returns the
    metrics plotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = table[table["status"] == "ok"]
    metrics = [m for m in key_metrics(table) if np.isfinite(ok[m].to_numpy(dtype=float)).any()]
    if not metrics:
        return []
    cols = 3
    rows = math.ceil(len(metrics) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax, m in zip(axes.flat, metrics):
        v = ok[m].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        bv = None
        if baseline is not None and m in baseline:
            bv = baseline[baseline["status"] == "ok"][m].to_numpy(dtype=float)
            bv = bv[np.isfinite(bv)]
        both = np.concatenate([v, bv]) if bv is not None and bv.size else v
        lo, hi = float(both.min()), float(both.max())
        bins = np.linspace(lo, hi if hi > lo else lo + 1.0, 16)
        ax.hist(v, bins=bins, color="tab:blue", alpha=0.7, label="this batch")
        if bv is not None and bv.size:
            ax.hist(bv, bins=bins, histtype="step", color="k", linewidth=1.2, label="baseline")
        ax.set_title(m, fontsize=10)
        ax.set_xlabel(all_metric_columns()[m].rsplit("[", 1)[-1].rstrip("]"), fontsize=8)
        ax.tick_params(labelsize=8)
    for ax in list(axes.flat)[len(metrics) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return metrics


def _fmt(v) -> str:
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def worst_variants(table: pd.DataFrame, n: int = WORST_N) -> dict[str, pd.DataFrame]:
    """Per key metric that differs between variants, the `n` successful variants with the
    worst values."""
    ok = table[table["status"] == "ok"]
    out = {}
    for m, worse in key_metrics(table).items():
        v = ok[np.isfinite(ok[m].to_numpy(dtype=float))]
        if len(v) and v[m].nunique() > 1:
            out[m] = v.sort_values([m, "variant"], ascending=[worse == "low", True]).head(n)
    return out


def write_report(
    table: pd.DataFrame,
    checks: pd.DataFrame | None,
    params: list[str],
    out_dir: Path,
    *,
    title: str,
    fmt: Literal["md", "html"] = "md",
    baseline: pd.DataFrame | None = None,
    header: dict | None = None,
    timings: pd.DataFrame | None = None,
) -> Path:
    """report.md or report.html (with distributions.png) in `out_dir`; `timings` (timings.csv)
    adds the planners' compute over the variants."""
    out_dir = Path(out_dir)
    blocks: list[tuple[str, object]] = [("h1", title)]
    n_err = int((table["status"] != "ok").sum())
    info = dict(header or {})
    info.update({"variants": len(table), "succeeded": len(table) - n_err, "failed runs": n_err})
    if checks is not None:
        fails = failures(checks)
        info["variants with regressions"] = int(fails["variant"].nunique())
        info["checks failed / passed / skipped"] = (
            f"{len(fails)} / {int(checks['passed'].astype(object).eq(True).sum())} / "
            f"{int(checks['passed'].isna().sum())}"
        )
    blocks.append(
        ("table", pd.DataFrame({"": list(info), "value": [str(v) for v in info.values()]}))
    )
    plotted = plot_distributions(table, baseline, out_dir / "distributions.png")
    if plotted:
        blocks += [("h2", "Distributions"), ("img", "distributions.png")]
    s = summary(table)
    if len(s):
        s = s.reset_index().rename(columns={"index": "metric"})
        blocks += [("h2", "Metrics over the successful variants"), ("table", s)]
    if timings is not None and len(timings):
        blocks += [
            ("h2", "Planner compute (wall clock, not deterministic)"),
            ("table", _compute_summary(timings)),
        ]
    if checks is not None:
        fails = failures(checks)
        blocks.append(("h2", "Regressions"))
        if len(fails):
            per = fails.groupby("variant").size().sort_values(ascending=False, kind="stable")
            ranked = table.set_index("variant").loc[per.index[:WORST_N], params].reset_index()
            ranked.insert(1, "failed checks", per.iloc[:WORST_N].to_numpy())
            blocks += [
                ("p", "Variants with the most failed checks:"),
                ("table", ranked),
                (
                    "table",
                    fails[["variant", "metric", "rule", "limit", "value", "baseline", "message"]],
                ),
            ]
        else:
            blocks.append(("p", "No check failed."))
    if n_err:
        blocks += [
            ("h2", "Failed runs"),
            ("table", table[table["status"] != "ok"][["variant", *params, "error"]]),
        ]
    worst = worst_variants(table)
    keys = key_metrics(table)
    blocks.append(("h2", "Worst variants"))
    if not worst:
        blocks.append(("p", "The key metrics are the same in every variant."))
    for m, df in worst.items():
        blocks += [
            ("h3", f"{m} ({'lowest' if keys[m] == 'low' else 'highest'} first)"),
            ("table", df[["variant", *params, m]]),
        ]
    path = out_dir / f"report.{fmt}"
    path.write_text(_markdown(blocks) if fmt == "md" else _html(blocks, title), encoding="utf-8")
    return path


def _compute_summary(timings: pd.DataFrame) -> pd.DataFrame:
    """median / p99 / max over the variants of each timings.csv column (seconds as ms)."""
    rows = []
    for c in timings.columns:
        if c == "variant":
            continue
        v = timings[c].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        if not v.size:
            continue
        scale, unit = (
            (1e3, "ms") if c.startswith("solve_time") else (1.0, "s" if c == "wall_s" else "-")
        )
        rows.append(
            {
                "figure": f"{c} [{unit}]",
                "median": float(np.median(v)) * scale,
                "p99": float(np.percentile(v, 99)) * scale,
                "max": float(v.max()) * scale,
                "sum": float(v.sum()) * scale if unit == "-" else math.nan,
            }
        )
    return pd.DataFrame(rows)


def _markdown(blocks) -> str:
    out = []
    for kind, body in blocks:
        if kind in ("h1", "h2", "h3"):
            out.append(f"{'#' * int(kind[1])} {body}\n")
        elif kind == "p":
            out.append(f"{body}\n")
        elif kind == "img":
            out.append(f"![{body}]({body})\n")
        else:
            df: pd.DataFrame = body
            cells = [[_fmt(v).replace("|", "\\|") for v in r] for r in df.itertuples(index=False)]
            out.append("| " + " | ".join(map(str, df.columns)) + " |")
            out.append("|" + "---|" * len(df.columns))
            out += ["| " + " | ".join(r) + " |" for r in cells]
            out.append("")
    return "\n".join(out) + "\n"


def _html(blocks, title: str) -> str:
    out = [
        "<!DOCTYPE html>",
        "<html><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title>",
        "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;"
        "margin-bottom:1em}td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}"
        "th{background:#eee}</style></head><body>",
    ]
    for kind, body in blocks:
        if kind in ("h1", "h2", "h3"):
            out.append(f"<{kind}>{html.escape(str(body))}</{kind}>")
        elif kind == "p":
            out.append(f"<p>{html.escape(str(body))}</p>")
        elif kind == "img":
            out.append(f"<img src='{html.escape(str(body))}' alt='{html.escape(str(body))}'>")
        else:
            df: pd.DataFrame = body
            out.append(
                "<table><tr>"
                + "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
                + "</tr>"
            )
            for r in df.itertuples(index=False):
                out.append(
                    "<tr>" + "".join(f"<td>{html.escape(_fmt(v))}</td>" for v in r) + "</tr>"
                )
            out.append("</table>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"
