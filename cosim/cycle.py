"""The egos' step after planning: the controller's commands, the clearances and the log row at
time t, then the plant's integration over the step and the ego placed in SUMO
(`track_and_record_all`: every active ego, their measures in one pass; `track_and_record`: one)."""

from __future__ import annotations

import math

import numpy as np

from . import clearance as _clearance
from .agent import EgoAgent
from .control import wrap_angle
from .recorder import Recorder


def track_and_record_all(
    world, agents, snap, clearance, rec: Recorder, k: int, t: float, dt: float, emit
) -> None:
    """`track_and_record` of every ego in `agents`, in their order: the clearances and the
    criticality of all of them in one `ClearanceMonitor.assess_all` (`clearance.LEGACY`: one
    ego after the other, `measure` then `criticality`). The same rows, events and placements:
    an ego's commands and measures depend only on its own plant and the snapshot."""
    if _clearance.LEGACY:
        for agent in agents:
            track_and_record(world, agent, snap, clearance, rec, k, t, dt, emit)
        return
    commands = [a.controller.command(a.trajectory, a.plant.state, t, dt) for a in agents]
    poses = [_pose(a) for a in agents]
    measured = clearance.assess_all(t, poses, snap)
    for agent, command, pose, (clear, crit) in zip(agents, commands, poses, measured):
        _record_and_step(world, agent, snap, rec, k, t, dt, emit, command, pose[7], clear, crit)


def _pose(agent: EgoAgent) -> tuple:
    """(id, footprint centre x, y, heading, speed, length, width, front bumper) at time t."""
    plant = agent.plant
    st, p = plant.state, plant.params
    cx, cy = plant.footprint_centre()
    return (agent.spec.id, cx, cy, st.psi, st.v, p.length, p.width, plant.front_bumper())


def track_and_record(
    world, agent: EgoAgent, snap, clearance, rec: Recorder, k: int, t: float, dt: float, emit
) -> None:
    """Step `agent` from t to t + dt (step k); `emit(t, ego, kind, detail)` records collisions."""
    command = agent.controller.command(agent.trajectory, agent.plant.state, t, dt)
    pose = _pose(agent)
    if _clearance.LEGACY:
        ego, cx, cy, psi, v, length, width, front = pose
        clear = clearance.measure(ego, cx, cy, psi, length, width, snap)
        crit = clearance.criticality(ego, t, cx, cy, psi, v, length, width, front, snap)
    else:
        clear, crit = clearance.assess(pose[0], t, *pose[1:], snap)
    _record_and_step(world, agent, snap, rec, k, t, dt, emit, command, pose[7], clear, crit)


def _record_and_step(world, agent, snap, rec, k, t, dt, emit, command, front, clear, crit) -> None:
    """The log row at time t from the measures, then the plant over the step, placed in SUMO."""
    spec, plant = agent.spec, agent.plant
    st = plant.state
    accel, steer, err = command
    fx, fy = front
    for other, kind in clear.new_overlaps:
        emit(t, spec.id, "collision-overlap", f"{other} ({kind})")
    sumo_front = snap.ego_front.get(spec.id)
    offset = math.hypot(sumo_front[0] - fx, sumo_front[1] - fy) if sumo_front else math.nan
    (href,) = agent.ref.heading(np.array([agent.s]))
    jerk = (st.a - agent.prev_accel) / dt if k > 0 else 0.0
    agent.prev_accel = st.a
    rec.ego_row(
        t=t,
        ego=spec.id,
        x=st.x,
        y=st.y,
        heading=st.psi,
        speed=st.v,
        a_lon=st.a,
        a_lat=plant.lateral_accel,
        jerk=jerk,
        yaw_rate=plant.yaw_rate,
        steer=st.delta,
        beta=plant.beta,
        s=agent.s,
        e_lat=agent.d,
        e_ang=wrap_angle(st.psi - float(href)),
        e_lat_traj=err.e_lat,
        e_ang_traj=err.e_ang,
        v_ref=err.v_ref,
        d_nearest=clear.nearest,
        nearest=clear.nearest_id,
        d_vru=clear.vru,
        sumo_offset=offset,
        planner=agent.trajectory.planner_id,
        solve_time=agent.trajectory.solve_time,
        fallback=agent.on_fallback,
        ttc=crit.ttc,
        ttc_other=crit.ttc_other,
        thw=crit.thw,
        drac=crit.drac,
        decel_vru=crit.decel_vru,
    )
    plant.step(accel, steer, dt)
    fx, fy = plant.front_bumper()
    world.move_ego(spec.id, fx, fy, plant.state.psi, plant.state.v)


def set_legacy(on: bool) -> None:
    """Every loop-cost switch at once (issue 17; `LEGACY` of `cosim.clearance`, `.criticality`,
    `.control`, `.v2x_layer`): True runs the per-step code as it was before, False (the
    default) the shared and cached paths. Same logs either way; bench_scale and
    tests/test_loopcost.py compare the two."""
    from . import clearance, control, criticality, v2x_layer, world

    for m in (clearance, control, criticality, v2x_layer):
        m.LEGACY = on
    criticality.WATCH_ALL = on  # PET's occupancy in every conflict area (before route_watch)
    world.READ_BY_SUBSCRIPTION = on  # the road users' state by subscription (before getters)
