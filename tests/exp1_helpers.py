"""Synthetic PlanRequests for the EXP1 planner tests (no SUMO): an arc or straight reference,
V2X deliveries of CPM objects, and a perfect-tracking closed loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from v2x.messages import Cpm, Delivery, PerceivedObject, StationType
from v2x.plan import Crossing, EgoState, ObjectClass, PlanRequest, ReferenceWindow

RSU = 900


def arc_reference(
    radius: float | None,
    length: float = 200.0,
    b_left: float = 1.6,
    b_right: float = 1.6,
    speed_limit: float = 13.9,
) -> ReferenceWindow:
    """Reference from (0, 0) heading east: a left arc of `radius` (None: straight), every metre."""
    s = np.arange(0.0, length + 1e-9, 1.0)
    if radius is None:
        x, y, h, k = s, np.zeros_like(s), np.zeros_like(s), np.zeros_like(s)
    else:
        h = s / radius
        x, y, k = radius * np.sin(h), radius * (1.0 - np.cos(h)), np.full_like(s, 1.0 / radius)
    n = s.size
    return ReferenceWindow(
        s=s,
        x=x,
        y=y,
        heading=h,
        curvature=k,
        b_left=np.full(n, b_left),
        b_right=np.full(n, b_right),
        speed_limit=np.full(n, speed_limit),
        route_length=1e4,
    )


def ego_state(x, y, heading, speed, accel=0.0, steer=0.0) -> EgoState:
    return EgoState(
        x=x,
        y=y,
        heading=heading,
        speed=speed,
        accel=accel,
        steer=steer,
        length=4.69,
        width=1.85,
        wheelbase=2.701,
        rear_to_cog=1.651,
        cog_to_front=1.95,
    )


def cpm(t: float, objects: list[tuple]) -> Delivery:
    """A roadside CPM at time t of objects (id, class, x, y, vx, vy, length, width)."""
    objs = tuple(
        PerceivedObject(
            object_id=i,
            measurement_delta_time=0.0,
            x=x,
            y=y,
            vx=vx,
            vy=vy,
            heading=math.atan2(vy, vx) if vx or vy else 0.0,
            length=ln,
            width=w,
            classification=c,
            pos_cov=(0.04, 0.04, 0.0),
        )
        for i, c, x, y, vx, vy, ln, w in objects
    )
    msg = Cpm(
        station_id=RSU,
        station_type=StationType.ROAD_SIDE_UNIT,
        generation_time=t,
        x=0.0,
        y=0.0,
        latitude=0.0,
        longitude=0.0,
        objects=objs,
    )
    return Delivery(message=msg, sender=RSU, t_sent=t, t_received=t)


def request(t, ego, ref, target_speed, v2x=(), seq=0) -> PlanRequest:
    return PlanRequest(
        run="test",
        ego_id="EGO",
        seq=seq,
        t=t,
        ego=ego,
        target_speed=target_speed,
        reference=ref,
        v2x=tuple(v2x),
    )


def closed_loop(planner, ref, ego, target_speed, n_cycles, objects_at=None, period=0.1):
    """Plan every `period` and move the ego exactly along its trajectory. objects_at(t) gives
    the CPM objects at time t (None: none). Returns (requests, trajectories, ego states)."""
    reqs, trajs, egos = [], [], [ego]
    t = 0.0
    for k in range(n_cycles):
        v2x = [cpm(t, objects_at(t))] if objects_at is not None else []
        req = request(t, ego, ref, target_speed, v2x, seq=k)
        traj = planner.plan(req)
        reqs.append(req)
        trajs.append(traj)
        t1 = t + period
        f = lambda arr: float(np.interp(t1, traj.t, arr))
        ego = ego_state(
            f(traj.x),
            f(traj.y),
            f(traj.heading),
            f(traj.speed),
            f(traj.accel),
            f(traj.controls["steer"]),
        )
        egos.append(ego)
        t = round(t1, 9)
    return reqs, trajs, egos


def walker_prediction(x, y, vx=0.0, vy=0.0, key=1, age=0.0):
    """The CA-MPC's prediction of a reported pedestrian (0.3 x 0.6 m, CPM station 900, object
    `key`) at (x, y) walking at (vx, vy), `age` [s] after her report (35 stages of 0.2 s)."""
    from planners.ca_mpc.predict import Track, predict
    from v2x.plan import ObjectClass

    tr = Track(
        key=("cpm", 900, key),
        cls=ObjectClass.PEDESTRIAN,
        t=0.0,
        x=x,
        y=y,
        vx=vx,
        vy=vy,
        length=0.3,
        width=0.6,
        var=(0.01, 0.0, 0.01),
    )
    return predict([tr], age, 35, 0.2, 0.15)[0]


def replan_with_switches(planner, requests, set_legacy) -> tuple[list, int]:
    """`planner`'s plans of `requests` with `set_legacy(True)` (the code before), switched back
    off whatever happens; also the number of cycles in which it yielded at a zebra."""
    got, stops = [], 0
    set_legacy(True)
    try:
        for r in requests:
            got.append(planner.plan(r))
            stops += planner.last_cycle.zebra is not None
    finally:
        set_legacy(False)
    return got, stops


def assert_same_plans(got, want) -> None:
    """Every trajectory of `got` equals `want`'s, array for array, with the same status."""
    for a, b in zip(got, want, strict=True):
        for name in ("t", "x", "y", "heading", "speed", "accel", "curvature"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert np.array_equal(a.controls["steer"], b.controls["steer"]) and a.status == b.status


def legacy_and_fast(switches, fn) -> tuple:
    """(fn() with the `LEGACY` paths of `switches` (a round's `planners.ca_mpc.switches`
    tuple), fn() with the fast ones); the switches are off again afterwards."""
    for m in switches:
        m.LEGACY = True
    try:
        old = fn()
    finally:
        for m in switches:
            m.LEGACY = False
    return old, fn()


def lost_walkers_near_two_crossings(seed: int) -> tuple:
    """(reference, tracks): `arc_reference` with two crossings (s 30-34 and 60-64 m) and 20
    seeded walkers' reports of ages 0-4 s on the pavements beside them, walking anywhere."""
    from planners.ca_mpc.predict import Track

    rng = np.random.default_rng(seed)
    crossings = tuple(
        Crossing(
            s_in=s0,
            s_out=s0 + 4.0,
            x=np.array([s0, s0 + 4.0, s0 + 4.0, s0]),
            y=np.array([-6.0, -6.0, 6.0, 6.0]),
        )
        for s0 in (30.0, 60.0)
    )
    ref = dataclasses.replace(arc_reference(None), crossings=crossings)
    tracks = []
    for i in range(20):
        x, y = rng.uniform(20.0, 70.0), rng.choice([-1, 1]) * rng.uniform(6.5, 12.0)
        v = rng.normal(size=2) * 1.3
        tracks.append(Track(("cpm", 1, i), ObjectClass.PEDESTRIAN, -rng.uniform(0, 4), x, y,
                            *v, 0.3, 0.6, (0.04, 0.0, 0.04)))  # fmt: skip
    return ref, tracks
