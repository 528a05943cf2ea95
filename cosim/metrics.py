"""Run metrics (metrics.json): the seed's Table 2 quantities that a run can measure, safety
figures, planner compute and planner health, per ego and for the run as a whole; each feature
of the scenario adds its own section under `run.<name>` (`cosim.features`)."""

from __future__ import annotations

import math
from collections import Counter
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pandas only in annotations: importing the metrics costs no pandas
    import pandas as pd

METRIC_UNITS = {
    "a_lat_max": "m/s^2",
    "a_lat_avg": "m/s^2",
    "jerk_max": "m/s^3",
    "e_lat_avg": "m",
    "e_lat_max": "m",
    "e_ang_avg": "rad",
    "e_ang_max": "rad",
    "e_lat_traj_avg": "m",
    "e_lat_traj_max": "m",
    "e_ang_traj_avg": "rad",
    "e_ang_traj_max": "rad",
    "min_dist": "m",
    "min_dist_vru": "m",
    "time_to_goal": "s",
    "distance": "m",
    "speed_avg": "m/s",
    "solve_time_avg": "s",
    "solve_time_max": "s",
    "solve_time_p50": "s",
    "solve_time_p99": "s",
    "solver_time_p50": "s",
    "solver_time_p99": "s",
    "ttc_min": "s",
    "ttc_min_t": "s",
    "ttc_below_time": "s",
    "thw_min": "s",
    "drac_max": "m/s^2",
    "decel_vru_max": "m/s^2",
    "decel_vru_unavoidable_time": "s",
    "pet_min": "s",
    "vru_closest": "m (clearance), s (t)",
    "chance_audit": "- (rates and risks), counts",
}
"""Unit of each per-ego metric (dimensionless counts are not listed)."""

COLLISION_KINDS = ("collision-sumo", "collision-overlap")
JERK_MIN_SPEED = 0.5
"""jerk_max counts steps whose speed and previous speed are above this [m/s]."""


def _finite_or_none(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def answer_solve_times(rows: pd.DataFrame) -> np.ndarray:
    """One solve time per planner answer followed (the log repeats it on every step it is
    followed; the co-simulator's own stop trajectories are left out) [s]."""
    st = rows["solve_time"].to_numpy(dtype=float)
    planner = rows["planner"].to_numpy()
    if st.size == 0:
        return st
    new = np.concatenate(([True], (st[1:] != st[:-1]) | (planner[1:] != planner[:-1])))
    return st[new & (planner != "fallback-stop")]


def planner_compute(rows: pd.DataFrame, counts: Counter, link: dict | None, stats) -> dict:
    """Planner compute and link health of one ego: planner time p50 / p99 over its answers
    [s] (`solve_time_*`: the whole plan() wall time, request received to trajectory returned,
    as the log's `solve_time`), beside it the solver's share p50 / p99 [s] (`solver_time_*`,
    from the answers' `Trajectory.cycle`, in process and from planner processes alike; None for
    a planner that reports none), deadline misses (the link's count, lockstep and realtime alike) and
    cycles with the planner down (its `planner-down` events), retries (planners that count
    them), fallbacks."""
    st = answer_solve_times(rows)
    statuses = getattr(stats, "statuses", None) or {}
    solver = np.asarray(getattr(stats, "solve_times", None) or [], dtype=float)
    return {
        "solve_time_p50": float(np.percentile(st, 50)) if st.size else None,
        "solve_time_p99": float(np.percentile(st, 99)) if st.size else None,
        "solver_time_p50": float(np.percentile(solver, 50)) if solver.size else None,
        "solver_time_p99": float(np.percentile(solver, 99)) if solver.size else None,
        "deadline_misses": (link or {}).get("deadline_misses", 0),
        "planner_down_cycles": counts["planner-down"],
        "retries": sum(n for k, n in statuses.items() if k.startswith("retry")) if stats else None,
        "fallbacks": counts["fallback-stop"] + counts["fallback-last-valid"],
    }


def criticality_metrics(rows: pd.DataFrame, dt: float, threshold: float, monitor, ego: str):
    """Criticality of one ego (`cosim.criticality`): smallest TTC [s], when [s] and against
    whom, time with a TTC under `threshold` [s], smallest THW [s], largest DRAC and
    deceleration to stop before a VRU's path [m/s^2] (finite values; 0 without conflict),
    the time that deceleration was at its bound (unavoidable by braking) [s], smallest PET at a conflict area [s] with the area and the other road user, and the
    closest approach to each VRU (footprint clearance [m], time [s])."""
    m: dict = {}
    ttc = rows["ttc"].to_numpy(dtype=float) if len(rows) else np.empty(0)
    j = int(np.argmin(ttc)) if ttc.size else -1
    fin = j >= 0 and math.isfinite(ttc[j])
    m["ttc_min"] = float(ttc[j]) if fin else None
    m["ttc_min_t"] = float(rows["t"].iloc[j]) if fin else None
    m["ttc_min_other"] = str(rows["ttc_other"].iloc[j]) if fin else None
    m["ttc_below_time"] = float(np.count_nonzero(ttc < threshold) * dt)
    m["thw_min"] = _finite_or_none(rows["thw"].min()) if len(rows) else None
    for key, col in (("drac_max", "drac"), ("decel_vru_max", "decel_vru")):
        v = rows[col].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        m[key] = float(v.max()) if v.size else None
    from .criticality import DECEL_UNAVOIDABLE  # shapely: not on the CLI's early path

    unavoidable = rows["decel_vru"].to_numpy(dtype=float) >= DECEL_UNAVOIDABLE
    m["decel_vru_unavoidable_time"] = float(np.count_nonzero(unavoidable) * dt)
    pet, area, other = (math.inf, "", "") if monitor is None else monitor.occupancy.pet(ego)
    m["pet_min"] = _finite_or_none(pet)
    m["pet_area"] = area or None
    m["pet_other"] = other or None
    m["pet_unwatched"] = 0 if monitor is None else monitor.occupancy.late_entries(ego)
    closest = {} if monitor is None else monitor.vru_closest.get(ego, {})
    m["vru_closest"] = {
        v: {"clearance": float(d), "t": float(tt)} for v, (d, tt) in sorted(closest.items())
    }
    return m


def chance_metrics(ego, monitor) -> dict | None:
    """How often the realised positions of the road users near the ego fell outside the region
    its planner believed it kept clear, against the risk the planner declares
    (`cosim.chance_audit`; None: a planner that declares none, or not measured)."""
    return None if monitor is None else monitor.audit.result(ego.spec.id)


def _abs_stats(col: pd.Series) -> tuple[float | None, float | None]:
    v = np.abs(col.to_numpy(dtype=float))
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None, None
    return float(v.mean()), float(v.max())


def ego_metrics(
    log: pd.DataFrame,
    ego,
    events,
    dt: float,
    link: dict | None = None,
    monitor=None,
    ttc_threshold: float = 1.5,
) -> dict:
    """Metrics of one ego from its rows of the run log, its events, its link's counters and the
    run's clearance monitor (PET, closest approach per VRU; None: not measured)."""
    rows = log[log["ego"] == ego.spec.id]
    counts = Counter(e.kind for e in events if e.ego == ego.spec.id)
    m: dict = {}
    m["a_lat_avg"], m["a_lat_max"] = _abs_stats(rows["a_lat"])
    # while moving: the step in which a car comes to rest ends its braking at once (a jerk
    # spike of a_brake / dt that says nothing about comfort)
    moving = rows["speed"].to_numpy() > JERK_MIN_SPEED
    moving = moving & np.concatenate(([False], moving[:-1])) if moving.size else moving
    _, m["jerk_max"] = _abs_stats(rows["jerk"][moving])
    m["e_lat_avg"], m["e_lat_max"] = _abs_stats(rows["e_lat"])
    m["e_ang_avg"], m["e_ang_max"] = _abs_stats(rows["e_ang"])
    m["e_lat_traj_avg"], m["e_lat_traj_max"] = _abs_stats(rows["e_lat_traj"])
    m["e_ang_traj_avg"], m["e_ang_traj_max"] = _abs_stats(rows["e_ang_traj"])
    m["min_dist"] = _finite_or_none(rows["d_nearest"].min()) if len(rows) else None
    m["min_dist_vru"] = _finite_or_none(rows["d_vru"].min()) if len(rows) else None
    m["collisions"] = sum(counts[k] for k in COLLISION_KINDS)
    m["collisions_sumo"] = counts["collision-sumo"]
    m["collisions_overlap"] = counts["collision-overlap"]
    m["reached_goal"] = ego.t_goal is not None
    m["time_to_goal"] = (ego.t_goal - ego.t_depart) if ego.t_goal is not None else None
    m["distance"] = float(rows["speed"].sum() * dt) if len(rows) else 0.0
    m["speed_avg"] = float(rows["speed"].mean()) if len(rows) else None
    m["invalid_trajectories"] = counts["invalid-trajectory"]
    m["fallback_stops"] = counts["fallback-stop"]
    m["fallback_steps"] = int(rows["fallback"].sum()) if len(rows) else 0
    m["solve_time_avg"] = float(rows["solve_time"].mean()) if len(rows) else None
    m["solve_time_max"] = float(rows["solve_time"].max()) if len(rows) else None
    m["sumo_offset_max"] = _finite_or_none(rows["sumo_offset"].max()) if len(rows) else None
    m["planner"] = ego.spec.planner
    m.update(planner_compute(rows, counts, link, ego.reported))
    m["missed_answers"] = counts["missed-answer"]
    m["no_trajectories"] = counts["no-trajectory"]
    m["infeasible_solves"] = counts["infeasible-solve"]
    m.update(criticality_metrics(rows, dt, ttc_threshold, monitor, ego.spec.id))
    m["chance_audit"] = chance_metrics(ego, monitor)
    return m


def run_metrics(result) -> dict:
    """metrics.json of a run: {"run": {...}, "egos": {id: {...}}, "units": {...}}."""
    dt = result.scenario.sim.step_length
    egos = {
        eid: ego_metrics(
            result.log,
            ego,
            result.events,
            dt,
            result.links.get(eid),
            getattr(result, "clearance", None),
            result.scenario.sim.ttc_threshold,
        )
        for eid, ego in result.egos.items()
    }

    def agg(key, fn):
        vals = [m[key] for m in egos.values() if m[key] is not None]
        return fn(vals) if vals else None

    run = {
        "scenario": result.scenario.name,
        "seed": result.scenario.info.seed,
        "sim_time": result.t_end,
        "egos": len(egos),
        "collisions": sum(m["collisions"] for m in egos.values()),
        "background_collisions": result.background_collisions,
        "all_reached_goal": all(m["reached_goal"] for m in egos.values()),
        "a_lat_max": agg("a_lat_max", max),
        "jerk_max": agg("jerk_max", max),
        "e_lat_max": agg("e_lat_max", max),
        "min_dist": agg("min_dist", min),
        "min_dist_vru": agg("min_dist_vru", min),
        "invalid_trajectories": sum(m["invalid_trajectories"] for m in egos.values()),
        "fallback_stops": sum(m["fallback_stops"] for m in egos.values()),
        "missed_answers": sum(m["missed_answers"] for m in egos.values()),
        "planner_down_cycles": sum(m["planner_down_cycles"] for m in egos.values()),
        "no_trajectories": sum(m["no_trajectories"] for m in egos.values()),
        "infeasible_solves": sum(m["infeasible_solves"] for m in egos.values()),
        "ttc_min": agg("ttc_min", min),
        "ttc_below_time": agg("ttc_below_time", max),
        "thw_min": agg("thw_min", min),
        "drac_max": agg("drac_max", max),
        "decel_vru_max": agg("decel_vru_max", max),
        "decel_vru_unavoidable_time": agg("decel_vru_unavoidable_time", max),
        "pet_min": agg("pet_min", min),
        "chance_outside_rate": agg(
            "chance_audit",
            lambda v: max((a["outside_rate"] for a in v if a["samples"]), default=None),
        ),
    }
    run["v2x"] = result.v2x
    run["planner_links"] = result.links
    units = {"egos": METRIC_UNITS}
    for name, f in result.features.items():
        run[name] = f.metrics(result, egos)
        units[name] = dict(f.metric_units)
    return {"run": run, "egos": egos, "units": units}


def summary_table(metrics: dict) -> str:
    """A fixed-width table of the key per-ego metrics, for the terminal."""
    cols = [
        ("ego", "ego", "{}"),
        ("goal", "reached_goal", "{}"),
        ("t_goal s", "time_to_goal", "{:.1f}"),
        ("a_lat_max", "a_lat_max", "{:.2f}"),
        ("jerk_max", "jerk_max", "{:.1f}"),
        ("e_lat_max m", "e_lat_max", "{:.2f}"),
        ("min_dist m", "min_dist", "{:.2f}"),
        ("min_vru m", "min_dist_vru", "{:.2f}"),
        ("collisions", "collisions", "{}"),
        ("fallbacks", "fallback_stops", "{}"),
    ]
    rows = []
    for eid, m in metrics["egos"].items():
        row = []
        for _, key, fmt in cols:
            v = eid if key == "ego" else m[key]
            row.append(
                "-"
                if v is None
                else (("yes" if v else "no") if isinstance(v, bool) else fmt.format(v))
            )
        rows.append(row)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, (h, _, _) in enumerate(cols)]
    line = lambda cells: "  ".join(c.rjust(w) for c, w in zip(cells, widths))
    out = [line([h for h, _, _ in cols]), line(["-" * w for w in widths])]
    out += [line(r) for r in rows]
    run = metrics["run"]
    out.append("")
    out.append(
        f"simulated {run['sim_time']:.1f} s; collisions {run['collisions']} "
        f"(background {run['background_collisions']}); invalid trajectories "
        f"{run['invalid_trajectories']}, missed answers {run['missed_answers']}, cycles with "
        f"the planner down {run['planner_down_cycles']}"
    )
    if run.get("ttc_min") is not None:
        pet = "-" if run["pet_min"] is None else f"{run['pet_min']:.2f}"
        out.append(
            f"TTC min {run['ttc_min']:.2f} s, {run['ttc_below_time']:.2f} s under the "
            f"threshold; PET min {pet} s"
        )
    from .features import FEATURES

    for name in FEATURES:
        if run.get(name) is not None:
            line = FEATURES[name].summary(run[name])
            if line:
                out.append(line)
    return "\n".join(out)
