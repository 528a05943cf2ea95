"""PET at the roadworks taper merge (cosim.features.roadworks.conflict, cosim.criticality):
the merge area's geometry in closed form, a known PET through it, and the area as the run's
conflict area."""

from __future__ import annotations

import numpy as np
import pytest

from cosim import criticality as crit
from cosim.features.roadworks.conflict import taper_merge_area, taper_merge_cells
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


def _follow(cells, gap: float, speed: float = 10.0):
    """The ego and a car following it `gap` [m] (centres) behind at the same speed, both 4.5 m
    long, through the merge area; (PET, area, other) of the ego."""
    occ = crit.Occupancy(cells, dt=0.05)
    for k in range(0, 400):
        t = round(k * 0.05, 9)
        xe = 180.0 + speed * t
        polys = rectangles(np.array([xe, xe - gap]), np.array([1.75, 1.75]), np.zeros(2),
                           np.full(2, 4.5), np.full(2, 1.8))  # fmt: skip
        occ.observe(t, ["EGO", "car"], polys)
    return occ.pet("EGO")


def test_the_merge_area_comes_in_cells_along_the_road():
    cells = taper_merge_cells(PATH, _taper(), 3.5)
    assert len(cells) == 6
    assert sum(c.area for c in cells) == pytest.approx(30.0 * 3.5, rel=1e-6)
    assert [c.bounds[0] for c in cells] == pytest.approx([200.0, 205, 210, 215, 220, 225])
    assert taper_merge_cells(PATH, _taper()[:2], 3.5) == []


@pytest.mark.parametrize("gap,speed", [(25.0, 10.0), (12.0, 13.89), (40.0, 8.0)])
def test_pet_at_the_merge_is_the_time_gap_of_a_follower(gap, speed):
    cells = [(f"m#{i}", c) for i, c in enumerate(taper_merge_cells(PATH, _taper(), 3.5))]
    pet, area, other = _follow(cells, gap, speed)
    # closed form: the follower's front reaches a cell's start (gap - 4.5) / v after the ego's
    # rear left its end, less the cell's length: PET = (gap - 4.5 - 5) / v, 0 when the gap
    # leaves less than a cell. Sampled every 0.05 s, the last sample in and the first one in
    # are up to a step late and early: the measured PET is up to two steps longer
    expect = max((gap - 4.5 - 5.0) / speed, 0.0)
    assert other == "car" and area.startswith("m#")
    assert expect - 1e-9 <= pet <= expect + 0.1 + 1e-9
    # the whole 30 m stretch as one area: both in it at once unless the gap exceeds it
    whole = [("m", taper_merge_area(PATH, _taper(), 3.5))]
    expect = max((gap - 4.5 - 30.0) / speed, 0.0)
    assert expect - 1e-9 <= _follow(whole, gap, speed)[0] <= expect + 0.1 + 1e-9


@pytest.mark.sumo
@pytest.mark.slow
def test_a_roadworks_run_measures_pet_at_the_taper_merge():
    from cosim.loop import CoSimulation
    from cosim.metrics import run_metrics
    from cosim.scenario import load_scenario

    res = CoSimulation(load_scenario("roadworks").with_overrides(duration=22.0)).run()
    occ = res.clearance.occupancy
    names = [n for n, _ in occ.areas]
    taper = [i for i, n in enumerate(names) if n.startswith("roadworks-taper-merge#")]
    assert [names[i] for i in taper] == [f"roadworks-taper-merge#{k}" for k in range(6)]
    # the ego (closed lane first, merging) passes the cells in driving order
    entered = [occ.intervals[(i, "EGO")][0][0] for i in taper if (i, "EGO") in occ.intervals]
    assert len(entered) >= 3 and entered == sorted(entered)
    m = run_metrics(res)["egos"]["EGO"]
    pet = min(
        crit.pet_of_intervals(
            [tuple(v) for v in occ.intervals[(i, "EGO")]], [tuple(v) for v in ivs]
        )
        for i in taper
        if (i, "EGO") in occ.intervals
        for (j, u), ivs in occ.intervals.items()
        if j == i and u != "EGO"
    )
    assert m["pet_min"] <= pet
    if m["pet_area"].startswith("roadworks-taper-merge#"):
        assert m["pet_min"] == pet
