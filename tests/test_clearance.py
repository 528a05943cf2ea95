"""Clearances and geometric collisions: closed forms on hand-built snapshots, and a real crash."""

import dataclasses
import math

import numpy as np
import pytest

from cosim.clearance import ClearanceMonitor
from cosim.links import PlannerLink
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import load_scenario
from cosim.world import ActorArrays, StaticObject, WorldSnapshot
from planners.lane_follow import LaneFollowPlanner
from v2x.plan import ObjectClass


def snapshot(actors, statics=()):
    ids = tuple(a[0] for a in actors)
    cls = tuple(a[1] for a in actors)
    arr = np.array([a[2:] for a in actors], dtype=float).reshape(-1, 5)
    n = len(actors)
    return WorldSnapshot(
        t=0.0,
        actors=ActorArrays(
            ids=ids,
            cls=cls,
            x=arr[:, 0],
            y=arr[:, 1],
            heading=arr[:, 2],
            speed=np.zeros(n),
            accel=np.zeros(n),
            length=arr[:, 3],
            width=arr[:, 4],
            is_vru=np.array([c.is_vru for c in cls], dtype=bool),
        ),
        statics=tuple(statics),
        collisions=(),
        ego_front={},
    )


def test_clearance_between_aligned_cars_is_the_gap():
    snap = snapshot(
        [
            ("EGO", ObjectClass.VEHICLE, 0, 0, 0, 4, 2),
            ("A", ObjectClass.VEHICLE, 10, 0, 0, 4, 2),
            ("P", ObjectClass.PEDESTRIAN, 0, 5, 0, 0.5, 0.5),
        ]
    )
    c = ClearanceMonitor(()).measure("EGO", 0.0, 0.0, 0.0, 4.0, 2.0, snap)
    assert c.nearest == pytest.approx(min(6.0, 5 - 1 - 0.25)) and c.nearest_id == "P"
    assert c.vru == pytest.approx(3.75)
    assert c.new_overlaps == ()


def test_rotated_neighbour_and_bollard():
    snap = snapshot(
        [
            ("EGO", ObjectClass.VEHICLE, 0, 0, 0, 4, 2),
            ("B", ObjectClass.VEHICLE, 0, 10, math.pi / 2, 4, 2),
        ]
    )
    bollard = StaticObject(id="b", kind="bollard", x=5.0, y=0.0, radius=0.15)
    c = ClearanceMonitor((bollard,)).measure("EGO", 0.0, 0.0, 0.0, 4.0, 2.0, snap)
    assert c.nearest == pytest.approx(2.85, abs=0.01) and c.nearest_id == "b"  # polygonised disc
    assert math.isinf(c.vru)


def test_overlap_episodes_are_reported_once_each():
    mon = ClearanceMonitor(())
    at = lambda x: snapshot(
        [("EGO", ObjectClass.VEHICLE, 0, 0, 0, 4, 2), ("A", ObjectClass.VEHICLE, x, 0, 0, 4, 2)]
    )
    assert mon.measure("EGO", 0, 0, 0, 4, 2, at(3.0)).new_overlaps == (("A", "road user"),)
    assert mon.measure("EGO", 0, 0, 0, 4, 2, at(3.5)).new_overlaps == ()
    assert mon.measure("EGO", 0, 0, 0, 4, 2, at(50.0)).new_overlaps == ()  # separated, far away
    assert mon.measure("EGO", 0, 0, 0, 4, 2, at(3.0)).new_overlaps == (("A", "road user"),)


class Blind(PlannerLink):
    """lane-follow that sees nothing: it will not brake for the pedestrian."""

    def __init__(self):
        self.inner = LaneFollowPlanner()

    def submit(self, req):
        pass

    def result(self, req):
        return self.inner.plan(dataclasses.replace(req, objects=()))


@pytest.mark.slow
@pytest.mark.sumo
def test_a_blind_ego_hits_the_pedestrian_and_the_run_says_so():
    scen = load_scenario("wet-evasion").with_overrides(duration=25.0)
    res = CoSimulation(scen, link_factory=lambda spec: Blind()).run()
    hits = [e for e in res.events if e.kind.startswith("collision")]
    assert any("PED" in e.detail for e in hits)
    m = run_metrics(res)
    assert m["egos"]["EGO"]["collisions"] >= 1 and m["run"]["collisions"] >= 1
    assert m["egos"]["EGO"]["min_dist_vru"] == 0.0


def _walker_snapshot(y: float) -> WorldSnapshot:
    """The ego (4 x 2 m) at the origin heading +x, and a 0.5 m walker 22.3 m ahead of its
    centre, y to its left, walking right (-y) at 1.2 m/s."""
    snap = snapshot(
        [
            ("EGO", ObjectClass.VEHICLE, 0, 0, 0, 4, 2),
            ("P", ObjectClass.PEDESTRIAN, 22.3, y, -math.pi / 2, 0.5, 0.5),
        ]
    )
    speed = np.array([10.0, 1.2])
    return dataclasses.replace(snap, actors=dataclasses.replace(snap.actors, speed=speed))


@pytest.mark.parametrize("margin", [0.0, 1.5, 3.0, 3.5])
def test_the_vru_conflict_margin_decides_which_walker_is_in_conflict(margin):
    # the zone is 20.05 .. 20.55 m ahead of the front (2, 0); the ego at 10 m/s has left it at
    # (20.55 + 4) / 10 = 2.455 s; the walker, 8 m off, enters the band |y| <= 1.25 m at
    # (8 - 1.25) / 1.2 = 5.625 s: a predicted PET of 3.17 s, in conflict for a margin above it
    snap = _walker_snapshot(8.0)
    c = ClearanceMonitor((), vru_margin=margin).criticality(
        "EGO", 0.0, 0.0, 0.0, 0.0, 10.0, 4.0, 2.0, (2.0, 0.0), snap
    )
    pet = (8.0 - 1.25) / 1.2 - (20.55 + 4.0) / 10.0
    expected = 100.0 / (2.0 * 20.05) if margin > pet else 0.0
    assert c.decel_vru == pytest.approx(expected, rel=1e-12)


def test_the_scenario_names_the_vru_conflict_margin():
    from cosim.scenario import SimSettings

    assert SimSettings().vru_conflict_margin == 1.5
    with pytest.raises(ValueError, match="vru_conflict_margin"):
        SimSettings(vru_conflict_margin=-0.1)


def test_unavoidable_time_counts_the_steps_at_the_bound():
    import pandas as pd

    from cosim.criticality import DECEL_UNAVOIDABLE
    from cosim.metrics import criticality_metrics

    decel = [0.0, DECEL_UNAVOIDABLE, DECEL_UNAVOIDABLE, 9.8, float("nan"), DECEL_UNAVOIDABLE]
    n = len(decel)
    rows = pd.DataFrame(
        {
            "t": np.arange(n) * 0.05,
            "ttc": np.full(n, np.inf),
            "ttc_other": [""] * n,
            "thw": np.full(n, np.inf),
            "drac": np.zeros(n),
            "decel_vru": decel,
        }
    )
    m = criticality_metrics(rows, 0.05, 1.5, None, "EGO")
    assert m["decel_vru_unavoidable_time"] == pytest.approx(3 * 0.05)
    assert m["decel_vru_max"] == DECEL_UNAVOIDABLE
