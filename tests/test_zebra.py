"""Zebra crossings: the route's crossings from the SUMO net (hdmap.crossings), carried in the
request's reference window, and the EXP1 planner yielding at them (planners.ca_mpc.zebra)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from exp1_helpers import arc_reference, closed_loop, ego_state, request, walker_prediction
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from hdmap.crossings import route_crossings
from hdmap.network import RoadNetwork
from planners.ca_mpc.planner import CaMpcPlanner
from planners.ca_mpc.settings import CaMpcSettings
from planners.ca_mpc.zebra import (
    ZebraRule,
    clear_time,
    commit_state,
    committed_past_line,
    zebra_stop,
)
from sumo_nets import scenario_dir
from v2x.plan import Crossing, ObjectClass

URBAN = scenario_dir("urban-vru") / "urban.net.xml"
ZEBRA = Crossing(s_in=40.0, s_out=44.0, x=[40.0, 44.0, 44.0, 40.0], y=[-3.2, -3.2, 3.2, 3.2])
"""A 4 m wide zebra over a straight reference along +x, 40 m ahead of the origin."""


@pytest.fixture(scope="module")
def urban():
    net = RoadNetwork.from_file(URBAN)
    return net, net.reference_path(["main_WC", "main_CE"])


def test_the_urban_route_passes_over_both_zebras_of_the_junction(urban):
    net, path = urban
    got = route_crossings(net, path)
    assert [c.lane_id for c in got] == [":C_c3_0", ":C_c1_0"]
    # the west zebra spans x = 142.8 .. 146.8 and the route starts at x = 0 going east
    assert got[0].s_in == pytest.approx(142.8, abs=0.01) and got[0].s_out == pytest.approx(
        146.8, abs=0.01
    )
    assert got[1].s_in == pytest.approx(153.2, abs=0.01) and got[1].s_out == pytest.approx(
        157.2, abs=0.01
    )
    x, y = got[0].outline()
    assert x.size == 4 and np.isclose(x.min(), 142.8) and np.isclose(y.max(), 103.2)


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(u=st.floats(0.0, 1.0))
def test_the_interval_is_where_the_centreline_is_on_the_zebra(urban, u):
    """Every point of the route inside [s_in, s_out] lies on the crossing's surface; points
    half a metre outside the interval do not."""
    net, path = urban
    for c in route_crossings(net, path):
        s = c.s_in + u * (c.s_out - c.s_in)
        (x,), (y,) = path.position(np.array([s]))
        assert c.polygon.buffer(1e-6).covers(Point(x, y))
        for s_out in (c.s_in - 0.5, c.s_out + 0.5):
            (x,), (y,) = path.position(np.array([s_out]))
            assert not c.polygon.covers(Point(x, y))


def test_a_route_without_crossings_has_none():
    net = RoadNetwork.from_file(scenario_dir("roundabout-platoon") / "roundabout.net.xml")
    edges = [e for e in net._net.getEdges() if not e.getID().startswith(":")][:1]
    path = net.reference_path([edges[0].getID()])
    assert route_crossings(net, path) == ()


def _ref_with_zebra():
    return dataclasses.replace(arc_reference(None, b_left=4.8, b_right=1.6), crossings=(ZEBRA,))


def _walker(x, y, vx=0.0, vy=0.0, key=1):
    return walker_prediction(x, y, vx, vy, key)


@pytest.mark.parametrize(
    "ped, expect",
    [
        ((42.0, -1.0, 0.0, 1.2), True),  # on the zebra, in the car's path
        ((42.0, 2.6, 0.0, 1.2), False),  # on it, past the car's path and walking away
        ((42.0, 1.5, 0.0, -1.2), True),  # on it, walking towards the car's path
        ((42.0, -4.5, 0.0, 1.2), True),  # on the kerb, walking onto it
        ((42.0, -4.5, 0.0, 0.0), True),  # waiting at the kerb
        ((42.0, -4.5, 0.0, -1.2), False),  # walking away from it
        ((30.0, -4.5, 1.2, 0.0), False),  # on the pavement, far from it
    ],
)
def test_who_the_car_yields_to(ped, expect):
    ref = _ref_with_zebra()
    rule = ZebraRule()
    ego = ego_state(0.0, 0.0, 0.0, 8.0)
    got = zebra_stop(request(0.0, ego, ref, 8.0), [_walker(*ped)], rule, 0.0)
    assert (got is not None) == expect
    if got is not None:
        # the front bumper stops `margin` before the near edge
        assert got.s_cog + ego.cog_to_front == pytest.approx(ZEBRA.s_in - rule.margin)


def test_no_stop_where_the_car_cannot_make_it_or_is_on_the_zebra():
    ref = _ref_with_zebra()
    rule = ZebraRule(decel_max=4.0)
    ped = [_walker(42.0, -1.0, 0.0, 1.2)]
    # 10 m to the stop line at 12 m/s needs 7.2 m/s^2
    s0 = ZEBRA.s_in - rule.margin - 1.95 - 10.0
    assert zebra_stop(request(0.0, ego_state(s0, 0.0, 0.0, 12.0), ref, 12.0), ped, rule, s0) is None
    assert (
        zebra_stop(request(0.0, ego_state(s0, 0.0, 0.0, 8.0), ref, 8.0), ped, rule, s0) is not None
    )
    # the front bumper already on the stripes
    s0 = ZEBRA.s_in - 1.0
    assert zebra_stop(request(0.0, ego_state(s0, 0.0, 0.0, 2.0), ref, 2.0), ped, rule, s0) is None
    # cyclists and cars do not make the car yield by rule (the chance constraints still hold)
    bike = dataclasses.replace(
        ped[0], track=dataclasses.replace(ped[0].track, cls=ObjectClass.CYCLIST)
    )
    assert (
        zebra_stop(request(0.0, ego_state(0.0, 0.0, 0.0, 8.0), ref, 8.0), [bike], rule, 0.0) is None
    )


ROAD_ZEBRA = Crossing(s_in=40.0, s_out=44.0, x=[40.0, 44.0, 44.0, 40.0], y=[-1.6, -1.6, 4.8, 4.8])
"""A zebra over the whole road, kerb to kerb: the car's lane (y -1.6 .. 1.6) and the other lane,
as urban-vru's (whose request corridor is the car's lane)."""


def test_clear_time_is_the_quickest_comfortable_pull_away_over_the_distance():
    rule = ZebraRule()
    # from standing: 9.5 m (stop line, stripes, car length) at 2.5 m/s^2 and 4 m/s^3
    t0 = clear_time(0.0, 0.0, 8.3, 9.5, rule)
    assert math.sqrt(2.0 * 9.5 / 2.5) < t0 < math.sqrt(2.0 * 9.5 / 2.5) + 0.6
    # faster cars clear the same distance sooner; at a constant 8.3 m/s, distance / speed
    assert clear_time(4.0, 0.0, 8.3, 9.5, rule) < t0
    assert clear_time(8.3, 0.0, 8.3, 16.6, rule) == pytest.approx(2.0, abs=0.1)
    assert clear_time(3.0, 0.0, 8.3, 0.0, rule) == 0.0


def test_a_walker_reaching_the_near_kerb_before_the_car_has_cleared_the_zebra_is_yielded_to():
    """Issue 21 (stress variants 25, 34): a walker on the pavement beside the car's lane heads
    for the zebra's kerb end, 2.6 s away; the car, 8 m before the stripes at 4 m/s, would need
    2.7 s to clear them. With the rule's 2 s alone it drove on, stood on the stripes, and
    she waited at the kerb end beside it, hidden by it. Now it yields; not to the same walker
    on the far pavement (the other lane lies between her and the car)."""
    ref = dataclasses.replace(arc_reference(None, b_left=1.6, b_right=1.6), crossings=(ROAD_ZEBRA,))
    ego = ego_state(40.0 - 8.0 - 1.95, 0.0, 0.0, 4.0)
    s0 = ego.x
    near = _walker(35.5, -2.6, 1.8, 0.0)
    dist = math.hypot(4.5, 1.0)
    arrive = dist / (1.8 * 4.5 / dist)
    clear = clear_time(4.0, 0.0, 8.3, ROAD_ZEBRA.s_out - (s0 + 1.95) + ego.length, ZebraRule())
    assert ZebraRule().approach_time < arrive < clear
    req = request(0.0, ego, ref, 8.3)
    rule = ZebraRule(clear_window=True)
    got = zebra_stop(req, [near], rule, s0)
    assert got is not None and got.who == (near.track.key,)
    assert zebra_stop(req, [near], ZebraRule(), s0) is None  # the default: 2 s, as before
    far = _walker(35.5, 5.8, 1.8, 0.0)
    assert zebra_stop(req, [far], rule, s0) is None
    assert CaMpcSettings(zebra_clear_window=True).zebra_rule.clear_window


# -- commit to clear (zebra_commit) -----------------------------------------------------------
def _at_line(ref, speed=0.0, past=0.0):
    """A request with the car's front bumper `past` metres beyond the stop line of ROAD_ZEBRA."""
    s0 = ROAD_ZEBRA.s_in - ZebraRule().margin - 1.95 + past
    return request(0.0, ego_state(s0, 0.0, 0.0, speed), ref, 8.3), s0


def _road_ref():
    return dataclasses.replace(
        arc_reference(None, b_left=1.6, b_right=1.6), crossings=(ROAD_ZEBRA,)
    )


def test_commit_leaves_the_stop_line_only_if_no_walker_reaches_the_zebra_before_it_is_clear():
    """Standing at the stop line, the car needs 3.3 s to clear the zebra (9.7 m). A walker on
    the far pavement, 4 m from it at 1.5 m/s (2.7 s), would be on the stripes before that:
    with the commit rule the car stays; the default rule (2 s) and `clear_window` (the car's
    side only) let it go. A walker 7 m away (4.7 s) lets it go."""
    ref = _road_ref()
    req, s0 = _at_line(ref)
    clear = clear_time(0.0, 0.0, 8.3, ROAD_ZEBRA.s_out - (s0 + 1.95) + 4.69, ZebraRule())
    assert 3.0 < clear < 3.6
    far = _walker(42.0, 4.8 + 4.0, 0.0, -1.5)
    commit = ZebraRule(commit=True)
    got = zebra_stop(req, [far], commit, s0)
    assert got is not None and got.who == (far.track.key,)
    assert zebra_stop(req, [far], ZebraRule(), s0) is None
    assert zebra_stop(req, [far], ZebraRule(clear_window=True), s0) is None
    farther = _walker(42.0, 4.8 + 7.0, 0.0, -1.5)
    assert zebra_stop(req, [farther], commit, s0) is None
    assert CaMpcSettings(zebra_commit=True).zebra_rule.commit
    assert not CaMpcSettings().zebra_rule.commit


def test_a_committed_car_past_the_stop_line_clears_the_zebra_without_yielding_beside_it():
    """Front 0.6 m past the stop line at 1 m/s, a walker waits at the kerb end beside the
    car's front, 0.5 m behind its bumper. Committed, the car does not yield to her (it drives
    over the zebra rather than standing on the stripes beside her), but it still yields to a
    walker stepping onto the stripes ahead of it; not committed, it stops for her where it is
    (short of the stripes), with or without the commit rule; committed to another crossing,
    it stops."""
    ref = _road_ref()
    req, s0 = _at_line(ref, speed=1.0, past=0.6)
    beside = _walker(s0 + 1.95 - 0.5, -2.4)
    commit = ZebraRule(commit=True)
    assert zebra_stop(req, [beside], commit, s0, committed=ROAD_ZEBRA.s_in) is None
    ahead = _walker(42.0, -1.0, 0.0, 1.2, key=2)
    got = zebra_stop(req, [beside, ahead], commit, s0, committed=ROAD_ZEBRA.s_in)
    assert got is not None and got.who == (ahead.track.key,)
    for rule, committed in ((commit, None), (commit, 99.0), (ZebraRule(), ROAD_ZEBRA.s_in)):
        got = zebra_stop(req, [beside], rule, s0, committed=committed)
        assert got is not None
        assert s0 <= got.s_cog and got.s_cog + 1.95 < ROAD_ZEBRA.s_in
    # before the stop line the commitment is decided again: the walker makes it stop
    req, s0 = _at_line(ref, speed=1.0, past=-0.5)
    assert zebra_stop(req, [beside], commit, s0, committed=ROAD_ZEBRA.s_in) is not None


def test_the_commitment_is_made_while_the_zebra_is_free_and_kept_until_the_car_has_cleared_it():
    ref = _road_ref()
    rule = ZebraRule(commit=True)
    req, s0 = _at_line(ref)
    kerb = _walker(42.0, -2.4)
    stop = zebra_stop(req, [kerb], rule, s0)
    assert commit_state(req, s0, stop, None) is None  # yields: no commitment
    assert commit_state(req, s0, None, None) == ROAD_ZEBRA.s_in  # free: committed
    # at the line it is not yet past it; 0.1 m beyond it, it is (and clears the zebra)
    assert not committed_past_line(req, s0, ROAD_ZEBRA.s_in, rule)
    req, s0 = _at_line(ref, 2.0, past=0.1)
    assert committed_past_line(req, s0, ROAD_ZEBRA.s_in, rule)
    assert not committed_past_line(req, s0, None, rule)
    assert not committed_past_line(req, s0, ROAD_ZEBRA.s_in, ZebraRule())
    # the rear bumper past the far edge: cleared, no commitment left
    s0 = ROAD_ZEBRA.s_out + 4.69 - 1.95 + 0.1
    req = request(0.0, ego_state(s0, 0.0, 0.0, 5.0), ref, 8.3)
    assert commit_state(req, s0, None, ROAD_ZEBRA.s_in) is None
    assert not committed_past_line(req, s0, ROAD_ZEBRA.s_in, rule)


def _crossing_walker(t):
    """A pedestrian waiting at the kerb of the zebra until t = 3 s, then crossing at 1.3 m/s
    from y = -4.5 to y = 4.5 (off the far kerb at t ~ 9.9 s)."""
    y = -4.5 + 1.3 * max(t - 3.0, 0.0)
    vy = 1.3 if 3.0 <= t and y < 4.5 else 0.0
    if y >= 4.5:
        return [
            (7, ObjectClass.PEDESTRIAN, 42.0, 4.5 + 1.3 * (t - 3.0 - 9.0 / 1.3), 0.0, 1.3, 0.3, 0.6)
        ]
    return [(7, ObjectClass.PEDESTRIAN, 42.0, y, 0.0, vy, 0.3, 0.6)]


@pytest.mark.slow
def test_the_car_stops_before_the_zebra_and_goes_once_the_walker_has_crossed():
    """ca-mpc in closed loop (perfect tracking) on a straight road, 22 m before the zebra at
    7 m/s: it brakes while the pedestrian waits at the kerb and crosses, holds its front bumper
    at the stop line (1 m before the stripes) until the pedestrian has passed its path, then
    drives on."""
    planner = CaMpcPlanner(CaMpcSettings(v_ref_from_target=True))  # 7 m/s, as urban-vru drives
    ref = _ref_with_zebra()
    ego0 = ego_state(15.0, 0.0, 0.0, 7.0)
    _, trajs, egos = closed_loop(planner, ref, ego0, 7.0, 160, objects_at=_crossing_walker)
    x = np.array([e.x for e in egos])
    v = np.array([e.speed for e in egos])
    t = 0.1 * np.arange(x.size)
    front = x + ego0.cog_to_front
    # the walker is in the car's way until it is 1 m beyond the car's half width (y = 1.93 m)
    in_the_way = t < 3.0 + (4.5 + 0.5 * ego0.width + 1.0) / 1.3
    assert np.all(front[in_the_way] <= ZEBRA.s_in - ZebraRule().margin + 0.05)
    assert v[in_the_way].min() < 0.5  # it (nearly) stopped at the line
    assert v[:30].min() > 2.0  # braking gently, not slamming
    assert x[-1] > ZEBRA.s_out + 10.0 and v[-1] > 4.0  # and went on
    assert planner.stats.statuses["emergency-braking"] == 0


def test_zebra_yield_off_leaves_it_to_the_chance_constraints():
    cfg = CaMpcSettings(zebra_yield=False)
    assert cfg.zebra_rule is None
    assert CaMpcSettings().zebra_rule == ZebraRule()


@pytest.mark.sumo
def test_the_cosimulator_sends_the_crossings_ahead_in_the_request():
    """A short urban-vru run: every request's window lists the route's crossings that overlap
    it, in route order (the west zebra, then the east one), as the net gives them."""
    from cosim.links import InProcessLink
    from cosim.loop import CoSimulation
    from cosim.scenario import load_scenario
    from planners.registry import make_planner

    seen = []

    class Recording(InProcessLink):
        def result(self, req):
            seen.append(req)
            return super().result(req)

    base = load_scenario("urban-vru")
    ego = dataclasses.replace(base.egos[0], depart_pos=100.0, planner="lane-follow")
    scen = dataclasses.replace(base, egos=(ego,), info=dataclasses.replace(base.info, duration=1.0))
    CoSimulation(scen, link_factory=lambda spec: Recording(make_planner("lane-follow"))).run()
    assert seen
    for req in seen:
        ref = req.reference
        got = [(round(c.s_in, 2), round(c.s_out, 2)) for c in ref.crossings]
        want = [(142.8, 146.8), (153.2, 157.2)]
        want = [w for w in want if w[1] >= ref.s[0] and w[0] <= ref.s[-1]]
        assert got == want
    assert len(seen[0].reference.crossings) == 2


def test_with_a_commit_gap_the_car_commits_to_a_junctions_two_zebras_together():
    """Two zebras 6 m apart (a junction's). A walker steps onto the second: with
    `zebra_commit_gap` the car, standing at the first's stop line, stays there (it would
    otherwise cross the first slowly, to stop 1 m before the second, beside the first's kerb
    ends); without it, it plans its stop at the second's line."""
    second = Crossing(s_in=50.0, s_out=54.0, x=[50.0, 54.0, 54.0, 50.0], y=[-1.6, -1.6, 4.8, 4.8])
    ref = dataclasses.replace(
        arc_reference(None, b_left=1.6, b_right=1.6), crossings=(ROAD_ZEBRA, second)
    )
    req, s0 = _at_line(ref)
    on_second = _walker(52.0, -1.0, 0.0, 1.2)
    got = zebra_stop(req, [on_second], ZebraRule(commit=True, group_gap=8.0), s0)
    assert got is not None and got.crossing == ROAD_ZEBRA and got.who == (on_second.track.key,)
    got = zebra_stop(req, [on_second], ZebraRule(commit=True), s0)
    assert got is not None and got.crossing == second
    assert (
        zebra_stop(req, [on_second], ZebraRule(commit=True, group_gap=5.0), s0).crossing == second
    )
    assert CaMpcSettings(zebra_commit_gap=8.0).zebra_rule.group_gap == 8.0


def test_a_sticky_commitment_is_kept_before_the_stop_line_once_the_car_moves():
    """zebra_commit_sticky: 1 m before the stop line at 1 m/s, committed, a walker on the far
    pavement heading for the zebra within the commit window (not the plain 2 s). Sticky, the
    car keeps going (the plain rule decides, and she is not about to step on); not sticky, the
    commitment is decided again and it stops; sticky but standing, it is decided again too."""
    ref = _road_ref()
    req, s0 = _at_line(ref, speed=1.0, past=-1.0)
    far = _walker(42.0, 4.8 + 4.0, 0.0, -1.5)
    sticky = ZebraRule(commit=True, sticky=True)
    assert zebra_stop(req, [far], sticky, s0, committed=ROAD_ZEBRA.s_in) is None
    assert zebra_stop(req, [far], ZebraRule(commit=True), s0, committed=ROAD_ZEBRA.s_in)
    req, s0 = _at_line(ref, speed=0.0, past=-1.0)
    assert zebra_stop(req, [far], sticky, s0, committed=ROAD_ZEBRA.s_in) is not None
    assert CaMpcSettings(zebra_commit_sticky=True).zebra_rule.sticky


def test_a_car_standing_over_the_zebra_it_clears_creeps_on_to_the_next_stop_line():
    """zebra_commit: standing with its rear over the stripes of the zebra it committed to
    clear (s_out 44 m; rear at 43 m) and its front 2.1 m before the next one's stop line, a
    walker on that one. It creeps on to the stop line (the rear off the stripes it clears,
    where walkers pass behind it), where a car not clearing a zebra stays where it stands
    (`stand_room`: no creeping up to a line it was held short of)."""
    second = Crossing(s_in=50.0, s_out=54.0, x=[50.0, 54.0, 54.0, 50.0], y=[-1.6, -1.6, 4.8, 4.8])
    ref = dataclasses.replace(
        arc_reference(None, b_left=1.6, b_right=1.6), crossings=(ROAD_ZEBRA, second)
    )
    rule = ZebraRule(commit=True, sticky=True)
    line = second.s_in - rule.margin - 1.95
    s0 = line - 2.1
    assert s0 + 1.95 - 4.69 < ROAD_ZEBRA.s_out  # its rear on the first zebra's stripes
    req = request(0.0, ego_state(s0, 0.0, 0.0, 0.0), ref, 8.3)
    on_second = _walker(52.0, -1.0, 0.0, 1.2)
    got = zebra_stop(req, [on_second], rule, s0, committed=ROAD_ZEBRA.s_in)
    assert got is not None and got.crossing == second
    assert got.s_cog == pytest.approx(line)
    got = zebra_stop(req, [on_second], rule, s0, committed=None)
    assert got is not None and got.s_cog == pytest.approx(s0)
