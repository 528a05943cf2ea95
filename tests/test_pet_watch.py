"""PET's occupancy watched only along the egos' routes (issue 17): the same PET as watching every
conflict area of the net, and an ego that leaves its routes' corridor is counted, not hidden."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from cosim.criticality import Occupancy, route_watch
from cosim.geometry import rectangles


def _squares():
    return [(f"a{i}", shapely.box(10.0 * i, 0.0, 10.0 * i + 4.0, 4.0)) for i in range(3)]


def test_an_ego_entering_an_unwatched_area_watches_it_from_then_and_is_counted():
    occ, full = Occupancy(_squares(), 0.1, np.array([0])), Occupancy(_squares(), 0.1)

    def car(x):
        one = np.ones(1)
        return rectangles(x * one, 2.0 * one, 0.0 * one, one, one)

    for k in range(60):
        t = round(0.1 * k, 9)
        x_car = 2.0 + 0.5 * k  # in a0 at t 0-0.5, a1 at 1.5-2.5, a2 at 3.5-4.5
        x_ego = -8.0 + 0.5 * k  # 10 m (2 s) behind it
        for o in (occ, full):
            o.observe(t, ["car"], car(x_car))
            o.observe(t, ["ego"], car(x_ego), everywhere=True)
    assert occ.late == {1: 3.5, 2: 5.5}  # the ego's first step in a1 and in a2
    assert occ.late_entries("ego") == 2 and full.late_entries("ego") == 0
    # a0 was watched from the start: every interval the same as with every area watched
    assert occ.intervals[(0, "car")] == full.intervals[(0, "car")]
    assert occ.intervals[(0, "ego")] == full.intervals[(0, "ego")]
    # the car's passage through a1 and a2 was before the ego's entry: not in the watched record
    assert (1, "car") not in occ.intervals and (2, "car") not in occ.intervals
    # in every area the car leaves 1 s before the ego enters: PET 1 s (the first area's)
    assert full.pet("ego") == occ.pet("ego") == (pytest.approx(1.0), "a0", "car")


def test_the_watch_with_every_area_watched_is_the_plain_occupancy():
    """`watched` None and `watched` = all areas record the same intervals as before."""
    rng = np.random.default_rng(3)
    a, b = Occupancy(_squares(), 0.1), Occupancy(_squares(), 0.1, np.arange(3))
    for k in range(40):
        x = rng.uniform(-5.0, 30.0, 8)
        polys = rectangles(x, rng.uniform(-2.0, 6.0, 8), rng.uniform(-3, 3, 8), 2.0, 1.0)
        ids = [f"v{i}" for i in range(8)]
        a.observe(0.1 * k, ids, polys)
        b.observe(0.1 * k, ids, polys)
    assert a.intervals and a.intervals == b.intervals and not b.late


@pytest.mark.sumo
@pytest.mark.slow
def test_pet_along_the_routes_is_pet_over_every_area(tmp_path, monkeypatch):
    """A run on a generated 5 x 5 grid with traffic: watching the areas along the ego's route
    drops most of the net's areas and gives the ego the same occupancy record (its own and the
    other road users' intervals in every area it entered) and the same metrics as watching
    every area."""
    import cosim.loop as loop
    from cosim.metrics import run_metrics
    from hdmap.network import RoadNetwork
    from tests.golden_runs import strip_wall_clock
    from tests.test_scale import _grid_scenario

    scen = _grid_scenario(tmp_path).with_overrides(duration=30.0)
    net = RoadNetwork.from_file(scen.net_file)
    areas = loop.conflict_areas(net)
    kept = route_watch(areas, net, [e.route for e in scen.egos])
    assert 0 < len(kept) < 0.5 * len(areas)

    def run():
        res = loop.CoSimulation(scen).run()
        return res, strip_wall_clock(run_metrics(res))

    monkeypatch.setattr(loop, "route_watch", lambda *a, **k: None)
    ref_res, ref_m = run()
    monkeypatch.undo()
    res, m = run()
    ego = scen.egos[0].id
    occ, ref = res.clearance.occupancy, ref_res.clearance.occupancy
    entered = {a for a, u in ref.intervals if u == ego}
    assert entered and not occ.late
    for a in entered:
        here = {u: iv for (b, u), iv in occ.intervals.items() if b == a}
        there = {u: iv for (b, u), iv in ref.intervals.items() if b == a}
        assert here == there and len(there) >= 1
    assert m == ref_m
    assert m["egos"][ego]["pet_unwatched"] == 0


def test_watching_areas_at_run_time_makes_them_late_from_then():
    """`watch` (a route given at run time): the areas not yet watched are watched from t on."""
    occ = Occupancy(_squares(), 0.1, np.array([0]))
    one = np.ones(1)
    occ.observe(0.0, ["car"], rectangles(12.0 * one, 2.0 * one, 0.0 * one, one, one))
    occ.watch([0, 2], 0.5)
    occ.observe(0.6, ["car"], rectangles(22.0 * one, 2.0 * one, 0.0 * one, one, one))
    assert occ.late == {2: 0.5}  # a0 was watched already, a1 is not asked for
    assert (1, "car") not in occ.intervals and occ.intervals[(2, "car")] == [[0.6, 0.6]]
    assert occ.late_entries("car") == 1 and occ.version == 2
