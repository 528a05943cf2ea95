"""The run's PNG: the map, the other road users' tracks, static objects, and each ego's path
coloured by speed."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed; set before pyplot is imported
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402

_CLASS_COLOURS = {"vehicle": "#4c72b0", "pedestrian": "#dd8452", "cyclist": "#55a868"}


def polygon_rings(geom) -> list[np.ndarray]:
    """The exterior rings [m] (n x 2) of every non-empty polygon part of a shapely geometry.

    Lane surfaces of real networks are not always one Polygon: a self-overlapping OSM lane
    shape buffers to a MultiPolygon, a zero-length lane to an empty polygon, a walking area
    made valid to a GeometryCollection. Each part is drawn; empty parts and slivers with fewer
    than 3 distinct vertices are skipped.
    """
    if geom is None or geom.is_empty:
        return []
    if hasattr(geom, "geoms"):  # Multi* and GeometryCollection
        return [r for g in geom.geoms for r in polygon_rings(g)]
    if geom.geom_type != "Polygon":
        return []  # a point or line left by make_valid has no surface to draw
    coords = np.asarray(geom.exterior.coords, dtype=float)[:, :2]
    return [coords] if len(coords) >= 4 else []


def plot_run(result, path: Path) -> None:
    """Write the run's overview plot to `path`."""
    log, traffic = result.log, result.traffic
    fig, ax = plt.subplots(figsize=(10, 8), dpi=120)
    road, walk = [], []
    for lane in result.network.lanes.values():
        (walk if lane.allowed <= {"pedestrian"} else road).extend(polygon_rings(lane.polygon))
    ax.add_collection(PolyCollection(walk, facecolors="#eeeeee", edgecolors="none", zorder=0))
    ax.add_collection(
        PolyCollection(road, facecolors="#cfcfcf", edgecolors="#b0b0b0", linewidths=0.3, zorder=1)
    )
    ego_ids = set(result.egos)
    if len(traffic):
        for cls, colour in _CLASS_COLOURS.items():
            seg = []
            for _, g in traffic[(traffic["cls"] == cls) & ~traffic["id"].isin(ego_ids)].groupby(
                "id"
            ):
                if len(g) > 1:
                    seg.append(g[["x", "y"]].to_numpy())
            if seg:
                ax.add_collection(
                    LineCollection(
                        seg,
                        colors=colour,
                        linewidths=0.7,
                        alpha=0.6,
                        zorder=2,
                        label=f"{cls} tracks",
                    )
                )
    for o in result.statics:
        if o.shape:
            xs, ys = zip(*o.shape)
            ax.fill(xs, ys, color="#7f7f7f", zorder=3)
        else:
            ax.plot(o.x, o.y, "o", color="#ff8c00", ms=3, zorder=3)
    for f in result.features.values():  # the features' own layers (e.g. map boundaries)
        f.overlay(ax)
    sc = None
    vmax = max(float(log["speed"].max()) if len(log) else 1.0, 1.0)
    for eid in ego_ids:
        g = log[log["ego"] == eid]
        if len(g):
            sc = ax.scatter(
                g["x"], g["y"], c=g["speed"], s=3, cmap="viridis", vmin=0.0, vmax=vmax, zorder=4
            )
            ax.annotate(eid, (g["x"].iloc[0], g["y"].iloc[0]), fontsize=8, zorder=5)
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="ego speed [m/s]", shrink=0.8)
    xmin, ymin, xmax, ymax = result.network.bounds
    ax.set_xlim(xmin - 5, xmax + 5)
    ax.set_ylim(ymin - 5, ymax + 5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(
        f"{result.scenario.name}: ego paths coloured by speed, seed {result.scenario.info.seed}"
    )
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
