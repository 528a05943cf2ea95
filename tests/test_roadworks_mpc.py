"""`roadworks-mpc`: the dynamic lane and the MPC within the map's corridor (real CasADi solves)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.registry import make_planner
from planners.roadworks_mpc import (
    DynamicLaneSettings,
    RoadworksMpcPlanner,
    lane_offset,
    needed_offset,
)
from v2x.plan import EgoState, PlanRequest, ReferenceWindow

W = 1.85


def window(s0: float, closure=None) -> ReferenceWindow:
    """A straight reference along y = -1.75 (lane 0), the carriageway's bounds, and optionally
    a right boundary (s_a, s_b, d_closed), d_closed its offset from the reference, that tapers
    in from the road edge (offset -1.75, y = -3.5) over 30 m."""
    s = np.arange(s0, s0 + 120.0, 1.0)
    br = np.full(s.size, 1.75)
    if closure is not None:
        a, b, d = closure
        edge = np.interp(
            s, [a - 30.0, a, b, b + 30.0], [-1.75, d, d, -1.75], left=-1.75, right=-1.75
        )
        br = np.minimum(br, -edge)
    return ReferenceWindow(
        s=s,
        x=s,
        y=np.full(s.size, -1.75),
        heading=np.zeros(s.size),
        curvature=np.zeros(s.size),
        b_left=np.full(s.size, 5.25),
        b_right=br,
        speed_limit=np.full(s.size, 13.89),
        route_length=600.0,
    )


def req(x, y, seq, closure=None, heading=0.0):
    ego = EgoState(
        x=x,
        y=y,
        heading=heading,
        speed=13.89,
        accel=0.0,
        steer=0.0,
        length=4.69,
        width=W,
        wheelbase=2.701,
        rear_to_cog=1.651,
        cog_to_front=1.95,
    )
    return PlanRequest(
        run="t",
        ego_id="EGO",
        seq=seq,
        t=0.1 * seq,
        ego=ego,
        target_speed=13.89,
        reference=window(max(x - 10.0, 0.0), closure),
        map_version=1,
    )


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1.0, 6.0), min_size=5, max_size=40), st.floats(10.0, 80.0))
def test_lane_shift_envelope_covers_every_need_and_never_overshoots(b_right, ramp):
    s = np.arange(len(b_right), dtype=float)
    br = np.array(b_right)
    bl = np.full(s.size, 5.25)
    need = needed_offset(bl, br, 1.75)
    o = lane_offset(s, s, need, ramp)
    assert np.all(o >= np.maximum(need, 0.0) - 1e-12)
    assert np.max(o) <= max(np.max(need), 0.0) + 1e-12
    assert np.all(np.abs(np.diff(o)) <= 1.5 * max(np.max(np.abs(need)), 1e-9) / ramp + 1e-9)


def test_needed_offset_keeps_half_a_lane_from_a_boundary_that_cuts_in():
    need = needed_offset(np.array([5.25, 6.0, 5.25, 1.0]), np.array([1.75, -1.9, -1.9, 1.0]), 1.75)
    assert need[0] == 0.0 and need[1] == pytest.approx(1.75 + 1.9)
    # a corridor narrower than a lane: its middle
    assert need[2] == pytest.approx(0.5 * (5.25 + 1.9)) and need[3] == 0.0


def test_registered_with_its_options():
    p = make_planner("roadworks-mpc", {"shift_time": 3.0, "safety": 0.3})
    assert isinstance(p, RoadworksMpcPlanner) and p.lane_settings.shift_time == 3.0


@pytest.mark.slow
def test_closed_loop_on_plans_stays_in_the_corridor_and_returns():
    """Follow each plan for 0.1 s (its own path) past a closure of lane 0 at s = 100..200 m
    (boundary 0.2 m left of the lane marking): the planned reference point keeps half the ego's
    width plus the safety margin inside the corridor, the ego moves over and comes back."""
    planner = RoadworksMpcPlanner()
    closure = (100.0, 200.0, 1.95)  # y = 0.2: 0.2 m left of the lane marking
    x, y, heading = 0.0, -1.75, 0.0
    ys, margins = [], []
    for k in range(200):
        r = req(x, y, k, closure, heading)
        traj = planner.plan(r)
        assert traj.status.value == "ok"
        ref = r.reference
        d = traj.y + 1.75
        br = np.interp(traj.x, ref.s, ref.b_right)
        margins.append(np.min(d + br))  # reference point to the right boundary
        x, y, heading = float(traj.x[1]), float(traj.y[1]), float(traj.heading[1])
        ys.append((x, y))
    ys = np.array(ys)
    beside = (ys[:, 0] > 100.0) & (ys[:, 0] < 200.0)
    assert beside.any() and np.all(ys[beside, 1] > 0.2 + 0.5 * W)
    assert np.all(np.abs(ys[ys[:, 0] > 260.0, 1] + 1.75) < 0.3)
    assert min(margins) >= 0.5 * W + DynamicLaneSettings().safety - 0.02


@pytest.mark.slow
def test_stops_before_a_corridor_too_narrow_to_pass():
    """Both lanes closed at s = 60..90 m (the boundary at the left road edge): the plans brake
    to a standstill `standoff` metres before the closure and are not degraded."""
    planner = RoadworksMpcPlanner()
    x, y, v, t = 0.0, -1.75, 13.89, 0.0
    closure = (60.0, 90.0, 5.25 + 0.5)
    for k in range(200):
        r = req(x, y, k, closure)
        r = PlanRequest(
            run=r.run,
            ego_id=r.ego_id,
            seq=k,
            t=t,
            ego=EgoState(
                x=x,
                y=y,
                heading=0.0,
                speed=v,
                accel=0.0,
                steer=0.0,
                length=4.69,
                width=W,
                wheelbase=2.701,
                rear_to_cog=1.651,
                cog_to_front=1.95,
            ),
            target_speed=13.89,
            reference=r.reference,
            map_version=1,
        )
        traj = planner.plan(r)
        assert traj.status.value == "ok" and traj.duration >= 1.0
        x, y = float(np.interp(t + 0.1, traj.t, traj.x)), float(np.interp(t + 0.1, traj.t, traj.y))
        v = float(np.interp(t + 0.1, traj.t, traj.speed))
        t += 0.1
        assert np.all(traj.x + 1.95 <= 60.0 - 30.0 + 1e-6) or np.all(traj.speed[-5:] == 0.0)
    assert v < 0.05
    # the taper (edge offset -1.75 at 30 m to 5.75 at 60 m) leaves less than the ego's width
    # plus the margins from s = 48.6 m on: the front bumper stops `standoff` before (on the 1 m
    # reference grid)
    first_narrow = 30.0 + 30.0 * (5.25 - (W + 0.5) + 1.75) / 7.5
    front = x + 1.95
    standoff = DynamicLaneSettings().standoff
    assert first_narrow - standoff - 0.5 < front < first_narrow - standoff + 1.0 + 1e-6
