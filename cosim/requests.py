"""The `PlanRequest` of an ego at time t: its state, the reference window ahead, the road users
and static objects near it (ground truth), and the V2X messages it received since the last one.
Features may reshape it afterwards (`cosim.features.base.Feature.shape_request`)."""

from __future__ import annotations

import math

import numpy as np

from v2x.plan import EgoState, ObjectClass, ObjectState, PlanRequest, ReferenceWindow

from .agent import EgoAgent

WINDOW_BEHIND = 10.0
"""Reference window behind the ego in a PlanRequest [m]."""
WINDOW_AHEAD_TIME = 8.0
"""Reference window ahead of the ego: this many seconds at the target speed ... [s]."""
WINDOW_AHEAD_MIN = 60.0
"""... but at least this far [m]."""
WINDOW_DS = 1.0
"""Sample spacing of the reference window [m]."""
PERCEPTION_RANGE = 120.0
"""Objects within this distance of the ego go into its PlanRequest [m]."""


def reference_window(agent: EgoAgent) -> ReferenceWindow:
    """The ego's reference path from WINDOW_BEHIND behind it to the window's length ahead."""
    spec, ref = agent.spec, agent.ref
    ahead = max(WINDOW_AHEAD_TIME * spec.target_speed, WINDOW_AHEAD_MIN)
    s0 = max(agent.s - WINDOW_BEHIND, 0.0)
    s1 = min(agent.s + ahead, ref.length)
    if s1 - s0 < 2.0 * WINDOW_DS:
        s0 = max(s1 - 2.0 * WINDOW_DS, 0.0)
    w = ref.sample(s0, s1, WINDOW_DS)
    return ReferenceWindow(
        s=w["s"],
        x=w["x"],
        y=w["y"],
        heading=w["heading"],
        curvature=w["curvature"],
        b_left=w["b_left"],
        b_right=w["b_right"],
        speed_limit=w["speed_limit"],
        route_length=ref.length,
        crossings=[c for c in agent.crossings if c.s_out >= w["s"][0] and c.s_in <= w["s"][-1]],
    )


def nearby_objects(agent: EgoAgent, snap) -> tuple[ObjectState, ...]:
    """Road users and static objects within PERCEPTION_RANGE of the ego (ground truth)."""
    st, own = agent.plant.state, agent.spec.id
    a = snap.actors
    objects = []
    if a.ids:
        near = np.flatnonzero(np.hypot(a.x - st.x, a.y - st.y) < PERCEPTION_RANGE)
        for i in near:
            if a.ids[i] == own:
                continue
            objects.append(
                ObjectState(
                    id=a.ids[i],
                    cls=a.cls[i],
                    x=float(a.x[i]),
                    y=float(a.y[i]),
                    heading=float(a.heading[i]),
                    speed=float(a.speed[i]),
                    accel=float(a.accel[i]),
                    length=float(a.length[i]),
                    width=float(a.width[i]),
                )
            )
    for o in snap.statics:
        if math.hypot(o.x - st.x, o.y - st.y) < PERCEPTION_RANGE:
            if o.shape:
                xs, ys = zip(*o.shape)
                length, width = max(xs) - min(xs), max(ys) - min(ys)
            else:
                length = width = 2.0 * o.radius
            objects.append(
                ObjectState(
                    id=o.id,
                    cls=ObjectClass.STATIC,
                    x=o.x,
                    y=o.y,
                    heading=0.0,
                    speed=0.0,
                    accel=0.0,
                    length=length,
                    width=width,
                )
            )
    return tuple(objects)


def ego_state(agent: EgoAgent, vehicle) -> EgoState:
    """The ego's state and dimensions as its planner sees them."""
    st, p = agent.plant.state, vehicle
    return EgoState(
        x=st.x,
        y=st.y,
        heading=st.psi,
        speed=st.v,
        accel=st.a,
        steer=st.delta,
        length=p.length,
        width=p.width,
        wheelbase=p.wheelbase,
        rear_to_cog=p.l_r,
        cog_to_front=p.cog_to_front,
        yaw_rate=agent.plant.yaw_rate,
        lateral_speed=agent.plant.lateral_speed,
    )


def build_request(
    agent: EgoAgent, snap, t: float, scenario, run_id: str, deliveries: tuple
) -> PlanRequest:
    """The ego's next PlanRequest (its sequence number advances)."""
    req = PlanRequest(
        run=run_id,
        ego_id=agent.spec.id,
        seq=agent.seq,
        t=t,
        ego=ego_state(agent, scenario.vehicle),
        target_speed=agent.spec.target_speed,
        reference=reference_window(agent),
        objects=nearby_objects(agent, snap),
        friction=scenario.planner_friction,
        v2x=deliveries,
        map_version=0,
    )
    agent.seq += 1
    return req
