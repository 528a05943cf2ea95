"""Issue 22's second round outside the EXP1 solver gives the answers of the code before it (main
e6d6111), bit for bit: the pull-away recurrence on Python floats, the VRU clearances of every
fresh report at once, the rollout check straight from the compiled rollout's outputs, the
plan's samples. Each fast path is compared with its module's `LEGACY` path on the same inputs;
a closed loop past a zebra with walkers at the kerbs compares whole plans. Synthetic requests,
no SUMO."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from exp1_helpers import (
    arc_reference,
    assert_same_plans,
    closed_loop,
    ego_state,
    legacy_and_fast,
    lost_walkers_near_two_crossings,
    replan_with_switches,
    request,
)

from planners.ca_mpc import spline, zebra
from planners.ca_mpc.keepout import Stale, conflicts, pull_away
from planners.ca_mpc.predict import Track, predict
from planners.ca_mpc.settings import CaMpcSettings
from planners.ca_mpc.switches import ROUND2
from v2x.plan import Crossing, ObjectClass


def _both(fn):
    """(fn() with the legacy paths, fn() with the fast ones)."""
    return legacy_and_fast(ROUND2, fn)


@pytest.mark.parametrize("seed", range(4))
def test_pull_away_on_floats_is_the_numpy_recurrence(seed):
    """From standing, rolling, braking (a0 < 0), above the cap, a0 above a_max, a cap per stage
    and none at all: the same speeds and distances, bit for bit."""
    rng = np.random.default_rng(seed)
    for _ in range(60):
        n = int(rng.integers(0, 40))
        v0 = float(rng.choice([0.0, -0.0, rng.uniform(-0.5, 12.0)]))
        a0 = float(rng.uniform(-4.0, 4.0))
        cap = rng.uniform(0.0, 14.0, n + 1) if rng.random() < 0.3 else float(rng.uniform(0, 14))
        args = (v0, a0, cap, n, 0.2, float(rng.uniform(0.5, 3.0)), float(rng.uniform(0.5, 6.0)))
        (v_old, d_old), (v_new, d_new) = _both(lambda a=args: pull_away(*a))
        assert v_old.dtype == v_new.dtype and v_old.shape == v_new.shape
        assert np.array_equal(v_old, v_new) and np.array_equal(d_old, d_new)


def _vru(rng, i: int, stale_age: float):
    """A walker (standing or walking) or a cyclist around the car, reported `stale_age` s ago
    for some."""
    cls = ObjectClass.CYCLIST if i % 3 == 2 else ObjectClass.PEDESTRIAN
    x, y = rng.uniform(-8.0, 25.0), rng.uniform(-6.0, 6.0)
    v = rng.normal(size=2) * (4.0 if cls is ObjectClass.CYCLIST else 1.2) * (i % 4 != 0)
    size = (1.8, 0.6) if cls is ObjectClass.CYCLIST else (0.3, 0.6)
    t = -stale_age if i % 2 else 0.0
    tr = Track(("cpm", 900, i), cls, t, x, y, *v, *size, (0.04, 0.0, 0.04))
    return predict([tr], 0.0, 35, 0.2, 0.15)[0]


@pytest.mark.parametrize("seed", range(6))
def test_conflicts_of_every_vru_at_once_equal_one_at_a_time(seed):
    """Walkers and cyclists ahead, beside and behind the car, some of old reports; a motion of
    16 stages with and without the moving mask, a margin around their clearances, no stale
    rule, the stale rule and the strict (reachable-set) one, and a vehicle among them: the same
    keys."""
    rng = np.random.default_rng(seed)
    req = request(0.0, ego_state(0.0, 0.0, 0.0, 2.0), arc_reference(None), 6.0, [])
    preds = [_vru(rng, i, 1.5) for i in range(14)]
    car = Track(("cpm", 900, 99), ObjectClass.VEHICLE, 0.0, 5.0, 0.0, 0, 0, 4, 2, (0.1, 0, 0.1))
    preds.append(predict([car], 0.0, 35, 0.2, 0.15)[0])
    k = 16
    xs = np.cumsum(rng.uniform(0.0, 1.5, k)) - 1.0
    ys = rng.normal(size=k) * 0.3
    hs = rng.normal(size=k) * 0.1
    moving = rng.random(k) > 0.2
    stales = (None, Stale(0.5, 1.0, 1.0), Stale(0.0, 0.5, np.inf, strict=True))
    hits = 0
    for margin in (0.3, 0.5, 1.0, 2.5):
        for mv in (None, moving):
            for stale in stales:
                old, new = _both(lambda: conflicts(req, preds, xs, ys, hs, margin, mv, stale))
                assert old == new
                hits += len(new)
    assert hits > 0  # some VRUs conflict


def test_rollout_check_from_the_compiled_outputs_is_the_row_vectors():
    """Random inputs around a cycle's guess, finite and not, with a stop line within reach and
    without: the same violation (the number, so the same decisions)."""
    from planners.ca_mpc.planner import CaMpcPlanner

    walker = (7, ObjectClass.PEDESTRIAN, 20.0, -1.0, 0.0, 0.6, 0.3, 0.6)
    p = CaMpcPlanner(CaMpcSettings(v_ref_from_target=True))
    reqs, _, _ = closed_loop(
        p, arc_reference(None), ego_state(0.0, 0.0, 0.0, 6.0), 6.0, 3, lambda t: [walker]
    )
    solver = p.solver
    assert solver._rollout.compiled and solver._plain_rows()
    cyc = p.last_cycle
    w0, _, _ = p.local.guess(cyc)
    rng = np.random.default_rng(0)
    lay = solver.layout
    for i in range(40):
        xs, us = lay.split(np.array(w0))
        us = us + rng.normal(size=us.shape) * (0.5 if i % 2 else 3.0)
        if i % 10 == 9:
            us[3, 0] = np.nan if i % 20 == 9 else np.inf
        w = lay.join(xs, us)
        for s_max in (np.inf, cyc.x_init[6] + 5.0, cyc.x_init[6] + 30.0):
            old, new = _both(lambda: solver.rollout_violation(w, cyc.params, cyc.x_init, s_max))
            assert old == new or (np.isnan(old) and np.isnan(new))


def test_planner_past_a_zebra_with_walkers_at_the_kerbs_plans_the_same_bit_for_bit():
    """The default CA-MPC planner in closed loop up to a zebra with a walker stepping onto it,
    others at its kerbs and one on the pavement beside the lane (the VRU guard and the
    pull-away checks run): with the second round's legacy switches on, the same trajectories
    and statuses."""
    from planners.ca_mpc.planner import CaMpcPlanner

    half = 6.0
    c = Crossing(
        s_in=40.0,
        s_out=44.0,
        x=np.array([40.0, 44.0, 44.0, 40.0]),
        y=np.array([-half, -half, half, half]),
    )
    ref = dataclasses.replace(arc_reference(None, b_left=4.8, b_right=1.6), crossings=(c,))

    def objects(t):
        return [
            (7, ObjectClass.PEDESTRIAN, 41.0, -7.5 + 1.3 * t, 0.0, 1.3, 0.3, 0.6),
            (8, ObjectClass.PEDESTRIAN, 46.0, 7.0, 0.0, 0.0, 0.3, 0.6),
            (9, ObjectClass.PEDESTRIAN, 30.0, 6.5, 1.2, -0.3, 0.3, 0.6),
            (10, ObjectClass.CYCLIST, 12.0 + 4.0 * t, -2.2, 4.0, 0.0, 1.8, 0.6),
            (5, ObjectClass.STATIC, 20.0, 3.5, 0.0, 0.0, 1.0, 1.0),
        ]

    cfg = CaMpcSettings(v_ref_from_target=True)
    new = CaMpcPlanner(cfg)
    reqs, trajs, _ = closed_loop(new, ref, ego_state(0.0, 0.0, 0.0, 6.0), 6.0, 40, objects)
    old = CaMpcPlanner(cfg)

    def set_legacy(on: bool) -> None:
        for m in ROUND2:
            m.LEGACY = on

    got, stops = replan_with_switches(old, reqs, set_legacy)
    assert_same_plans(got, trajs)
    assert old.stats.statuses == new.stats.statuses
    assert stops > 0  # the car yields at the zebra in some cycles


@pytest.mark.parametrize("seed", range(3))
def test_projections_hermite_and_split_without_wrappers_are_the_same(seed):
    """`project_on_reference` (signed zeros, repeated points, a memo hit), `hermite` on one
    and on five channels, `gradient`, `Layout.split` and `profile_guess`: with the wrappers
    (LEGACY2 / LEGACY) and without, the same numbers."""
    from planners.ca_mpc.problem import Layout

    rng = np.random.default_rng(seed)
    ref = arc_reference(1.0 / rng.uniform(30.0, 80.0))
    px = [0.0, -0.0, 5.0, 5.0, *rng.uniform(-5.0, 60.0, 6)]
    py = [-0.0, 0.0, 1.0, 1.0, *rng.uniform(-4.0, 4.0, 6)]
    for _ in range(2):  # the second time from the memo
        (so, do), (sn, dn) = _both(lambda: spline.project_on_reference(ref, px, py))
        assert np.array_equal(so, sn) and np.array_equal(do, dn)
        assert [math.copysign(1, v) for v in do] == [math.copysign(1, v) for v in dn]
    knots = np.sort(rng.uniform(0.0, 50.0, 6))
    for shape in ((6,), (5, 6)):
        vals, slopes = rng.normal(size=shape), rng.normal(size=shape)
        old, new = _both(lambda: spline.hermite(vals, slopes, knots))
        assert old.shape == new.shape and np.array_equal(old, new)
        old, new = _both(lambda: spline.gradient(vals, knots))
        assert np.array_equal(old, new)
    lay = Layout(CaMpcSettings())
    w = rng.normal(size=lay.nw)
    (xo, uo), (xn, un) = _both(lambda: lay.split(w))
    assert np.array_equal(xo, xn) and np.array_equal(uo, un)


@pytest.mark.parametrize("seed", range(3))
def test_lost_walkers_paths_kept_per_report_pin_the_same(seed):
    """Walkers near two crossings, reports of several ages, asked again and again (the paths'
    distances from the memo): the same tracks as measuring every path every time."""
    ref, tracks = lost_walkers_near_two_crossings(seed)
    rule = zebra.ZebraRule()
    kept = 0
    for t in (0.0, 0.5, 1.0, 2.5, 0.5):
        req = request(t, ego_state(0.0, 0.0, 0.0, 5.0), ref, 6.0, [])
        old, new = _both(lambda r=req: zebra.pin_lost_walkers(tracks, r, 2.5, 6.0, rule))
        assert old == new
        kept += sum(all(a is not tr for tr in tracks) for a in new)  # pinned copies
    assert kept > 0  # some walkers are pinned at a kerb


@pytest.mark.parametrize("seed", range(3))
def test_tracker_merge_with_positions_taken_once_keeps_the_same_tracks(seed):
    """Two roadside units reporting the same road users a little apart (merged, named by the
    smaller key), others apart, a vehicle where the ego is: the same tracks."""
    from exp1_helpers import cpm

    from planners.ca_mpc.predict import ObstacleTracker

    rng = np.random.default_rng(seed)
    classes = (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST, ObjectClass.VEHICLE)
    objs = [
        (i, classes[i % 3], *rng.uniform(-20.0, 40.0, 2), *rng.normal(size=2), 1.0, 0.6)
        for i in range(12)
    ]
    objs.append((50, ObjectClass.VEHICLE, 0.3, 0.1, 5.0, 0.0, 4.5, 1.8))  # the ego
    twin = [(o[0] + 100, o[1], o[2] + 0.3, o[3] - 0.2, *o[4:]) for o in objs[:6]]
    a, b = cpm(0.0, objs), cpm(0.05, twin)
    b = dataclasses.replace(b, message=dataclasses.replace(b.message, station_id=7))
    req = request(0.1, ego_state(0.0, 0.0, 0.0, 5.0), arc_reference(None), 6.0, [a, b])

    def run():
        return ObstacleTracker(1.0, 0.2).update(req)

    old, new = _both(run)
    assert old == new and len(new) < len(objs) + len(twin) - 1  # some merged
