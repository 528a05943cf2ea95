"""Criticality measures (cosim.criticality) against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim import criticality as crit
from cosim.geometry import rectangles


def _ttc(a, b):
    """TTC of car a against car b, each (x, y, heading, speed, length, width)."""
    (ax, ay, ah, av, al, aw), (bx, by, bh, bv, bl, bw) = a, b
    ego = crit.corners(ax, ay, ah, al, aw)[0]
    other = crit.corners(np.array([bx]), np.array([by]), np.array([bh]), bl, bw)
    va = np.array([av * math.cos(ah), av * math.sin(ah)])
    vb = np.array([[bv * math.cos(bh), bv * math.sin(bh)]])
    return float(crit.ttc_footprints(ego, va, other, vb)[0])


@given(
    gap=st.floats(0.5, 60.0),
    v_follow=st.floats(1.0, 30.0),
    v_lead=st.floats(0.0, 30.0),
    length=st.floats(3.0, 6.0),
)
@settings(max_examples=60, deadline=None)
def test_two_cars_closing_in_a_lane(gap, v_follow, v_lead, length):
    # follower centre at 0, leader centre at gap + length (bumper gap `gap`)
    t = _ttc((0, 0, 0.0, v_follow, length, 1.8), (gap + length, 0.0, 0.0, v_lead, length, 1.8))
    closing = v_follow - v_lead
    expect = gap / closing if closing > 0 and gap / closing <= crit.TTC_HORIZON else math.inf
    assert t == pytest.approx(expect, rel=1e-9, abs=1e-9)
    if math.isfinite(expect):
        d = crit.drac(np.array([v_follow, 0]), np.array([v_lead, 0]), t)
        assert d == pytest.approx(closing**2 / (2 * gap), rel=1e-9)


def test_head_on_and_crossing_closed_forms():
    # head-on: bumper gap 20 m at 10 + 10 m/s
    assert _ttc((0, 0, 0.0, 10, 4, 2), (24, 0, math.pi, 10, 4, 2)) == pytest.approx(1.0)
    # crossing at right angles: b (2 x 2 m) comes from below towards a's path at 5 m/s while a
    # stands; b's top edge (y = -11) meets a's bottom edge (y = -1) after 2 s
    assert _ttc((0, 0, 0.0, 0, 4, 2), (0, -12, math.pi / 2, 5, 2, 2)) == pytest.approx(2.0)
    # overlapping now: 0; diverging: inf
    assert _ttc((0, 0, 0.0, 5, 4, 2), (1, 0, 0.0, 5, 4, 2)) == 0.0
    assert _ttc((0, 0, 0.0, 5, 4, 2), (10, 0, 0.0, 6, 4, 2)) == math.inf
    # a lateral offset larger than the half widths: they pass each other
    assert _ttc((0, 0, 0.0, 10, 4, 2), (30, 2.5, math.pi, 10, 4, 2)) == math.inf


def test_headway_to_the_leader():
    thw, i = crit.headway(
        0.0, 0.0, 0.0, 4.0, 1.8, 10.0,
        np.array([30.0, 14.0, 10.0]), np.array([0.3, 0.0, 5.0]),
        np.array([0.05, 0.0, 0.0]), np.array([4.0, 4.0, 4.0]), np.array([1.8, 1.8, 1.8]),
    )  # fmt: skip
    assert i == 1 and thw == pytest.approx(1.0)  # 10 m bumper gap at 10 m/s
    assert crit.headway(0, 0, 0, 4, 1.8, 0.0, *[np.zeros(1)] * 5)[0] == math.inf


W, L, HALF = 1.8, 4.5, 0.5 * (1.8 + 0.6)  # ego width, length; band half width with a 0.6 m VRU


def _decel(v, *peds, width=W, length=L):
    """decel_to_vru_path of an ego with its front at the origin heading +x at v [m/s] against
    pedestrians (x, y, heading, speed[, width 0.6])."""
    p = np.array([(*q, 0.6) if len(q) == 4 else q for q in peds], dtype=float).reshape(-1, 5)
    return crit.decel_to_vru_path(
        0.0, 0.0, 0.0, width, length, v, p[:, 0], p[:, 1], p[:, 2], p[:, 3], p[:, 4]
    )


def _zone(x, y, heading, vwidth=0.6, width=W):
    """(near, far) edge of the zone where a VRU's path strip at (x, y) cuts the ego's strip."""
    c = x - y / math.tan(heading)
    depth = 0.5 * vwidth / abs(math.sin(heading)) + 0.5 * width / abs(math.tan(heading))
    return c - depth, c + depth


def test_deceleration_to_stop_before_a_pedestrians_path():
    # a 0.6 m wide pedestrian 25.3 m ahead, 4 m to the left, walking right at 1.2 m/s: the zone
    # starts 25 m ahead (ego there at 2.5 s), the pedestrian is in the band in [2.33, 4.33] s
    a = _decel(10.0, (25.3, 4.0, -math.pi / 2, 1.2), (25.3, 4.0, math.pi / 2, 1.2),
               (25.3, -4.0, -math.pi / 2, 1.2))  # fmt: skip
    assert a[0] == 100.0 / 50.0  # v^2 / (2 d) = 100 / 50
    assert a[1] == 0.0 and a[2] == 0.0  # walking away from the path


def test_oblique_walker_the_front_corner_reaches_the_zone_first():
    # walking at 60 degrees across the ego's heading: the zone's near edge is
    # c - w_vru / (2 |sin a|) - w_ego |cot a| / 2 (the front corner meets the strip first)
    h = -math.pi / 3
    near, _ = _zone(30.0, 3.0, h)
    assert near == pytest.approx(31.7320508 - 0.3464102 - 0.5196152, abs=1e-6)
    assert _decel(10.0, (30.0, 3.0, h, 1.2))[0] == pytest.approx(100.0 / (2.0 * near), rel=1e-12)


def test_walker_who_reaches_the_band_after_the_car_has_passed_does_not_count():
    # zone 20 .. 20.6 m ahead: the ego (4.5 m long, 10 m/s) has left it at 2.51 s; a walker
    # 8 m off reaches the band at (8 - 1.2) / 1.2 = 5.67 s > 2.51 + margin
    assert _decel(10.0, (20.3, 8.0, -math.pi / 2, 1.2))[0] == 0.0
    # the boundary: entering the band exactly at margin after the ego leaves the zone
    t_leave = (20.6 + L) / 10.0 + crit.VRU_CONFLICT_MARGIN
    for eps, counted in ((-1e-6, True), (1e-6, False)):
        y = HALF + 1.2 * (t_leave + eps)
        assert bool(_decel(10.0, (20.3, y, -math.pi / 2, 1.2))[0] > 0.0) is counted
    edge = (20.3, HALF + 1.2 * (t_leave - 1e-6), -math.pi / 2, 1.2)
    assert _decel(10.0, edge)[0] == pytest.approx(100.0 / 40.0)
    # the wet-evasion case: the walker's line crosses 5 cm ahead of the front but she is 6 m
    # off (in the band at 4 s, the ego has passed at 0.5 s): no conflict, not 1000 m/s^2
    assert _decel(10.0, (0.35, 6.0, -math.pi / 2, 1.2))[0] == 0.0


def test_walker_already_past_does_not_count():
    # in the band 50 m ahead but leaving it in 0.25 s; the ego reaches the zone at 5 s
    assert _decel(10.0, (50.3, -0.9, -math.pi / 2, 1.2))[0] == 0.0
    # the boundary: leaving the band exactly at margin before the ego reaches the zone
    t_reach = 50.0 / 10.0 - crit.VRU_CONFLICT_MARGIN
    for eps, counted in ((1e-6, True), (-1e-6, False)):
        y = -HALF + 1.2 * (t_reach + eps)
        assert bool(_decel(10.0, (50.3, y, -math.pi / 2, 1.2))[0] > 0.0) is counted
    # past and walking away from the ego's path; behind the front
    assert _decel(10.0, (30.3, -3.0, -math.pi / 2, 1.2), (-2.0, 1.5, -math.pi / 2, 1.2)).max() == 0


def test_walker_inside_the_band_ahead_gives_the_stop_before_the_zone_value():
    # 0.2 m left of the centreline, walking at 45 degrees; leaves the band after
    # (1.2 - 0.2) / (1.2 sin 45) = 1.18 s > 1.5 s (ego at the zone) - margin
    h = math.pi / 4
    near, _ = _zone(16.5, 0.2, h)
    assert _decel(10.0, (16.5, 0.2, h, 1.2))[0] == pytest.approx(100.0 / (2.0 * near), rel=1e-12)
    # the same walker standing (or slower than VRU_MIN_SPEED) has no path: 0 (TTC covers her)
    assert _decel(10.0, (16.5, 0.2, h, 0.1))[0] == 0.0


def test_a_conflict_too_close_to_stop_for_is_reported_at_the_bound():
    # the zone 10 cm ahead at 10 m/s with the walker in the band in 0.25 s: v^2 / (2 d) = 500
    assert _decel(10.0, (0.4, 1.5, -math.pi / 2, 1.2))[0] == crit.DECEL_UNAVOIDABLE


_ped = st.tuples(
    st.floats(-10.0, 120.0), st.floats(-15.0, 15.0), st.floats(-math.pi, math.pi),
    st.floats(0.0, 3.0), st.floats(0.3, 1.0),
)  # fmt: skip


@given(ped=_ped, v=st.floats(0.0, 30.0), v2=st.floats(0.0, 30.0))
@settings(max_examples=300, deadline=None)
def test_deceleration_invariants(ped, v, v2):
    x, y, h, s, w = ped
    a = _decel(v, ped)[0]
    assert 0.0 <= a <= crit.DECEL_UNAVOIDABLE
    assert _decel(0.0, ped)[0] == 0.0
    assert _decel(v, (x, -y, -h, s, w))[0] == a  # mirror image about the ego's heading
    lo, hi = sorted((v, v2))
    a_lo, a_hi = _decel(lo, ped)[0], _decel(hi, ped)[0]
    if a_lo > 0.0 and a_hi > 0.0:  # a conflicting walker: monotone in the ego's speed
        assert a_lo <= a_hi
    if a_lo > 0.0 and abs(y) < HALF - 1e-9:  # in the band: faster only reaches her sooner
        assert a_hi >= a_lo


def test_pet_of_a_pedestrian_crossing_then_a_car():
    zebra = shapely.box(-2.0, -4.0, 2.0, 4.0)  # 4 m deep along x, the road along x
    occ = crit.Occupancy([("zebra", zebra)], dt=0.05)
    dt, pet = 0.05, 1.5
    # the pedestrian (0.5 x 0.5 m) walks +y at 1 m/s across y = -4.25 .. 4.25 (leaves at 8.5 s);
    # the car (4 x 2 m, centre at y = 0) reaches x = -2 with its front at 8.5 + pet
    for k in range(0, 400):
        t = round(k * dt, 9)
        py = -4.25 + 1.0 * t
        cx = -4.0 + 10.0 * (t - (8.5 + pet))  # front x = cx + 2
        occ.observe(t, ["ped"], rectangles(0.0, py, math.pi / 2, 0.5, 0.5))
        occ.observe(t, ["car"], rectangles(cx, 0.0, 0.0, 4.0, 2.0))
    p, area, other = occ.pet("car")
    assert area == "zebra" and other == "ped"
    assert p == pytest.approx(pet, abs=dt + 1e-9)  # sampled every step
    assert crit.pet_of_intervals([(0, 1)], [(0.5, 2)]) == 0.0
    assert crit.pet_of_intervals([(3, 4)], [(0, 1), (5, 6)]) == pytest.approx(1.0)
    assert crit.pet_of_intervals([], [(0, 1)]) == math.inf


def test_crossing_cells_tile_the_crossing():
    line = shapely.LineString([(0.0, -4.0), (0.0, 4.0)])
    poly = line.buffer(2.0, cap_style="flat")
    cells = crit.crossing_cells("c", line, poly)
    assert [c for c, _ in cells] == ["c#0", "c#1", "c#2", "c#3"]
    assert sum(g.area for _, g in cells) == pytest.approx(poly.area)


def _convex(rng_points) -> np.ndarray:
    """The corners of the convex hull of some points, in order, with one repeated (k, 2)."""
    hull = shapely.convex_hull(shapely.multipoints(rng_points))
    if hull.geom_type != "Polygon":
        return np.asarray(hull.coords)
    c = np.asarray(hull.exterior.coords)[:-1]
    return np.vstack([c, c[-1:]])


_coord = st.floats(-30.0, 30.0, allow_nan=False)
_vel = st.floats(-20.0, 20.0, allow_nan=False)


@given(
    ego=st.tuples(_coord, _coord, st.floats(-4, 4), st.floats(2.0, 6.0), st.floats(1.0, 2.5)),
    cars=st.lists(
        st.tuples(_coord, _coord, st.floats(-4, 4), st.floats(0.3, 8.0), st.floats(0.3, 3.0)),
        min_size=1,
        max_size=6,
    ),
    v_ego=st.tuples(_vel, _vel),
    v=st.lists(st.tuples(_vel, _vel), min_size=6, max_size=6),
    same=st.booleans(),
)
@settings(max_examples=300, deadline=None)
def test_swept_axes_ttc_equals_the_minkowski_ray(ego, cars, v_ego, v, same):
    """The array TTC (swept separating axes) equals the geometric one (the ray into the
    Minkowski difference, shapely) on random footprints and velocities; `same`: the first
    other moves with the ego (no relative motion: 0 or inf)."""
    e = crit.corners(*ego)[0]
    c = np.array(cars)
    others = crit.corners(c[:, 0], c[:, 1], c[:, 2], c[:, 3], c[:, 4])
    ve = np.array(v_ego)
    vo = np.array(v[: len(cars)])
    if same:
        vo[0] = ve
    got = crit.ttc_footprints(e, ve, others, vo)
    want = crit.ttc_footprints_hull(e, ve, others, vo)
    assert np.array_equal(np.isfinite(got), np.isfinite(want))
    fin = np.isfinite(want)
    assert np.allclose(got[fin], want[fin], rtol=1e-9, atol=1e-9)


@given(
    pts=st.lists(st.tuples(_coord, _coord), min_size=1, max_size=9),
    v=st.tuples(_vel, _vel),
)
@settings(max_examples=200, deadline=None)
def test_swept_axes_ttc_against_a_convex_outline_with_a_repeated_corner(pts, v):
    """A static outline (a bollard's polygon, a segment, a point; one corner repeated, as the
    monitor pads outlines to one length) moving at -v against a standing ego."""
    poly = _convex(np.array(pts))
    e = crit.corners(0.0, 0.0, 0.3, 4.5, 1.8)[0]
    vo = np.array([v])
    got = crit.ttc_footprints(e, np.zeros(2), poly[None], vo)
    want = crit.ttc_footprints_hull(e, np.zeros(2), poly[None], vo)
    assert np.isfinite(got[0]) == np.isfinite(want[0])
    if np.isfinite(want[0]):
        assert got[0] == pytest.approx(want[0], rel=1e-9, abs=1e-9)


def test_swept_axes_ttc_at_the_horizon_and_touching():
    e = crit.corners(0.0, 0.0, 0.0, 4.0, 2.0)[0]
    o = crit.corners(np.array([14.0]), np.array([0.0]), np.array([0.0]), 4.0, 2.0)
    # bumper gap 10 m: 1 m/s closing touches at 10 s (the horizon), 0.99 m/s after it
    assert crit.ttc_footprints(e, np.array([1.0, 0.0]), o, np.zeros((1, 2)))[0] == 10.0
    assert crit.ttc_footprints(e, np.array([0.99, 0.0]), o, np.zeros((1, 2)))[0] == math.inf
    # corners touching now (gap 0, no motion) count as contact
    t = crit.corners(np.array([4.0]), np.array([2.0]), np.array([0.0]), 4.0, 2.0)
    assert crit.ttc_footprints(e, np.zeros(2), t, np.zeros((1, 2)))[0] == 0.0
