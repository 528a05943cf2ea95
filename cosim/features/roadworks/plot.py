"""`roadworks.png` of an EXP4 run: the works area close up, with the true bollards, the confirmed
bollard tracks, the final map boundary of each source and each roadworks ego's path."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed; set before pyplot is imported
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_roadworks(result, stacks: dict, path: Path) -> None:
    """Write the close-up of the works for every ego with a roadworks stack to `path`."""
    fig, axes = plt.subplots(
        len(stacks), 1, figsize=(12, 3.2 * len(stacks)), dpi=120, squeeze=False
    )
    for ax, (eid, stack) in zip(axes[:, 0], stacks.items()):
        bx = np.array([o.x for o in stack.bollards])
        by = np.array([o.y for o in stack.bollards])
        ax.plot(bx, by, "o", color="#ff8c00", ms=4, label="bollards (truth)")
        tr = stack.pipeline.tracker
        if len(tr):
            p = tr.positions[tr.confirmed]
            ax.plot(p[:, 0], p[:, 1], "x", color="k", ms=4, label="confirmed tracks")
        for source, colour in (("denm", "#1f77b4"), ("camera", "#d62728")):
            upd = stack.map.latest.get(source)
            for b in upd.boundaries if upd is not None else ():
                ax.plot(
                    b.x,
                    b.y,
                    "-",
                    color=colour,
                    lw=1.2,
                    label=f"map v{upd.version} boundary ({source})",
                )
        g = result.log[result.log["ego"] == eid]
        ax.plot(g["x"], g["y"], "-", color="#2ca02c", lw=1.5, label=f"{eid} path")
        x0 = (bx.min() - 60.0) if bx.size else float(g["x"].min())
        x1 = (bx.max() + 80.0) if bx.size else float(g["x"].max())
        ax.set_xlim(x0, x1)
        ax.set_ylim(-4.5, 4.5)
        ax.axhline(0.0, color="#999999", lw=0.5, ls="--")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        m = stack.map
        ax.set_title(
            f"{result.scenario.name}, {eid}: {m.version} map versions "
            f"(perception {'on' if stack.settings.perception else 'off'}, "
            f"DENM {'on' if stack.settings.denm else 'off'})"
        )
        ax.legend(loc="upper left", fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def overlay_map_boundaries(ax, stacks: dict) -> None:
    """The final map boundary of each source and ego, on the run's overview plot."""
    for eid, stack in stacks.items():
        for source, colour in (("denm", "#1f77b4"), ("camera", "#d62728")):
            upd = stack.map.latest.get(source)
            for b in upd.boundaries if upd is not None else ():
                ax.plot(
                    b.x,
                    b.y,
                    "-",
                    color=colour,
                    lw=1.0,
                    zorder=3,
                    label=f"{eid}: map v{upd.version} boundary ({source})",
                )
