"""The built-in lane-follow planner on synthetic requests (no SUMO)."""

import math

import numpy as np
import pytest

from planners.lane_follow import LaneFollowPlanner
from planners.models import VehicleParams
from v2x.plan import EgoState, ObjectClass, ObjectState, PlanRequest, ReferenceWindow

P = VehicleParams()


def straight_window(length=200.0, kappa=0.0):
    s = np.arange(0.0, length + 0.5, 1.0)
    if kappa:
        R = 1.0 / kappa
        x, y = R * np.sin(s / R), R - R * np.cos(s / R)
        heading = s / R
    else:
        x, y, heading = s.copy(), np.zeros_like(s), np.zeros_like(s)
    n = s.size
    return ReferenceWindow(
        s=s,
        x=x,
        y=y,
        heading=heading,
        curvature=np.full(n, kappa),
        b_left=np.full(n, 1.6),
        b_right=np.full(n, 1.6),
        speed_limit=np.full(n, 13.9),
    )


def ego(x=0.0, y=0.0, v=8.3, heading=0.0):
    return EgoState(
        x=x,
        y=y,
        heading=heading,
        speed=v,
        accel=0.0,
        steer=0.0,
        length=P.length,
        width=P.width,
        wheelbase=P.wheelbase,
        rear_to_cog=P.l_r,
        cog_to_front=P.cog_to_front,
    )


def request(objects=(), e=None, window=None, target=8.3):
    return PlanRequest(
        run="t",
        ego_id="EGO",
        seq=0,
        t=10.0,
        ego=e or ego(),
        target_speed=target,
        reference=window or straight_window(),
        objects=tuple(objects),
    )


def obstacle(x, y=0.0, v=0.0, heading=0.0, cls=ObjectClass.VEHICLE, length=4.5, width=1.8, oid="o"):
    return ObjectState(
        id=oid, cls=cls, x=x, y=y, heading=heading, speed=v, accel=0.0, length=length, width=width
    )


def test_free_road_cruises_at_target_speed():
    traj = LaneFollowPlanner().plan(request())
    assert traj.t[0] == pytest.approx(10.0)
    assert traj.speed == pytest.approx(np.full(traj.t.size, 8.3), abs=1e-6)
    assert np.allclose(traj.y, 0.0)
    assert traj.x[-1] == pytest.approx(8.3 * 6.0, rel=1e-6)


def test_starts_on_the_ego_and_rejoins_the_reference():
    traj = LaneFollowPlanner().plan(request(e=ego(y=0.6)))
    assert traj.y[0] == pytest.approx(0.6)
    assert abs(traj.y[-1]) < 1e-6
    assert np.all(np.diff(traj.y) <= 1e-12)


def test_slows_for_tight_curve():
    kappa = 1.0 / 15.0
    traj = LaneFollowPlanner().plan(
        request(window=straight_window(kappa=kappa), target=13.9, e=ego(v=13.9))
    )
    v_comfort = math.sqrt(2.0 / kappa)
    assert traj.speed[-1] == pytest.approx(v_comfort, rel=0.05)


def test_stops_behind_a_standing_obstacle():
    traj = LaneFollowPlanner().plan(request(objects=[obstacle(x=30.0)]))
    front = traj.x + P.cog_to_front
    rear_of_obstacle = 30.0 - 2.25
    assert np.all(front < rear_of_obstacle)
    assert traj.speed[-1] < 1.0


def test_ignores_objects_in_the_next_lane_and_behind():
    objs = [obstacle(x=20.0, y=3.5, oid="side"), obstacle(x=-15.0, v=12.0, oid="behind")]
    traj = LaneFollowPlanner().plan(request(objects=objs))
    assert traj.speed.min() == pytest.approx(8.3, abs=1e-6)


def test_yields_to_a_pedestrian_about_to_cross():
    ped = obstacle(
        x=25.0,
        y=-3.0,
        v=1.3,
        heading=math.pi / 2,
        cls=ObjectClass.PEDESTRIAN,
        length=0.3,
        width=0.5,
        oid="ped",
    )
    traj = LaneFollowPlanner().plan(request(objects=[ped]))
    assert traj.speed.min() < 2.0
    assert np.all(traj.x + P.cog_to_front < 25.0)


def test_follows_a_slower_leader():
    traj = LaneFollowPlanner().plan(request(objects=[obstacle(x=25.0, v=5.0)]))
    assert traj.speed[-1] < 6.5
