"""The co-simulator's per-step paths of issue 17's loop-cost work against the code they replace
(`cosim.cycle.set_legacy`): the same logs, events, metrics and records, bit for bit, on real
runs, and the pieces (clearances and criticality, headway, the controller's closest point) on
random inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from golden_runs import strip_wall_clock

from cosim import control, criticality
from cosim.clearance import ClearanceMonitor
from cosim.cycle import set_legacy
from cosim.recorder import NONDETERMINISTIC_COLUMNS
from cosim.world import ActorArrays, StaticObject, WorldSnapshot
from hdmap.polyline import closest_on_polyline
from v2x.plan import ObjectClass


def _run(scen, legacy: bool):
    from cosim.loop import CoSimulation

    set_legacy(legacy)
    try:
        return CoSimulation(scen).run()
    finally:
        set_legacy(False)


@pytest.mark.sumo
@pytest.mark.parametrize(
    "name, duration",
    [
        pytest.param("urban-vru", 20.0, marks=pytest.mark.slow),
        pytest.param("roundabout-platoon", 30.0, marks=pytest.mark.slow),
        pytest.param("roadworks", 20.0, marks=pytest.mark.slow),
        pytest.param("grid", 12.0, marks=pytest.mark.slow),
    ],
)
def test_shared_paths_give_the_legacy_run(name, duration, tmp_path):
    """Log (without its wall-clock columns), events, metrics, occupancy intervals (of the areas
    the egos entered), closest approaches, V2X figures and traffic: identical with the shared
    paths and without."""
    from cosim.metrics import run_metrics
    from cosim.scenario import load_scenario

    if name == "grid":
        from test_scale import _grid_scenario

        scen = _grid_scenario(tmp_path)
    else:
        scen = load_scenario(name)
    scen = scen.with_overrides(duration=duration)
    ref, new = _run(scen, True), _run(scen, False)
    wall = (*NONDETERMINISTIC_COLUMNS, "solver_time")
    cols = [c for c in ref.log.columns if c not in wall]
    assert len(ref.log) > 100
    assert ref.log[cols].equals(new.log[cols])
    assert ref.events == new.events
    assert ref.traffic.equals(new.traffic)
    assert ref.v2x == new.v2x
    # the legacy run watches every conflict area (criticality.WATCH_ALL), the shared one those
    # along the egos' routes: the same intervals in every area an ego entered (all PET reads)
    egos = {e.id for e in scen.egos}
    occ_ref, occ_new = ref.clearance.occupancy, new.clearance.occupancy
    entered = {a for a, u in occ_ref.intervals if u in egos}
    assert entered == {a for a, u in occ_new.intervals if u in egos}
    assert {k: v for k, v in occ_ref.intervals.items() if k[0] in entered} == {
        k: v for k, v in occ_new.intervals.items() if k[0] in entered
    }
    assert all(occ_ref.intervals[k] == v for k, v in occ_new.intervals.items())
    assert ref.clearance.vru_closest == new.clearance.vru_closest
    assert strip_wall_clock(run_metrics(ref)) == strip_wall_clock(run_metrics(new))
    # the run exercises what is compared
    assert np.isfinite(ref.log["d_nearest"]).any()
    if name != "grid":
        assert np.isfinite(ref.log["ttc"]).any()
    else:
        assert ref.traffic.groupby("t").size().max() > 30
    if name == "urban-vru":
        assert (ref.log["decel_vru"] > 0).any() and ref.clearance.vru_closest
    if name in ("urban-vru", "grid"):
        assert ref.clearance.occupancy.intervals
    if name == "roadworks":
        assert ref.statics


class _Crowd:
    """A population of road users with uids; each step some move, some stand still (the
    occupancy's look-up of moved footprints only), some are absent, and the ego may be one of
    them."""

    def __init__(self, rng, m: int = 60) -> None:
        self.rng = rng
        self.ids = [f"v{i}" for i in range(m)]
        self.ids[0] = "EGO"
        self.vru = rng.random(m) < 0.3
        self.pose = np.column_stack(
            [rng.uniform(-30, 30, (m, 2)), rng.uniform(-math.pi, math.pi, m)]
        )
        self.length = np.where(self.vru, 0.5, rng.uniform(3.5, 12.0, m))
        self.width = np.where(self.vru, 0.6, rng.uniform(1.6, 2.5, m))

    def snapshot(self, t: float, uid: bool) -> WorldSnapshot:
        rng, m = self.rng, len(self.ids)
        move = rng.random(m) < 0.5
        self.pose[move] += rng.normal(0, [1.0, 1.0, 0.2], (int(move.sum()), 3))
        n = int(rng.choice([0, 1, 3, 12, 40, m]))
        k = np.sort(rng.choice(m, n, replace=False))
        vru = self.vru[k]
        return WorldSnapshot(
            t=t,
            actors=ActorArrays(
                ids=tuple(self.ids[i] for i in k),
                cls=tuple(ObjectClass.PEDESTRIAN if v else ObjectClass.VEHICLE for v in vru),
                x=self.pose[k, 0].copy(),
                y=self.pose[k, 1].copy(),
                heading=self.pose[k, 2].copy(),
                speed=np.where(rng.random(n) < 0.2, 0.0, rng.uniform(0, 12, n)),
                accel=np.zeros(n),
                length=self.length[k],
                width=self.width[k],
                is_vru=vru,
                uid=k.astype(np.int64) if uid else None,
            ),
            statics=(),
            collisions=(),
            ego_front={},
        )


@pytest.mark.parametrize("uid", [True, False])
@pytest.mark.parametrize("seed", range(3))
def test_assess_is_measure_then_criticality(seed, uid):
    """On random crowded snapshots (overlaps, VRUs, standing cars, statics, areas; the ego in
    the snapshot or not, empty snapshots), two monitors fed the same steps agree on every
    value and record: one ego after the other by `measure` and `criticality`, and by `assess`
    (one ego) or `assess_all` (two or three at once)."""
    rng = np.random.default_rng(seed)
    statics = (
        StaticObject("b1", "bollard", 3.0, 1.0, 0.3, ()),
        StaticObject("o1", "occluder", -6.0, 4.0, 0.0, ((-8, 3), (-4, 3), (-4, 5), (-8, 5))),
    )
    areas = [(f"a{i}", shapely.box(x, y, x + 6, y + 3)) for i, (x, y) in enumerate(
        rng.uniform(-25, 20, (6, 2)).tolist()
    )]  # fmt: skip
    ref = ClearanceMonitor(statics, areas, 0.05)
    new = ClearanceMonitor(statics, areas, 0.05)
    seen = {"overlap": 0, "ttc": 0, "decel": 0}
    crowd = _Crowd(rng)
    for k in range(80):
        t = round(0.05 * k, 9)
        snap = crowd.snapshot(t, uid)
        want, poses = [], []
        for ego in ("EGO", "E2", "E3")[: 1 + k % 3]:  # one, two or three egos at once
            cx, cy = rng.uniform(-10, 10, 2)
            args = (ego, t, cx, cy, rng.uniform(-3, 3), rng.uniform(0, 15), 4.5, 1.9)
            front = (cx + 2.0, cy)
            c_ref = ref.measure(ego, *args[2:5], *args[6:8], snap)
            k_ref = ref.criticality(*args, front, snap)
            want.append((c_ref, k_ref))
            poses.append((ego, *args[2:], front))
            seen["overlap"] += bool(c_ref.new_overlaps)
            seen["ttc"] += math.isfinite(k_ref.ttc)
            seen["decel"] += k_ref.decel_vru > 0
        if len(poses) == 1:
            assert [new.assess(poses[0][0], t, *poses[0][1:], snap)] == want
        else:
            assert new.assess_all(t, poses, snap) == want
    assert new.occupancy.intervals == ref.occupancy.intervals and ref.occupancy.intervals
    assert new.vru_closest == ref.vru_closest and ref.vru_closest
    assert new._overlaps == ref._overlaps
    assert min(seen.values()) > 0, seen


@pytest.mark.parametrize("seed", range(3))
def test_headway_is_the_legacy_headway(seed):
    rng = np.random.default_rng(seed)
    for _ in range(300):
        n = int(rng.integers(0, 30))
        o = [rng.uniform(-40, 40, n), rng.uniform(-8, 8, n), rng.uniform(-4, 4, n)]
        size = [rng.uniform(3, 12, n), rng.uniform(1.5, 2.6, n)]
        args = (rng.uniform(-5, 5), rng.uniform(-2, 2), rng.uniform(-1, 1), 4.5, 1.9)
        speed = float(rng.choice([0.0, 0.05, rng.uniform(0.1, 20)]))
        got = criticality.headway(*args, speed, o[0], o[1], o[2], *size)
        criticality.LEGACY = True
        try:
            want = criticality.headway(*args, speed, o[0], o[1], o[2], *size)
        finally:
            criticality.LEGACY = False
        assert got == want


def test_controller_closest_point_is_closest_on_polyline():
    """The cached segments give `closest_on_polyline`'s segment and fraction exactly, also on
    zero-length segments (a standing trajectory) and a one-point trajectory."""
    from cosim.control import TrackingController
    from cosim.scenario import load_scenario

    scen = load_scenario("urban-vru")
    ctrl = TrackingController(scen.vehicle, scen.control)
    rng = np.random.default_rng(7)

    class Traj:
        def __init__(self, x, y):
            self.x, self.y = x, y

    for m in (1, 2, 5, 40):
        xs = np.cumsum(rng.uniform(0, 2, m) * (rng.random(m) < 0.8))
        ys = np.cumsum(rng.normal(0, 0.3, m))
        traj = Traj(xs, ys)
        for _ in range(50):
            px, py = rng.uniform(-5, xs[-1] + 5), rng.uniform(-5, 5)
            assert ctrl._closest(traj, px, py) == closest_on_polyline(xs, ys, px, py)[:2]
    assert control.LEGACY is False
