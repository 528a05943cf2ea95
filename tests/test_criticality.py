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


def test_deceleration_to_stop_before_a_pedestrians_path():
    # ego front at the origin heading +x at 10 m/s; a 0.6 m wide pedestrian 25.3 m ahead, 4 m
    # to the left, walking right (towards the ego's path): the band starts 25 m ahead
    a = crit.decel_to_vru_path(
        0.0, 0.0, 0.0, 1.8, 10.0,
        np.array([25.3, 25.3, 25.3]), np.array([4.0, 4.0, -4.0]),
        np.array([-math.pi / 2, math.pi / 2, -math.pi / 2]), np.array([1.2, 1.2, 1.2]),
        np.array([0.6, 0.6, 0.6]),
    )  # fmt: skip
    assert a[0] == pytest.approx(100.0 / 50.0)  # v^2 / (2 s) = 100 / 50
    assert a[1] == 0.0 and a[2] == 0.0  # walking away from the path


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
