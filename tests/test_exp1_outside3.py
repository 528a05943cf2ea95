"""Issue 22's third round outside the EXP1 solver gives the answers of the code before it (main
b79744f), bit for bit: each fast path against its module's `LEGACY3` path (`switches.ROUND3`)
on the same inputs, and a closed loop past a zebra with walkers at the kerbs compares whole
plans. Synthetic requests, no SUMO."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from exp1_helpers import (
    arc_reference,
    assert_same_plans,
    closed_loop,
    cpm,
    ego_state,
    legacy_and_fast,
    lost_walkers_near_two_crossings,
    replan_with_switches,
    request,
)

from planners.ca_mpc import cycle, spline, zebra
from planners.ca_mpc.keepout import Stale, conflicts
from planners.ca_mpc.predict import ObstacleTracker, Track, predict
from planners.ca_mpc.problem import Layout
from planners.ca_mpc.rollout import sample_rollout
from planners.ca_mpc.settings import CaMpcSettings
from planners.ca_mpc.switches import ROUND3
from v2x.plan import Crossing, ObjectClass


def _both(fn):
    """(fn() with the third round's legacy paths, fn() with the fast ones)."""
    return legacy_and_fast(ROUND3, fn)


def _same(a, b) -> bool:
    """The same arrays bit for bit (NaNs' bits and signed zeros included)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("seed", range(3))
def test_projection_in_place_is_project_on_segments(seed):
    """`spline.project_on_reference` gives its `LEGACY3` path's arrays (`project_on_segments`)
    bit for bit, signed zeros included; `hdmap.polyline.project_on_tables`, its fast path, on
    random polylines: tests/test_npfast.py."""
    rng = np.random.default_rng(seed)
    ref = arc_reference(1.0 / rng.uniform(30.0, 80.0))
    px = [0.0, -0.0, 5.0, 5.0, *rng.uniform(-5.0, 60.0, 6)]
    py = [-0.0, 0.0, 1.0, 1.0, *rng.uniform(-4.0, 4.0, 6)]
    (so, do), (sn, dn) = _both(lambda: spline.project_on_reference(ref, px, py))
    assert _same(so, sn) and _same(do, dn)


def _vru(rng, i: int, stale_age: float):
    cls = ObjectClass.CYCLIST if i % 3 == 2 else ObjectClass.PEDESTRIAN
    x, y = rng.uniform(-8.0, 25.0), rng.uniform(-6.0, 6.0)
    v = rng.normal(size=2) * (4.0 if cls is ObjectClass.CYCLIST else 1.2) * (i % 4 != 0)
    size = (1.8, 0.6) if cls is ObjectClass.CYCLIST else (0.3, 0.6)
    t = -stale_age if i % 2 else 0.0
    tr = Track(("cpm", 900, i), cls, t, x, y, *v, *size, (0.04, 0.0, 0.04))
    return predict([tr], 0.0, 35, 0.2, 0.15)[0]


@pytest.mark.parametrize("seed", range(4))
def test_conflicts_with_the_trig_and_means_once_are_the_same_keys(seed):
    """Walkers and cyclists around the car, some of old reports, a vehicle; with and without
    the moving mask, the stale rules, four margins: the same keys (and some conflict)."""
    rng = np.random.default_rng(seed)
    req = request(0.0, ego_state(0.0, 0.0, 0.0, 2.0), arc_reference(None), 6.0, [])
    preds = [_vru(rng, i, 1.5) for i in range(14)]
    car = Track(("cpm", 900, 99), ObjectClass.VEHICLE, 0.0, 5.0, 0.0, 0, 0, 4, 2, (0.1, 0, 0.1))
    preds.append(predict([car], 0.0, 35, 0.2, 0.15)[0])
    k = 16
    xs = np.cumsum(rng.uniform(0.0, 1.5, k)) - 1.0
    ys, hs = rng.normal(size=k) * 0.3, rng.normal(size=k) * 0.1
    moving = rng.random(k) > 0.2
    hits = 0
    for margin in (0.3, 0.5, 1.0, 2.5):
        for mv in (None, moving):
            for stale in (None, Stale(0.5, 1.0, 1.0), Stale(0.0, 0.5, np.inf, strict=True)):
                old, new = _both(lambda: conflicts(req, preds, xs, ys, hs, margin, mv, stale))
                assert old == new
                hits += len(new)
    far = [_vru(np.random.default_rng(99), 0, 0.0)]  # one walker, far off: no conflict
    far = [dataclasses.replace(far[0], mu=far[0].mu + 300.0)]
    assert _both(lambda: conflicts(req, far, xs, ys, hs, 0.5, moving, None)) == ((), ())
    assert hits > 0


@pytest.mark.parametrize("kind", ["moving", "standing", "mixed", "static"])
def test_predictions_fast_paths_are_np_where(kind):
    """Every track moving, every one standing, a mix, and one static among them: the same
    means and covariances bit for bit."""
    rng = np.random.default_rng(1)
    tracks = []
    for i in range(6):
        v = rng.normal(size=2) * 2.0
        if kind == "standing" or (kind in ("mixed", "static") and i % 2):
            v = v * 0.01
        cls = ObjectClass.STATIC if kind == "static" and i == 3 else ObjectClass.PEDESTRIAN
        tracks.append(Track(("cpm", 1, i), cls, -0.3 * i, *rng.normal(size=2) * 9, *v, 0.4,
                            0.6, (0.04, 0.01, 0.05)))  # fmt: skip
    old, new = _both(lambda: predict(tracks, 0.1, 35, 0.2, 0.15, 1.5, 0.4, 2.0))
    for a, b in zip(old, new, strict=True):
        assert _same(a.mu, b.mu) and _same(a.sigma, b.sigma) and a.radius == b.radius


def test_join_sampler_reference_velocity_and_radii_are_the_same():
    """`Layout.join` (signed zeros, a NaN), `sample_rollout`'s states, the reference velocity
    (a stop at the route's end, a tight curve) and the obstacles' radii now from the stacked
    arrays: the same numbers."""
    rng = np.random.default_rng(2)
    lay = Layout(CaMpcSettings())
    n = lay.cfg.horizon_steps
    xs, us = rng.normal(size=(n + 1, 7)), rng.normal(size=(n, 3))
    xs[0, 0], us[1, 1] = -0.0, np.nan
    old, new = _both(lambda: lay.join(xs, us))
    assert _same(old, new)
    knots = np.linspace(0.0, 40.0, 6)
    coeffs = {"x": rng.normal(size=(5, 4)), "y": rng.normal(size=(5, 4)) * 0.1}
    x0 = np.array([0.0, 0.0, 0.1, 5.0, 0.2, 0.01, 0.0])
    u = rng.normal(size=(n, 2)) * 0.2
    old, new = _both(lambda: sample_rollout(x0, u, 0.2, 2, 1.6, 2.7, knots, coeffs, whole=True))
    assert _same(old, new)
    ref = dataclasses.replace(arc_reference(12.0, length=60.0), route_length=45.0)
    req = request(0.0, ego_state(0.0, 0.0, 0.0, 5.0), ref, 8.0, [])
    cfg = CaMpcSettings(v_ref_from_target=True)
    old, new = _both(lambda: cycle.reference_velocity(req, cfg))
    assert _same(old, new)
    discs = cycle.VehicleDiscs.cover(4.69, 1.85, 1.95, 3)
    preds = [_vru(rng, i, 0.0) for i in range(5)]
    mu0 = np.array([pr.mu[0] for pr in preds])
    s0 = np.array([pr.sigma[0] for pr in preds])
    want = np.array(cycle._radii_now(x0, discs, preds, 1.2))
    assert _same(want, cycle._radii_now_of(x0, discs, mu0, s0, 1.2))


def test_tracker_renames_kept_across_cycles_are_the_same_tracks():
    """Two roadside units reporting the same walkers a little apart, updated over several
    cycles without new reports (the renamed tracks from the memo) and with: the same tracks
    as renaming them anew each cycle."""
    rng = np.random.default_rng(3)
    objs = [(i, ObjectClass.PEDESTRIAN, *rng.uniform(-20.0, 40.0, 2), *rng.normal(size=2),
             0.3, 0.6) for i in range(6)]  # fmt: skip
    twin = [(o[0] + 100, o[1], o[2] + 0.3, o[3] - 0.2, *o[4:]) for o in objs]
    b = cpm(0.05, twin)
    b = dataclasses.replace(b, message=dataclasses.replace(b.message, station_id=950))
    a = cpm(0.0, objs)  # station 950's later reports come first: kept, renamed to 900's keys

    def run():
        tr = ObstacleTracker(1.0, 0.2)
        out = []
        for k, deliveries in enumerate(([a, b], [], [], [cpm(0.3, objs)], [])):
            req = request(0.1 * (k + 1), ego_state(-50.0, 0.0, 0.0, 5.0), arc_reference(None),
                          6.0, deliveries)  # fmt: skip
            out.append(tr.update(req))
        return out

    old, new = _both(run)
    assert old == new
    assert any(t.key[1] == 900 and t.x != o[2] for t in new[0] for o in objs if t.key[2] == o[0])


def test_rollout_check_without_wrappers_is_the_same_number():
    """Random inputs around a cycle's guess, finite and not, a stop line within reach and
    not: the same violation."""
    from planners.ca_mpc.planner import CaMpcPlanner

    walker = (7, ObjectClass.PEDESTRIAN, 20.0, -1.0, 0.0, 0.6, 0.3, 0.6)
    p = CaMpcPlanner(CaMpcSettings(v_ref_from_target=True))
    closed_loop(p, arc_reference(None), ego_state(0.0, 0.0, 0.0, 6.0), 6.0, 3, lambda t: [walker])
    solver, cyc = p.solver, p.last_cycle
    w0, _, _ = p.local.guess(cyc)
    rng = np.random.default_rng(0)
    lay = solver.layout
    for i in range(30):
        xs, us = lay.split(np.array(w0))
        us = us + rng.normal(size=us.shape) * (0.5 if i % 2 else 3.0)
        if i % 10 == 9:
            us[3, 0] = np.nan if i % 20 == 9 else np.inf
        w = lay.join(xs, us)
        for s_max in (np.inf, cyc.x_init[6] + 5.0, cyc.x_init[6] + 30.0):
            old, new = _both(lambda: solver.rollout_violation(w, cyc.params, cyc.x_init, s_max))
            assert old == new or (np.isnan(old) and np.isnan(new))


def _zebra_ref():
    half = 6.0
    c = Crossing(
        s_in=40.0,
        s_out=44.0,
        x=np.array([40.0, 44.0, 44.0, 40.0]),
        y=np.array([-half, -half, half, half]),
    )
    return dataclasses.replace(arc_reference(None, b_left=4.8, b_right=1.6), crossings=(c,))


@pytest.mark.parametrize("seed", range(3))
def test_yield_to_with_the_points_made_once_is_the_same(seed):
    """Walkers on, near and walking towards a crossing (the ring's projection) and away, on
    either side of the road, each time window: the same keys."""
    from exp1_helpers import walker_prediction

    rng = np.random.default_rng(seed)
    ref = _zebra_ref()
    c = ref.crossings[0]
    rule = zebra.ZebraRule()
    walkers = [
        walker_prediction(
            *rng.uniform((36.0, -10.0), (48.0, 10.0)), *rng.normal(size=2) * 1.3, key=i
        )  # fmt: skip
        for i in range(12)
    ]
    n = 0
    for window in (rule.approach_time, 6.0):
        for everywhere in (False, True):
            old, new = _both(
                lambda w=window, e=everywhere: zebra._yield_to(c, walkers, ref, 1.85, rule, w, e)
            )
            assert old == new
            n += len(new)
    assert n > 0


def test_planner_past_a_zebra_plans_the_same_bit_for_bit():
    """The default CA-MPC planner in closed loop up to a zebra with a walker stepping onto it,
    others at its kerbs, one on the pavement, a cyclist and a box: with the third round's
    legacy switches on, the same trajectories and statuses (and it yields)."""
    from planners.ca_mpc.planner import CaMpcPlanner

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
    reqs, trajs, _ = closed_loop(new, _zebra_ref(), ego_state(0.0, 0.0, 0.0, 6.0), 6.0, 40, objects)
    old = CaMpcPlanner(cfg)

    def set_legacy(on: bool) -> None:
        for m in ROUND3:
            m.LEGACY = on

    got, stops = replan_with_switches(old, reqs, set_legacy)
    assert_same_plans(got, trajs)
    assert old.stats.statuses == new.stats.statuses
    assert stops > 0


@pytest.mark.parametrize("seed", range(3))
def test_lost_walkers_paths_and_kerbs_kept_per_report_pin_the_same(seed):
    """Walkers near two crossings, reports of several ages, asked again and again (the paths,
    their kerb stages and the pinned copies from the memos): the same tracks as before."""
    ref, tracks = lost_walkers_near_two_crossings(seed)
    kept = 0
    for approach in (2.0, 1.0):
        rule = zebra.ZebraRule(approach=approach)
        for t in (0.0, 0.5, 1.0, 2.5, 0.5, 2.5):
            req = request(t, ego_state(0.0, 0.0, 0.0, 5.0), ref, 6.0, [])
            old, new = _both(lambda r=req, u=rule: zebra.pin_lost_walkers(tracks, r, 2.5, 6.0, u))
            assert old == new
            kept += sum(all(a is not tr for tr in tracks) for a in new)  # pinned copies
    assert kept > 0
