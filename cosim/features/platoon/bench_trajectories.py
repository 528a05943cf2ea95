"""`cosim bench trajectories`: the EXP2 trajectory-generator benchmark (D4.2 section 3.3, Table 2).

The same set-up for every generator: `roundabout-platoon` without the background traffic, the
leader P1 drives its route at a fixed 8.3 m/s (lane-follow with the curve slow-down switched
off, so its motion is the same in every run), and the follower P2 -- starting behind it --
builds each 40 m trajectory with the generator on the leader's breadcrumb path, which it knows
only from P1's CAMs, at the same 8.3 m/s speed set-point; the shared PID controllers with the
seed's gains track it.

Table 2, per generator (readings of the seed where it is terse, all over the follower's run):

- a_lat_max, a_lat_avg: max and mean |lateral acceleration| of the follower [m/s^2];
- e_lat_*, e_ang_*: mean / max |lateral error| and |heading error| to the dynamic trajectory,
  of the control point 2.5 m ahead of the rear axle (the seed's lateral PID point, the
  controller's own error); e_*_cent: the same to the centre path (the lane centre of the
  route), of the same control point (projected onto the centre path; its heading there).
  Beside the table: e_lat_*_cent_cog, the lateral error to the centre path of the centre of
  gravity (the log's `e_lat`, what this table showed before issue 20) [m, rad];
- e_avg, e_max: mean / max distance of the trajectories' points to the centre path [m];
- k_norm_max, k_norm_avg: max and mean |curvature| of the trajectories [1/m], the mean taken
  over arc length ("normalised" per metre of trajectory);
- ek_norm_max, ek_norm_avg: the same for |curvature - centre-path curvature at the same place|;
- t_avg, t_max: time per trajectory [s] over the seed's interval, from receiving the global
  trajectory until the dynamic one is published: here from the PlanRequest's arrival at the
  follower's planner (its CAMs, whose breadcrumbs are the global trajectory) to the
  Trajectory it returns to the link (breadcrumb window, generator, time parameterisation;
  the in-process link, so no wire time). Beside the table: t_gen_avg, t_gen_max, the generator
  alone (`generate()`, the Trajectory's solve_time). Wall clock: not deterministic.
"""

from __future__ import annotations

import dataclasses
import time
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
EXTRA_COLUMNS = ("e_lat_avg_cent_cog", "e_lat_max_cent_cog", "t_gen_avg", "t_gen_max")
"""Beside Table 2: the centre-path lateral error of the centre of gravity, and the generator's
own time."""
TIMING_COLUMNS = ("t_avg", "t_max", "t_gen_avg", "t_gen_max")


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
    """Wraps the follower's planner and keeps every trajectory it produced, with the wall-clock
    time from the request's arrival to the trajectory's return (`intervals`, s)."""

    def __init__(self, planner) -> None:
        self.planner = planner
        self.trajectories: list[Trajectory] = []
        self.intervals: list[float] = []

    def plan(self, req: PlanRequest) -> Trajectory:
        t0 = time.perf_counter()
        traj = self.planner.plan(req)
        self.intervals.append(time.perf_counter() - t0)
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
    """One benchmark run: (RunResult, the follower's trajectories, each one's interval from the
    request's arrival to its return [s])."""
    leader = LaneFollowPlanner(LaneFollowSettings(a_lat_comfort=100.0))
    follower = _Recorder(
        GeneratorPlanner(make_generator(name), speed=SPEED, guide_fn=breadcrumb_guide())
    )
    links = {
        scenario.egos[0].id: InProcessLink(leader),
        scenario.egos[1].id: InProcessLink(follower),
    }
    res = CoSimulation(scenario, link_factory=lambda spec: links[spec.id]).run()
    return res, follower.trajectories, follower.intervals


def centre_errors(res, follower: str, ss, cx, cy) -> tuple[np.ndarray, np.ndarray]:
    """(lateral [m], heading [rad]) error to the centre path, sampled at (ss, cx, cy), of the
    follower's control point (`[control] control_point` ahead of the rear axle, the point
    whose error to the trajectory the controller logs as `e_lat_traj`), at every log row."""
    log = res.log[res.log.ego == follower]
    ref = res.egos[follower].ref
    scen = res.scenario
    ahead = scen.control.control_point - scen.vehicle.l_r  # from the centre of gravity
    psi = np.asarray(log.heading, dtype=float)
    px = np.asarray(log.x, dtype=float) + ahead * np.cos(psi)
    py = np.asarray(log.y, dtype=float) + ahead * np.sin(psi)
    s_cog = np.asarray(log.s, dtype=float)
    s, d = np.empty(psi.size), np.empty(psi.size)
    for i in range(psi.size):  # near the centre of gravity's s: never onto another leg
        near = (ss >= s_cog[i] - 5.0) & (ss <= s_cog[i] + ahead + 5.0)
        if np.count_nonzero(near) < 2:
            near = np.ones(ss.size, dtype=bool)
        (s[i],), (d[i],) = project_on_polyline(
            cx[near], cy[near], ss[near], px[i : i + 1], py[i : i + 1]
        )
    e_ang = np.angle(np.exp(1j * (psi - np.asarray(ref.heading(s), dtype=float))))
    return d, e_ang


def table_row(
    res,
    trajectories: Sequence[Trajectory],
    follower: str,
    intervals: Sequence[float] | None = None,
) -> dict:
    """Table 2 of one run (TABLE_COLUMNS, then EXTRA_COLUMNS). `intervals`: each trajectory's
    time from the request's arrival to its return [s] (t_avg, t_max; without them those are
    the generator's time, as t_gen_*)."""
    log = res.log[res.log.ego == follower]
    ref = res.egos[follower].ref
    absm = lambda v: (float(np.abs(v).mean()), float(np.abs(v).max()))
    row = {}
    row["a_lat_avg"], row["a_lat_max"] = absm(log["a_lat"])
    row["e_lat_avg"], row["e_lat_max"] = absm(log["e_lat_traj"])
    row["e_ang_avg"], row["e_ang_max"] = absm(log["e_ang_traj"])
    ss = np.append(np.arange(0.0, ref.length, 0.5), ref.length)
    cx, cy = (np.asarray(a) for a in ref.position(ss))
    e_lat_cent, e_ang_cent = centre_errors(res, follower, ss, cx, cy)
    row["e_lat_avg_cent"], row["e_lat_max_cent"] = absm(e_lat_cent)
    row["e_ang_avg_cent"], row["e_ang_max_cent"] = absm(e_ang_cent)
    row["e_lat_avg_cent_cog"], row["e_lat_max_cent_cog"] = absm(log["e_lat"])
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
    row["t_gen_avg"], row["t_gen_max"] = float(np.mean(times)), float(np.max(times))
    spans = times if intervals is None else list(intervals)
    row["t_avg"], row["t_max"] = float(np.mean(spans)), float(np.max(spans))
    return {k: row[k] for k in TABLE_COLUMNS + EXTRA_COLUMNS}


def run_benchmark(
    names: Sequence[str] | None = None,
    duration: float = 60.0,
    progress: Callable[[str], None] | None = None,
):
    """Run every generator; return (table DataFrame indexed by generator, per-run data)."""
    scen = bench_scenario(duration)
    rows, runs = {}, {}
    for name in names or generator_names():
        res, trajs, intervals = run_generator(name, scen)
        follower = scen.egos[1].id
        row = table_row(res, trajs, follower, intervals)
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
    """The table as markdown (Table 2's columns, then EXTRA_COLUMNS); generators below the
    3.1 m/s^2 bound are marked."""
    cols = list(TABLE_COLUMNS) + [c for c in EXTRA_COLUMNS if c in table.columns]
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
    cols = [c for c in TABLE_COLUMNS + EXTRA_COLUMNS if c not in TIMING_COLUMNS]
    for name in golden.index:
        if name not in table.index:
            problems.append(f"{name}: missing")
            continue
        for c in cols:
            a, b = float(table.loc[name, c]), float(golden.loc[name, c])
            if not np.isclose(a, b, rtol=rtol, atol=atol):
                problems.append(f"{name}.{c}: {a:.6g} != golden {b:.6g}")
    return problems
