"""PET at the roadworks taper merge (cosim.features.roadworks.conflict, cosim.criticality):
the merge area's geometry in closed form, a known PET through it, and the area as the run's
conflict area."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim import criticality as crit
from cosim.features.roadworks.conflict import taper_merge_area
from cosim.geometry import rectangles
from hdmap.refpath import ReferencePath


def _taper(x0=200.0, y_edge=-3.5, y_line=-0.2, taper=30.0, length=160.0, step=3.0):
    """Bollards as sumo_nets/roadworks/objects.add.xml lays them: a taper-in from the right
    edge to the closure line, along it, and a taper-out."""
    xs = np.arange(x0, x0 + length + 1e-9, step)
    ys = np.interp(xs, [x0, x0 + taper, x0 + length - taper, x0 + length],
                   [y_edge, y_line, y_line, y_edge])  # fmt: skip
    return np.stack([xs, ys], 1)


PATH = ReferencePath.from_points(np.array([0.0, 500.0]), np.array([-1.75, -1.75]))


def test_the_merge_area_is_the_open_lane_beside_the_taper_in():
    area = taper_merge_area(PATH, _taper(), 3.5)
    # from the first bollard (x = 200) to the first on the closure line (x = 230), one lane
    # wide on the open (left) side of the line: y in [-0.2, 3.3]
    x0, y0, x1, y1 = area.bounds
    assert (x0, x1) == (pytest.approx(200.0, abs=1e-6), pytest.approx(230.0, abs=1e-6))
    assert (y0, y1) == (pytest.approx(-0.2, abs=1e-6), pytest.approx(3.3, abs=1e-6))
    assert area.area == pytest.approx(30.0 * 3.5, rel=1e-6)


def test_moved_bollards_move_the_area_and_too_few_give_none():
    area = taper_merge_area(PATH, _taper(x0=190.0), 3.5)
    assert area.bounds[0] == pytest.approx(190.0, abs=1e-6)
    assert taper_merge_area(PATH, _taper()[:2], 3.5) is None
    straight = np.stack([np.arange(200.0, 300.0, 3.0), np.full(34, -0.2)], 1)
    assert taper_merge_area(PATH, straight, 3.5) is None  # no taper: nothing to merge along
    far = _taper() + np.array([0.0, 40.0])
    assert taper_merge_area(PATH, far, 3.5) is None  # another road's bollards


def test_pet_through_the_merge_area_is_the_gap_between_the_two_cars():
    # the ego merges through the area at 10 m/s, a car in the open lane follows at 10 m/s,
    # 25 m (2.5 s) behind; both 4.5 m long: the ego's rear leaves x = 230 when its centre is at
    # 232.25, the follower's front reaches x = 200 when its centre is at 197.75
    area = taper_merge_area(PATH, _taper(), 3.5)
    occ = crit.Occupancy([("roadworks-taper-merge", area)], dt=0.05)
    for k in range(0, 200):
        t = round(k * 0.05, 9)
        xe, xc = 180.0 + 10.0 * t, 155.0 + 10.0 * t
        polys = rectangles(np.array([xe, xc]), np.array([1.75, 1.75]), np.zeros(2),
                           np.full(2, 4.5), np.full(2, 1.8))  # fmt: skip
        occ.observe(t, ["EGO", "car"], polys)
    pet, name, other = occ.pet("EGO")
    # leaves at (232.25 - 180) / 10 = 5.225 s, enters at (197.75 - 155) / 10 = 4.275 s: they
    # overlap in time (a 30 m area, 25 m gap), PET 0; a 40 m gap opens it
    assert (pet, name, other) == (0.0, "roadworks-taper-merge", "car")
    occ = crit.Occupancy([("roadworks-taper-merge", area)], dt=0.05)
    for k in range(0, 200):
        t = round(k * 0.05, 9)
        xe, xc = 180.0 + 10.0 * t, 120.0 + 10.0 * t
        polys = rectangles(np.array([xe, xc]), np.array([1.75, 1.75]), np.zeros(2),
                           np.full(2, 4.5), np.full(2, 1.8))  # fmt: skip
        occ.observe(t, ["EGO", "car"], polys)
    pet, name, other = occ.pet("EGO")
    # the ego's rear leaves at 5.225 s, the car's front enters at (197.75 - 120) / 10 = 7.775 s
    assert name == "roadworks-taper-merge" and other == "car"
    assert pet == pytest.approx(7.775 - 5.225, abs=0.05 + 1e-9)
    assert math.isfinite(pet)
