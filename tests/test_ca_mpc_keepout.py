"""The VRU clearance of ca-mpc (issue 21, planners.ca_mpc.keepout): the quickest comfortable
pull-away against its closed form, the footprint clearance against geometry, the walkers a
driver remembers at the kerb, and the planner holding, standing and pulling away on synthetic
requests (no SUMO)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from exp1_helpers import arc_reference, closed_loop, ego_state, request
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.ca_mpc.keepout import Stale, ahead, clearances, conflicts, move_over, pull_away
from planners.ca_mpc.planner import CaMpcPlanner
from planners.ca_mpc.predict import Track, predict
from planners.ca_mpc.settings import CaMpcSettings
from planners.ca_mpc.zebra import ZebraRule, pin_lost_walkers
from v2x.plan import Crossing, ObjectClass, TrajectoryStatus

EGO = ego_state(0.0, 0.0, 0.0, 0.0)
FRONT, REAR, HALF_W = 1.95, 1.95 - 4.69, 0.5 * 1.85
"""The helpers' car: front and rear bumper from the reference point, half width [m]."""


def _track(x, y, vx=0.0, vy=0.0, cls=ObjectClass.PEDESTRIAN, t=0.0, key=1, size=(0.3, 0.6)):
    return Track(
        key=("cpm", 900, key),
        cls=cls,
        t=t,
        x=x,
        y=y,
        vx=vx,
        vy=vy,
        length=size[0],
        width=size[1],
        var=(0.01, 0.0, 0.01),
    )


def _pred(*args, **kw):
    return predict([_track(*args, **kw)], 0.0, 35, 0.2, 0.15)[0]


# -- the pull-away -------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(v_cap=st.floats(1.0, 14.0), a_max=st.floats(0.5, 3.0), jerk=st.floats(0.5, 6.0))
def test_the_pull_away_keeps_its_limits_and_reaches_the_cap_without_overshoot(v_cap, a_max, jerk):
    dt = 0.05
    v, dist = pull_away(0.0, 0.0, v_cap, 800, dt, a_max, jerk)
    a = np.diff(v) / dt
    assert np.all(a <= a_max + 1e-9) and np.all(a >= -1e-9)
    assert np.all(np.diff(a) / dt <= jerk + 1e-6)
    assert np.all(v <= v_cap + 1e-9)
    assert np.allclose(np.diff(dist), 0.5 * (v[1:] + v[:-1]) * dt)
    # closed form from standing: jerk up to a_max (if the cap allows), hold, jerk down; the
    # time to within 1 % of the cap is at most the continuous profile's plus two steps
    t_ramp = a_max / jerk
    if v_cap >= a_max * t_ramp:  # both ramps, a_max reached
        t_full = 2 * t_ramp + (v_cap - a_max * t_ramp) / a_max
    else:  # triangular: the peak a = sqrt(v_cap jerk)
        t_full = 2 * math.sqrt(v_cap / jerk)
    reached = np.flatnonzero(v >= 0.99 * v_cap)
    assert reached.size and reached[0] * dt <= t_full + 2 * dt


def test_the_pull_away_reaches_urban_speed_in_the_time_the_limits_give():
    """From rest to 5 m/s at 2.5 m/s^2 and 4 m/s^3: 0.625 s of ramp to 0.78 m/s, then 1.69 s at
    2.5 m/s^2 (2.31 s); the stage grid of 0.2 s adds at most a stage."""
    v, _ = pull_away(0.0, 0.0, 8.3, 35, 0.2, 2.5, 4.0)
    t5 = 0.2 * np.flatnonzero(v >= 5.0)[0]
    assert 2.31 - 1e-9 <= t5 <= 2.31 + 0.2


# -- clearance and conflicts ---------------------------------------------------------------------
@settings(max_examples=80, deadline=None)
@given(x=st.floats(-8.0, 8.0), y=st.floats(-5.0, 5.0))
def test_clearance_of_a_standing_walker_is_its_distance_to_the_footprint(x, y):
    pr = _pred(x, y)
    centre = FRONT - 0.5 * 4.69
    dx = max(abs(x - centre) - 0.5 * 4.69, 0.0)
    dy = max(abs(y) - HALF_W, 0.0)
    got = clearances(request(0.0, EGO, arc_reference(None), 5.0), *(np.zeros(1),) * 3, pr)
    assert got[0] == pytest.approx(math.hypot(dx, dy) - 0.5 * math.hypot(0.3, 0.6), abs=1e-9)


def test_a_walker_counts_until_it_has_cleared_the_corners_by_the_margin():
    req = request(0.0, EGO, arc_reference(None), 5.0)
    r = 0.5 * math.hypot(0.3, 0.6)
    zeros = (np.zeros(1),) * 3
    # beside the front corner, walking away: in conflict within the margin, free beyond it
    near = _pred(FRONT + 0.2, HALF_W + r + 0.4, 0.0, 1.5)
    far = _pred(FRONT + 0.2, HALF_W + r + 0.6, 0.0, 1.5)
    assert conflicts(req, [near], *zeros, 0.5) == (("cpm", 900, 1),)
    assert conflicts(req, [far], *zeros, 0.5) == ()
    # behind the rear bumper: the follower's business
    assert conflicts(req, [_pred(REAR - 0.3, 0.0, cls=ObjectClass.CYCLIST)], *zeros, 0.5) == ()


def test_a_cyclist_is_a_bar_along_its_heading():
    """A cyclist 1.7 m long riding across 1.0 m ahead of the bumper: its front wheel is nearer
    than its centre."""
    req = request(0.0, EGO, arc_reference(None), 5.0)
    bike = _pred(FRONT + 1.0 + 0.325, 0.0, 4.0, 0.0, cls=ObjectClass.CYCLIST, size=(1.7, 0.65))
    got = clearances(req, *(np.zeros(1),) * 3, bike)[0]
    # riding along x: its rear end at centre - 0.525 m, radius 0.325 m
    assert got == pytest.approx(1.0 + 0.325 - 0.525 - 0.325, abs=1e-9)


# -- the walker remembered at the kerb -----------------------------------------------------------
ZEBRA = Crossing(
    s_in=40.0, s_out=44.0, x=np.array([40.0, 44.0, 44.0, 40.0]), y=np.array([-3.2, -3.2, 3.2, 3.2])
)


def test_an_unreported_walker_heading_for_the_zebra_waits_at_its_kerb():
    ref = dataclasses.replace(arc_reference(None, b_left=4.8, b_right=1.6), crossings=(ZEBRA,))
    rule = ZebraRule()
    walker = _track(30.0, -4.2, 2.0, 0.0)  # on the pavement, 10 m before the zebra
    ego = ego_state(30.0, 0.0, 0.0, 0.0)
    # fresh: as reported
    assert pin_lost_walkers([walker], request(1.0, ego, ref, 8.0), 2.5, 6.0, rule) == [walker]
    # 5 s unreported: its prediction would be 10 m on, past the zebra; it stands at the kerb
    (got,) = pin_lost_walkers([walker], request(5.0, ego, ref, 8.0), 2.5, 6.0, rule)
    assert (got.vx, got.vy) == (0.0, 0.0)
    assert 40.0 - 0.3 <= got.x <= 44.0 + 0.3 and got.y == pytest.approx(-4.2)
    # a walker on the pavement going nowhere near a crossing is dropped after the timeout
    stroll = _track(0.0, -4.2, -1.5, 0.0)
    assert pin_lost_walkers([stroll], request(3.0, ego, ref, 8.0), 2.5, 6.0, rule) == []


# -- moving over within the lane -----------------------------------------------------------------
MOVE_CFG = CaMpcSettings(v_ref_from_target=True)
ROOM = 1.6 - HALF_W - MOVE_CFG.road_margin
"""The helpers' lane (1.6 m each side of the reference) leaves the car this much room [m]."""


def _moved(ego, preds, ref=None):
    """The lateral shift of the reference [m] (positive left) on its samples, and the request."""
    ref = arc_reference(None) if ref is None else ref
    req = request(0.0, ego, ref, 8.3)
    got = move_over(req, preds, MOVE_CFG)
    assert np.array_equal(got.reference.s, ref.s)
    return got.reference.y - ref.y, got


def test_the_car_moves_over_for_a_walker_at_the_lane_edge_as_far_as_the_lane_allows():
    """A walker standing on the kerb line 30 m ahead (her centre at the lane's right edge: a
    car in the lane's centre would pass her at 0.34 m): the reference moves left by the lane's
    room beside her, eases in and out over 12 m, and the corridor moves with it."""
    ego = ego_state(0.0, 0.0, 0.0, 8.0)
    off, got = _moved(ego, [_pred(30.0, -1.6)])
    s = got.reference.s
    beside = (s >= 30.0 - FRONT - 1.0) & (s <= 30.0 - REAR + 1.0)
    assert np.allclose(off[beside], ROOM)
    assert np.all(off >= -1e-12) and np.all(off <= ROOM + 1e-12)
    assert np.allclose(off[(s < 10.0) | (s > 50.0)], 0.0)
    assert np.allclose(got.reference.b_left, 1.6 - off)
    assert np.allclose(got.reference.b_right, 1.6 + off)
    # a car on the moved reference passes her at the margin and more; in the lane's centre
    # it would not
    pr = _pred(30.0, -1.6)
    xs = np.array([30.0])
    on_moved = clearances(got, xs, np.array([ROOM]), np.zeros(1), pr)[0]
    in_centre = clearances(got, xs, np.zeros(1), np.zeros(1), pr)[0]
    assert in_centre < MOVE_CFG.vru_clearance <= on_moved
    # on a walker at the left edge, to the right
    off_r, _ = _moved(ego, [_pred(30.0, 1.6)])
    assert np.allclose(off_r, -off)


@pytest.mark.parametrize(
    "walker",
    [
        (30.0, -3.6, 0.0, 0.0),  # on the pavement, 2 m beyond the lane's edge: far enough
        (30.0, -1.8, 0.0, 1.2),  # at the kerb, stepping into the lane: for braking to yield
        (30.0, -0.5, 0.0, 0.0),  # in the lane
        (-20.0, -1.6, 0.0, 0.0),  # at the kerb, behind the car
    ],
)
def test_no_move_over_for_walkers_the_car_does_not_pass_beside(walker):
    ego = ego_state(0.0, 0.0, 0.0, 8.0)
    req = request(0.0, ego, arc_reference(None), 8.3)
    assert move_over(req, [_pred(*walker)], MOVE_CFG) is req


def test_no_move_over_for_a_walker_on_a_crossing_nor_for_a_standing_car_far_from_her():
    ref = dataclasses.replace(arc_reference(None, b_left=4.8, b_right=1.6), crossings=(ZEBRA,))
    ego = ego_state(0.0, 0.0, 0.0, 8.0)
    req = request(0.0, ego, ref, 8.3)
    # on the stripes in the other lane (4.8 m corridor to the left: she is beside the lane)
    assert move_over(req, [_pred(42.0, 2.5, 0.0, 0.5)], MOVE_CFG) is req
    # a standing car cannot reach a walker 60 m ahead within the 7 s prediction: no shift
    standing = request(0.0, ego_state(0.0, 0.0, 0.0, 0.0), arc_reference(None), 8.3)
    assert move_over(standing, [_pred(60.0, -1.6)], MOVE_CFG) is standing


def test_walkers_at_both_edges_share_the_room():
    ego = ego_state(0.0, 0.0, 0.0, 8.0)
    off, _ = _moved(ego, [_pred(30.0, -1.6), _pred(30.0, 1.6, key=2)])
    assert np.allclose(off, 0.0)


def test_a_car_clearing_a_committed_zebra_holds_only_for_vrus_ahead_of_its_front():
    """zebra_commit: a walker 0.3 m beside the car's front corner (behind the bumper line) and
    one 0.3 m ahead of the bumper. Clearing a committed crossing, the hold and guard count only
    the one ahead; otherwise both."""
    req = request(0.0, EGO, arc_reference(None), 8.3)
    r = 0.5 * math.hypot(0.3, 0.6)
    beside = _pred(FRONT - 0.3, -(HALF_W + r + 0.3), key=1)
    front = _pred(FRONT + r + 0.3, 0.0, key=2)
    assert not ahead(req, beside) and ahead(req, front)
    planner = CaMpcPlanner(CaMpcSettings(zebra_commit=True))
    planner.last_predictions = [beside, front]
    assert planner._vrus(req) == [beside, front]
    planner.clearing = True
    assert planner._vrus(req) == [front]
    planner.reset()
    assert not planner.clearing and planner.committed is None


@pytest.mark.parametrize("age, counts", [(0.3, False), (3.0, True)])
def test_a_walker_of_an_old_report_counts_between_her_report_and_her_prediction(age, counts):
    """vru_stale_speed: a walker reported 0.3 m beside the front corner, walking away from the
    car at 1 m/s. Predicted by constant velocity she is 0.3 m + age further off. With `Stale`
    (from 0.5 s on, 0.5 m/s, at most 1 m) a report 3 s old counts as anywhere between the
    reported point and the prediction, widened by 1 m: in conflict, 0.3 - 1.0 m. A report
    0.3 s old counts as its prediction."""
    r = 0.5 * math.hypot(0.3, 0.6)
    y0 = -(HALF_W + r + 0.3)
    tr = _track(FRONT - 0.5, y0, 0.0, -1.0, t=0.0)
    pr = predict([tr], age, 35, 0.2, 0.15)[0]
    req = request(age, EGO, arc_reference(None), 8.3)
    zeros = (np.zeros(1),) * 3
    stale = Stale(0.5, 0.5, 1.0)
    plain = clearances(req, *zeros, pr)[0]
    assert plain == pytest.approx(0.3 + age, abs=1e-6)
    assert conflicts(req, [pr], *zeros, 0.5) == ()
    got = clearances(req, *zeros, pr, stale)[0]
    if counts:
        assert got == pytest.approx(0.3 - 1.0, abs=1e-6)
        assert conflicts(req, [pr], *zeros, 0.5, None, stale) == (tr.key,)
    else:
        assert got == pytest.approx(plain, abs=1e-9)
        assert conflicts(req, [pr], *zeros, 0.5, None, stale) == ()
    assert Stale(0.5, 0.5, 1.0).reach(1.5) == pytest.approx(0.5)
    assert Stale(0.5, 0.0, 1.0).stale(3.0) is False


@pytest.mark.parametrize("keep, holds", [(0.0, 3), (6.0, 4)])
def test_a_standing_car_holds_for_a_lost_walker_beside_it_with_stale_keep(keep, holds):
    """vru_stale_keep: a walker standing 0.3 m beside the standing car's front corner is
    reported once, at t = 0; the car plans at 0, 1, 2 and 3 s. At 3 s her report is older than
    `vru_track_timeout` (2.5 s): the problem forgets her and the car pulls away, unless the
    hold and the guard keep her (6 s) as a VRU of an old report."""
    planner = CaMpcPlanner(
        CaMpcSettings(v_ref_from_target=True, vru_stale_speed=0.5, vru_stale_keep=keep)
    )
    r = 0.5 * math.hypot(0.3, 0.6)
    y0 = -(HALF_W + r + 0.3)
    walker = [(7, ObjectClass.PEDESTRIAN, FRONT - 0.5, y0, 0.0, 0.0, 0.3, 0.6)]
    at = lambda t: walker if t < 0.05 else []  # noqa: E731
    closed_loop(planner, arc_reference(None), EGO, 8.3, 4, objects_at=at, period=1.0)
    assert planner.stats.statuses["vru-hold"] == holds
    assert bool(planner.lost_predictions) == (keep > 0.0)


# -- the planner ---------------------------------------------------------------------------------
@pytest.mark.parametrize("buffer, holds", [(0.0, False), (0.2, True)])
def test_a_standing_car_starts_only_with_the_start_buffer_beyond_the_margin(buffer, holds):
    """vru_start_buffer: a walker standing 0.6 m beside the standing car's front corner is
    beyond the 0.5 m margin: without the buffer the car pulls away, with 0.2 m it holds."""
    planner = CaMpcPlanner(CaMpcSettings(v_ref_from_target=True, vru_start_buffer=buffer))
    r = 0.5 * math.hypot(0.3, 0.6)
    y0 = -(HALF_W + r + 0.6)
    at = lambda t: [(7, ObjectClass.PEDESTRIAN, FRONT - 0.5, y0, 0.0, 0.0, 0.3, 0.6)]
    closed_loop(planner, arc_reference(None), EGO, 8.3, 2, objects_at=at)
    assert (planner.stats.statuses["vru-hold"] == 2) == holds


@pytest.fixture(scope="module")
def ca_mpc():
    return CaMpcPlanner(CaMpcSettings(v_ref_from_target=True))


@pytest.mark.slow
def test_a_standing_car_holds_for_a_walker_at_its_corner_then_pulls_away_decisively(ca_mpc):
    """Standing, a walker 0.3 m off its front corner walks away across the road at 1.5 m/s:
    the car holds (standing, no emergency) until the walker is past the margin (0.5 m beyond
    the corner: 0.13 s of walking) and then reaches 5 m/s in about the time the jerk and
    acceleration limits give (2.3 s; the 0.1 s planning period and the 0.2 s stages add a
    little)."""
    ca_mpc.reset()
    ca_mpc.stats.statuses.clear()
    ca_mpc.stats.events.clear()
    r = 0.5 * math.hypot(0.3, 0.6)
    y0 = HALF_W + r + 0.3
    walk = lambda t: [(7, ObjectClass.PEDESTRIAN, FRONT + 0.5, y0 + 1.5 * t, 0.0, 1.5, 0.3, 0.6)]
    _, trajs, egos = closed_loop(
        ca_mpc, arc_reference(None), ego_state(0.0, 0.0, 0.0, 0.0), 8.3, 60, objects_at=walk
    )
    v = np.array([e.speed for e in egos])
    t = 0.1 * np.arange(v.size)
    gap = y0 + 1.5 * t - HALF_W - r
    assert ca_mpc.stats.statuses["vru-hold"] >= 1
    assert np.all(v[gap < 0.5] < 0.1)  # stood while the walker was within the margin
    assert ca_mpc.stats.statuses["emergency-braking"] == 0
    assert all(tr.status is TrajectoryStatus.OK for tr in trajs)
    moved = t[np.flatnonzero(v > 0.1)[0]]
    t5 = t[np.flatnonzero(v >= 5.0)[0]]
    assert t5 - moved < 2.31 + 0.6


@pytest.mark.slow
def test_a_standing_car_without_a_feasible_plan_stays_put_without_an_emergency():
    """A standing car boxed in by a walker standing right at its front bumper (inside every
    disc's back-off): no emergency braking, a standing hold, the car does not move."""
    planner = CaMpcPlanner(CaMpcSettings(v_ref_from_target=True, vru_clearance=0.0))
    ped = lambda t: [(7, ObjectClass.PEDESTRIAN, FRONT + 0.4, 0.0, 0.0, 0.0, 0.3, 0.6)]
    _, trajs, egos = closed_loop(
        planner, arc_reference(None), ego_state(0.0, 0.0, 0.0, 0.0), 8.3, 20, objects_at=ped
    )
    assert max(e.speed for e in egos) < 0.1
    assert planner.stats.statuses["emergency-braking"] == 0
    assert all(tr.status is not TrajectoryStatus.FAILED for tr in trajs)


@pytest.mark.slow
@pytest.mark.parametrize("move", [True, False])
def test_a_moving_car_moves_over_to_pass_a_walker_at_the_kerb_line_at_the_margin(move):
    """Issue 21, stress variant 46: at 8 m/s the car passes a walker standing on the kerb line
    (her centre on the lane's right edge, 30 m ahead) whose reports put her 0.4 m farther out,
    on the pavement. Moving over within the lane, it passes her at the margin or more, at
    speed; in the lane's centre (without moving over) it passes within the margin."""
    planner = CaMpcPlanner(CaMpcSettings(v_ref_from_target=True, vru_move_over=move))
    reported = lambda t: [(7, ObjectClass.PEDESTRIAN, 30.0, -2.0, 0.0, 0.0, 0.3, 0.6)]
    _, _, egos = closed_loop(
        planner, arc_reference(None), ego_state(0.0, 0.0, 0.0, 8.0), 8.3, 70, objects_at=reported
    )
    truth = _pred(30.0, -1.6)
    req = request(0.0, EGO, arc_reference(None), 8.3)
    one = lambda e: np.array([e])
    gap = np.array([clearances(req, one(e.x), one(e.y), one(e.heading), truth)[0] for e in egos])
    v = np.array([e.speed for e in egos])
    assert egos[-1].x > 30.0 - REAR + 5.0 and v.min() > 7.0  # passed at speed
    assert planner.stats.statuses["emergency-braking"] == 0
    if move:
        assert gap.min() >= planner.settings.vru_clearance
    else:
        assert gap.min() < planner.settings.vru_clearance


# -- the walker who may wait unreported at a crossing's kerb end (`kerb_prior`) ------------------
def test_the_kerb_prior_moves_the_car_away_from_the_near_kerb_end_of_a_crossing():
    """A crossing from the lane's right edge (1.6 m right of the reference) across the other
    lane to 4.8 m left, and no VRU reported at all. A walker of KERB_WALKER_RADIUS waiting on
    the near end line and stepping KERB_STEP onto the road is kept at the margin: the reference
    moves left by margin + radius + step + half width - 1.6 while the footprint is beside the
    crossing (plus radius and margin), eases off over 12 m, and moves nothing for the far end."""
    from planners.ca_mpc.keepout import KERB_STEP, KERB_WALKER_RADIUS

    xs, ys = np.array([40.0, 44.0, 44.0, 40.0]), np.array([-1.6, -1.6, 4.8, 4.8])
    zebra = Crossing(s_in=40.0, s_out=44.0, x=xs, y=ys)
    ref = dataclasses.replace(arc_reference(None), crossings=(zebra,))
    req = request(0.0, ego_state(0.0, 0.0, 0.0, 8.0), ref, 8.3)
    assert move_over(req, [], MOVE_CFG) is req  # without the prior nothing moves
    got = move_over(req, [], dataclasses.replace(MOVE_CFG, kerb_prior=True))
    off, s = got.reference.y - ref.y, ref.s
    margin = MOVE_CFG.vru_clearance
    want = margin + KERB_WALKER_RADIUS + KERB_STEP + HALF_W - 1.6
    reach = margin + KERB_WALKER_RADIUS
    beside = (s >= 40.0 - FRONT - reach) & (s <= 44.0 - REAR + reach)
    assert 0.0 < want < ROOM and np.allclose(off[beside], want)
    assert np.all(off >= -1e-12)  # only to the left
    assert np.allclose(
        off[(s < 40.0 - FRONT - reach - 12.0) | (s > 44.0 - REAR + reach + 12.0)], 0.0
    )
    # her near edge 1.6 - KERB_STEP - radius right of the reference: the moved car's side keeps
    # the margin from it, a car in the lane's centre would not
    edge = -1.6 + KERB_STEP + KERB_WALKER_RADIUS
    assert (-HALF_W + want) - edge == pytest.approx(margin)
    assert -HALF_W - edge < margin
