"""The per-run timeline plot (timeline.png): per ego, speed, acceleration, jerk, lateral error,
clearance and TTC over time, with the run's events marked as vertical lines (collisions red,
fallbacks and planner events orange, the rest grey)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed; set before pyplot is imported
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PANELS = (
    ("speed", "speed [m/s]"),
    ("a_lon", "accel. [m/s^2]"),
    ("jerk", "jerk [m/s^3]"),
    ("e_lat", "lat. error [m]"),
    ("d_nearest", "clearance [m]"),
    ("ttc", "TTC [s]"),
)
"""(log column, axis label) of each panel, top to bottom."""
CLEARANCE_CAP = 30.0
"""Clearances above this are drawn at it [m] (inf: nobody near)."""


def _event_colour(kind: str) -> str:
    if kind.startswith("collision"):
        return "tab:red"
    if kind.startswith("fallback") or kind in (
        "invalid-trajectory",
        "infeasible-solve",
        "missed-answer",
        "planner-down",
        "no-trajectory",
    ):
        return "tab:orange"
    return "0.6"


def plot_timeline(result, path: Path, ttc_threshold: float | None = None) -> None:
    """Write the timeline of every ego of `result` (a `RunResult`) to `path`."""
    log = result.log
    threshold = result.scenario.sim.ttc_threshold if ttc_threshold is None else ttc_threshold
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(10, 11), dpi=110, sharex=True)
    for eid, rows in log.groupby("ego", sort=True):
        t = rows["t"].to_numpy(dtype=float)
        for ax, (col, _) in zip(axes, PANELS):
            v = rows[col].to_numpy(dtype=float)
            if col == "d_nearest":
                v = np.minimum(v, CLEARANCE_CAP)
                d_vru = np.minimum(rows["d_vru"].to_numpy(dtype=float), CLEARANCE_CAP)
                ax.plot(t, d_vru, lw=0.8, ls="--", label=f"{eid} VRU")
            if col == "ttc":
                v = np.where(np.isfinite(v), v, np.nan)
            ax.plot(t, v, lw=1.0, label=str(eid))
    axes[-1].axhline(threshold, color="tab:red", lw=0.8, ls=":", label=f"{threshold:g} s")
    for ax, (_, label) in zip(axes, PANELS):
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
        for e in result.events:
            ax.axvline(e.t, color=_event_colour(e.kind), lw=0.6, alpha=0.6)
    axes[0].legend(fontsize=7, loc="upper right", ncol=4)
    axes[-2].legend(fontsize=7, loc="upper right", ncol=4)
    axes[-1].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    kinds = sorted({e.kind for e in result.events})
    fig.suptitle(
        f"{result.scenario.name}: timeline" + (f" (events: {', '.join(kinds)})" if kinds else ""),
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
