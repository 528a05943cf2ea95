"""`cosim bench trajectories`: the EXP2 trajectory-generator benchmark (D4.2 section 3.3, Table 2).

The same set-up for every generator: `roundabout-platoon` without the background traffic, the
leader P1 drives its route at a fixed 8.3 m/s (lane-follow with the curve slow-down switched
off, so its motion is the same in every run), and the follower P2 -- starting behind it --
builds each 40 m trajectory with the generator on the leader's breadcrumb path, which it knows
only from P1's CAMs, at the same 8.3 m/s speed set-point; the shared PID controllers with the
seed's gains track it.

Table 2, per generator (readings of the seed where it is terse, all over the follower's run):

- a_lat_max, a_lat_avg: max and mean |lateral acceleration| of the follower [m/s^2];
- e_lat_*, e_ang_*: mean / max |lateral error| of the control point and |heading error| to the
  dynamic trajectory; e_*_cent: the same to the centre path (the lane centre of the route);
- e_avg, e_max: mean / max distance of the trajectories' points to the centre path [m];
- k_norm_max, k_norm_avg: max and mean |curvature| of the trajectories [1/m], the mean taken
  over arc length ("normalised" per metre of trajectory);
- ek_norm_max, ek_norm_avg: the same for |curvature - centre-path curvature at the same place|;
- t_avg, t_max: generator time per trajectory [s], from the request's arrival to the
  trajectory being ready (wall clock: not deterministic).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from hdmap.polyline import project_on_polyline
from planners.lane_follow import LaneFollowPlanner, LaneFollowSettings
from planners.platoon import Breadcrumbs
from planners.trajgen.base import Guide
from planners.trajgen.catalog import generator_names, make_generator
from planners.trajgen.planner import GeneratorPlanner, reference_guide
from v2x.plan import PlanRequest, Trajectory

from ...links import InProcessLink
from ...loop import CoSimulation
from ...scenario import Scenario, load_scenario

SPEED = 8.3
"""The seed's fixed speed set-point [m/s]."""
DISCOMFORT = 3.1
"""Lateral acceleration the seed cites as the start of 'very uncomfortable' [m/s^2]."""
TABLE_COLUMNS = (
    "a_lat_max",
    "a_lat_avg",
    "e_lat_avg",
    "e_ang_avg",
    "e_lat_avg_cent",
    "e_ang_avg_cent",
    "e_lat_max",
    "e_ang_max",
    "e_lat_max_cent",
    "e_ang_max_cent",
    "e_avg",
    "e_max",
    "k_norm_max",
    "k_norm_avg",
    "ek_norm_max",
    "ek_norm_avg",
    "t_avg",
    "t_max",
)
"""Table 2's rows, here columns, in the seed's order."""
TIMING_COLUMNS = ("t_avg", "t_max")


def bench_scenario(duration: float = 60.0) -> Scenario:
    """roundabout-platoon with the leader and one follower, no other traffic."""
    base = load_scenario("roundabout-platoon")
    p1, p2 = base.egos[0], base.egos[1]
    egos = (
        dataclasses.replace(p1, planner="bench-leader", target_speed=SPEED, depart_speed=SPEED),
        dataclasses.replace(p2, planner="bench-follower", target_speed=SPEED, depart_speed=SPEED),
    )
    info = dataclasses.replace(base.info, routes=(), duration=duration)
    features = {k: v for k, v in base.features.items() if k != "platoon"}
    return dataclasses.replace(base, info=info, egos=egos, features=features, rsus=())


class _Recorder:
    """Wraps the follower's planner and keeps every trajectory it produced."""

    def __init__(self, planner) -> None:
        self.planner = planner
        self.trajectories: list[Trajectory] = []

    def plan(self, req: PlanRequest) -> Trajectory:
        traj = self.planner.plan(req)
        self.trajectories.append(traj)
        return traj


def breadcrumb_guide() -> Callable[[PlanRequest], Guide]:
    """guide_fn for a GeneratorPlanner: the leader's breadcrumbs from its CAMs."""
    crumbs = Breadcrumbs()

    def guide(req: PlanRequest) -> Guide:
        crumbs.ingest(req)
        w = crumbs.window(req)
        return reference_guide(req) if w is None else Guide(w.x, w.y, w.b_left, w.b_right)

    return guide


def run_generator(name: str, scenario: Scenario):
    """One benchmark run: (RunResult, the follower's trajectories)."""
    leader = LaneFollowPlanner(LaneFollowSettings(a_lat_comfort=100.0))
    follower = _Recorder(
        GeneratorPlanner(make_generator(name), speed=SPEED, guide_fn=breadcrumb_guide())
    )
    links = {
        scenario.egos[0].id: InProcessLink(leader),
        scenario.egos[1].id: InProcessLink(follower),
    }
    res = CoSimulation(scenario, link_factory=lambda spec: links[spec.id]).run()
    return res, follower.trajectories


def table_row(res, trajectories: Sequence[Trajectory], follower: str) -> dict:
    """Table 2 of one run."""
    log = res.log[res.log.ego == follower]
    ref = res.egos[follower].ref
    absm = lambda c: (float(np.abs(log[c]).mean()), float(np.abs(log[c]).max()))
    row = {}
    row["a_lat_avg"], row["a_lat_max"] = absm("a_lat")
    row["e_lat_avg"], row["e_lat_max"] = absm("e_lat_traj")
    row["e_ang_avg"], row["e_ang_max"] = absm("e_ang_traj")
    row["e_lat_avg_cent"], row["e_lat_max_cent"] = absm("e_lat")
    row["e_ang_avg_cent"], row["e_ang_max_cent"] = absm("e_ang")
    ss = np.append(np.arange(0.0, ref.length, 0.5), ref.length)
    cx, cy = (np.asarray(a) for a in ref.position(ss))
    ck = np.asarray(ref.curvature(ss))
    dist, kmax, kavg, ekmax, ekavg, times = [], [], [], [], [], []
    for tr in trajectories:
        s, d = project_on_polyline(cx, cy, ss, tr.x, tr.y)
        inside = (s > 0.5) & (s < ref.length - 0.5)  # beyond the route's ends d is no offset
        dist.append(np.abs(d[inside]))
        seg = np.hypot(np.diff(tr.x), np.diff(tr.y))
        length = float(seg.sum())
        k = np.abs(tr.curvature)
        ek = np.abs(tr.curvature - np.interp(s, ss, ck))
        kmax.append(float(k.max()))
        ekmax.append(float(ek.max()))
        if length > 1e-6:
            mid = 0.5 * (k[1:] + k[:-1])
            emid = 0.5 * (ek[1:] + ek[:-1])
            kavg.append(float((mid * seg).sum() / length))
            ekavg.append(float((emid * seg).sum() / length))
        times.append(tr.solve_time)
    alld = np.concatenate(dist) if dist else np.zeros(1)
    row["e_avg"], row["e_max"] = float(alld.mean()), float(alld.max())
    row["k_norm_max"], row["k_norm_avg"] = max(kmax), float(np.mean(kavg))
    row["ek_norm_max"], row["ek_norm_avg"] = max(ekmax), float(np.mean(ekavg))
    row["t_avg"], row["t_max"] = float(np.mean(times)), float(np.max(times))
    return {k: row[k] for k in TABLE_COLUMNS}


def run_benchmark(
    names: Sequence[str] | None = None,
    duration: float = 60.0,
    progress: Callable[[str], None] | None = None,
):
    """Run every generator; return (table DataFrame indexed by generator, per-run data)."""
    scen = bench_scenario(duration)
    rows, runs = {}, {}
    for name in names or generator_names():
        res, trajs = run_generator(name, scen)
        follower = scen.egos[1].id
        row = table_row(res, trajs, follower)
        row["collisions"] = sum(1 for e in res.events if e.kind.startswith("collision"))
        row["invalid_trajectories"] = sum(1 for e in res.events if e.kind == "invalid-trajectory")
        row["below_discomfort"] = row["a_lat_max"] < DISCOMFORT
        rows[name] = row
        runs[name] = (res, trajs)
        if progress is not None:
            progress(name)
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "generator"
    return table, runs


def markdown(table: pd.DataFrame) -> str:
    """The table as markdown; generators below the 3.1 m/s^2 bound are marked."""
    cols = list(TABLE_COLUMNS)
    head = "| generator | " + " | ".join(cols) + " | a_lat < 3.1 |"
    sep = "|---" * (len(cols) + 2) + "|"
    lines = [head, sep]
    for name, r in table.iterrows():
        cells = [f"{r[c]:.4f}" if c not in TIMING_COLUMNS else f"{r[c] * 1e3:.2f} ms" for c in cols]
        lines.append(
            f"| {name} | " + " | ".join(cells) + f" | {'yes' if r['below_discomfort'] else 'no'} |"
        )
    return "\n".join(lines) + "\n"


def plots(table: pd.DataFrame, runs: dict, out: Path) -> None:
    """a_lat over time per generator, and the trajectories over the roundabout."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    fig, ax = plt.subplots(figsize=(10, 5), dpi=120)
    for name, (res, _) in runs.items():
        g = res.log[res.log.ego == "P2"]
        ax.plot(g["t"], g["a_lat"].abs(), lw=0.8, label=name)
    ax.axhline(DISCOMFORT, color="k", ls="--", lw=0.8, label="3.1 m/s^2 (seed's discomfort bound)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|a_lat| of the follower [m/s^2]")
    ax.legend(fontsize=6, ncol=3)
    fig.tight_layout()
    fig.savefig(out / "a_lat.png")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 8), dpi=120)
    net = next(iter(runs.values()))[0].network
    polys = [
        np.asarray(l.polygon.exterior.coords)
        for l in net.lanes.values()
        if not l.allowed <= {"pedestrian"}
    ]
    ax.add_collection(PolyCollection(polys, facecolors="#dddddd", edgecolors="none"))
    for name, (_, trajs) in runs.items():
        for tr in trajs[::20]:
            ax.plot(tr.x, tr.y, lw=0.6, alpha=0.8)
        ax.plot([], [], label=name)
    ax.set_xlim(150, 250)
    ax.set_ylim(150, 250)
    ax.set_aspect("equal")
    ax.set_title("follower trajectories (every 2 s) in the roundabout")
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "trajectories.png")
    plt.close(fig)


def write_outputs(table: pd.DataFrame, runs: dict, out: Path) -> None:
    table.to_csv(out / "table.csv", float_format="%.6g")
    (out / "table.md").write_text(markdown(table), encoding="utf-8")
    plots(table, runs, out)


def compare_to_golden(
    table: pd.DataFrame, golden: pd.DataFrame, rtol: float = 1e-3, atol: float = 1e-3
) -> list[str]:
    """Differences beyond tolerance, timing columns excluded (wall clock)."""
    problems = []
    cols = [c for c in TABLE_COLUMNS if c not in TIMING_COLUMNS]
    for name in golden.index:
        if name not in table.index:
            problems.append(f"{name}: missing")
            continue
        for c in cols:
            a, b = float(table.loc[name, c]), float(golden.loc[name, c])
            if not np.isclose(a, b, rtol=rtol, atol=atol):
                problems.append(f"{name}.{c}: {a:.6g} != golden {b:.6g}")
    return problems
