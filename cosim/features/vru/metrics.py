"""EXP1 scenario metrics (D4.2 section 2.4: safety, time efficiency, comfort), per ego, in
metrics.json under `run.vru`.

- `collisions` (must be 0) and `min_dist_vru`, the smallest footprint clearance to a pedestrian
  or cyclist [m];
- `time_to_pass` [s]: the time the ego took over the stretch from `[vru] pass_before` (30 m)
  before to `pass_after` (10 m) after the point of its route where it came closest to a VRU
  (None if the run ended before);
- `a_lon_max`, `a_lat_max` [m/s^2], `jerk_lon_max`, `jerk_lat_max` [m/s^3] while moving;
- `boundary_violations`: steps in which a footprint corner lay beyond the corridor b_l(s),
  b_r(s) of the reference path (`cosim.corridor`, the one definition the roadworks feature
  uses too), and `boundary_excess_max`, the largest excess [m];
- `zebra_stops`: stands (speed below `STAND_SPEED`) with the front bumper within `[vru]
  stop_zone` before a crossing of the route, or on it; `stripe_stand_steps`: steps of such
  stands with the front bumper past the crossing's near edge (by more than `STRIPE_TOLERANCE`)
  and the car not yet beyond it, i.e. standing on the stripes; `stop_margin_min` [m]: the
  smallest distance from the front bumper to the near edge over those stands (None: no stand);
- `cycles`, `solved_in_period` (share of planning cycles whose trajectory took at most the
  planner period, 0.1 s, to compute) and `solve_time_p50/p99/max` [s];
- `solver_status`: the solver statuses the planner counted (from its answers'
  `Trajectory.cycle`, in process or from a planner process);
- `min_dist_vru_moving` [m]: the smallest clearance to a VRU at the steps the ego moved (speed
  above `MOVING_SPEED`; None if it never came near one while moving);
- `emergency_moving`, `emergency_standing`: planner cycles answered with emergency braking
  while the ego moved / stood (its logged speed at the request time against `MOVING_SPEED`),
  `hold_cycles`: cycles the planner held the car for a VRU or stood without a feasible plan
  (the ca-mpc's events from its answers' `Trajectory.cycle`, in process or from a planner
  process; None for planners that report none);
- `solver_time_p50/p99` [s]: the solver's share of the planner time (`solve_time_*` are the
  whole `plan()` call's wall clock; from the answers' `Trajectory.cycle`).
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from ...corridor import corridor_excess, violations
from ...metrics import COLLISION_KINDS, JERK_MIN_SPEED

STAND_SPEED = 0.05
"""Below this speed the ego stands [m/s]."""
MOVING_SPEED = 0.1
"""Above this speed the ego moves (for the clearance and emergency figures) [m/s]."""
STRIPE_TOLERANCE = 0.05
"""A front bumper this far past a crossing's near edge still stands before the stripes [m]."""


def _num(x) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def _time_at(s: np.ndarray, t: np.ndarray, s_target: float) -> float | None:
    hit = np.flatnonzero(s >= s_target)
    return float(t[hit[0]]) if hit.size else None


def ego_vru_metrics(result, settings, ego_id: str) -> dict:
    agent = result.egos[ego_id]
    scen = result.scenario
    rows = result.log[result.log["ego"] == ego_id]
    dt = scen.sim.step_length
    counts = Counter(e.kind for e in result.events if e.ego == ego_id)
    m: dict = {"collisions": sum(counts[k] for k in COLLISION_KINDS)}
    if len(rows) == 0:
        return m
    t = rows["t"].to_numpy(float)
    s = rows["s"].to_numpy(float)
    d_vru = rows["d_vru"].to_numpy(float)
    m["min_dist_vru"] = _num(np.min(d_vru)) if np.any(np.isfinite(d_vru)) else None
    m["time_to_pass"] = None
    if np.any(np.isfinite(d_vru)):
        s_c = float(s[int(np.nanargmin(np.where(np.isfinite(d_vru), d_vru, np.nan)))])
        before, after = settings.pass_before, settings.pass_after
        t0 = _time_at(s, t, s_c - before) if s[0] < s_c - before else float(t[0])
        t1 = _time_at(s, t, s_c + after)
        if t0 is not None and t1 is not None:
            m["time_to_pass"] = t1 - t0
    speed = rows["speed"].to_numpy(float)
    moving = speed > JERK_MIN_SPEED
    moving = moving & np.concatenate(([False], moving[:-1]))
    a_lon = rows["a_lon"].to_numpy(float)
    a_lat = rows["a_lat"].to_numpy(float)
    jerk_lat = np.concatenate(([0.0], np.diff(a_lat) / dt))
    m["a_lon_max"] = float(np.max(np.abs(a_lon)))
    m["a_lat_max"] = float(np.max(np.abs(a_lat)))
    m["jerk_lon_max"] = (
        float(np.max(np.abs(rows["jerk"].to_numpy(float)[moving]))) if moving.any() else 0.0
    )
    m["jerk_lat_max"] = float(np.max(np.abs(jerk_lat[moving]))) if moving.any() else 0.0
    excess = corridor_excess(agent.ref, rows["x"], rows["y"], rows["heading"], scen.vehicle)
    m["boundary_violations"], m["boundary_excess_max"] = violations(excess)
    front = s + scen.vehicle.cog_to_front
    m.update(zebra_stops(front, speed, agent.crossings, scen.vehicle.length, settings.stop_zone))
    per = scen.sim.steps_per_plan
    solve = rows["solve_time"].to_numpy(float)[::per]
    m["cycles"] = int(solve.size)
    m["solved_in_period"] = float(np.mean(solve <= scen.sim.planner_period)) if solve.size else None
    m["solve_time_p50"] = float(np.percentile(solve, 50)) if solve.size else None
    m["solve_time_p99"] = float(np.percentile(solve, 99)) if solve.size else None
    m["solve_time_max"] = float(np.max(solve)) if solve.size else None
    stats = agent.reported  # the planner's figures from its answers (in process or not)
    m["solver_status"] = dict(sorted(stats.statuses.items())) if stats is not None else None
    if stats is not None and getattr(stats, "chosen", None):
        m["homotopy_chosen"] = dict(sorted(stats.chosen.items()))
    m.update(moving_figures(t, speed, d_vru, stats))
    m["failed_cycles"] = sum(
        1
        for e in result.events
        if e.ego == ego_id
        and e.kind in ("invalid-trajectory", "infeasible-solve", "no-trajectory")
        and "failure" in e.detail
    )
    return m


def moving_figures(t, speed, d_vru, stats) -> dict:
    """Clearance while moving, emergency cycles while moving / standing, hold cycles and the
    solver's share of the planner time (see the module docstring)."""
    moving = speed > MOVING_SPEED
    near = moving & np.isfinite(d_vru)
    out: dict = {"min_dist_vru_moving": float(np.min(d_vru[near])) if near.any() else None}
    events = getattr(stats, "events", None)
    if events is None:
        out.update(
            emergency_moving=None,
            emergency_standing=None,
            hold_cycles=None,
            solver_time_p50=None,
            solver_time_p99=None,
        )
        return out
    em = np.array([te for te, kind in events if kind == "emergency-braking"], dtype=float)
    if em.size and t.size:
        idx = np.clip(np.searchsorted(t, em - 1e-9), 0, t.size - 1)
        em_moving = speed[idx] > MOVING_SPEED
    else:
        em_moving = np.zeros(0, dtype=bool)
    out["emergency_moving"] = int(np.sum(em_moving))
    out["emergency_standing"] = int(np.sum(~em_moving))
    out["hold_cycles"] = sum(1 for _, kind in events if kind in ("vru-hold", "standing-hold"))
    solver = np.asarray(stats.solve_times, dtype=float)
    out["solver_time_p50"] = float(np.percentile(solver, 50)) if solver.size else None
    out["solver_time_p99"] = float(np.percentile(solver, 99)) if solver.size else None
    return out


def zebra_stops(front, speed, crossings, length: float, zone: float) -> dict:
    """Stands at the route's crossings: count, steps on the stripes, smallest margin [m]."""
    stand = speed < STAND_SPEED
    stops, on_stripes, margins = 0, 0, []
    for c in crossings:
        near = stand & (front >= c.s_in - zone) & (front - length < c.s_out)
        if not near.any():
            continue
        stops += int(np.sum(near & ~np.concatenate(([False], near[:-1]))))
        on_stripes += int(np.sum(near & (front > c.s_in + STRIPE_TOLERANCE)))
        margins.append(float(np.min(c.s_in - front[near])))
    return {
        "zebra_stops": stops,
        "stripe_stand_steps": on_stripes,
        "stop_margin_min": min(margins) if margins else None,
    }


def vru_metrics(result, settings) -> dict:
    """{ego id: metrics}."""
    return {eid: ego_vru_metrics(result, settings, eid) for eid in result.egos}
