"""Issue 22's work outside the EXP1 solver gives the answers of the code before it, bit for bit:
the zebra rules with the crossings' polygons made once and the walkers taken together, the
rollouts through CasADi's zero-copy buffers (the sampler stepping a compiled step), and the
cycle's preparation. Each fast path is compared with its module's `LEGACY` path on the same
inputs; a closed loop past a zebra compares whole plans. Synthetic requests, no SUMO."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from exp1_helpers import (
    arc_reference,
    assert_same_plans,
    closed_loop,
    ego_state,
    replan_with_switches,
)

from planners.ca_mpc import cycle as cycle_module
from planners.ca_mpc import predict as predict_module
from planners.ca_mpc import rollout, spline, zebra
from planners.ca_mpc.predict import Prediction, Track
from planners.ca_mpc.rollout import sample_rollout
from planners.ca_mpc.settings import CaMpcSettings
from v2x.plan import Crossing, ObjectClass

LEGACY_MODULES = (zebra, rollout, cycle_module, spline, predict_module)
"""The modules whose `LEGACY` switch selects the code before issue 22's outside-solver work."""


def _legacy(on: bool) -> None:
    for m in LEGACY_MODULES:
        m.LEGACY = on


def _both(fn):
    """(fn() with the legacy paths, fn() with the fast ones)."""
    _legacy(True)
    try:
        old = fn()
    finally:
        _legacy(False)
    return old, fn()


def _zebra(s_in: float, width: float = 4.0, half: float = 4.0) -> Crossing:
    """Stripes across a straight reference along x, from s_in to s_in + width."""
    return Crossing(
        s_in=s_in,
        s_out=s_in + width,
        x=np.array([s_in, s_in + width, s_in + width, s_in]),
        y=np.array([-half, -half, half, half]),
    )


def _walkers(rng, n: int, around: float) -> list[Prediction]:
    """Pedestrians near and on a crossing at x = around, standing, slow and walking in every
    direction; each prediction's first point is its report."""
    out = []
    for i in range(n):
        x, y = around + rng.uniform(-6.0, 10.0), rng.uniform(-9.0, 9.0)
        kind = i % 4
        v = (
            np.zeros(2)
            if kind == 0
            else rng.normal(size=2) * (0.15 if kind == 1 else 1.4)
            if kind < 3
            else np.array([0.0, -np.sign(y) * 1.3])  # towards the lane
        )
        tr = Track(("cpm", 1, i), ObjectClass.PEDESTRIAN, 0.0, x, y, *v, 0.5, 0.5, (0.04, 0, 0.04))
        mu = np.array([[x, y], [x + v[0], y + v[1]]])
        out.append(Prediction(track=tr, mu=mu, sigma=np.zeros((2, 3)), radius=tr.radius))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_yield_to_all_walkers_at_once_equals_one_at_a_time(seed):
    """Every window (the plain rule's, a longer commit window on the car's side of the road or
    everywhere) and a narrow corridor (walkers beside it on the car's side): the same keys."""
    rng = np.random.default_rng(seed)
    ref = arc_reference(None, b_left=rng.uniform(1.5, 5.0), b_right=rng.uniform(1.5, 3.0))
    c = _zebra(30.0)
    walkers = _walkers(rng, 40, 30.0)
    rule = zebra.ZebraRule()
    hits = 0
    for window in (None, rule.approach_time, 3.5, 8.0):
        for everywhere in (False, True):
            old, new = _both(
                lambda: zebra._yield_to(c, walkers, ref, 1.85, rule, window, everywhere)
            )
            assert old == new
            hits += len(new)
    assert hits > 0
    old, new = _both(lambda: zebra._yield_to(c, [], ref, 1.85, rule, 8.0))
    assert old == new == ()


@pytest.mark.parametrize("seed", range(4))
def test_pinned_walkers_equal_the_walker_by_walker_search(seed):
    """Walkers heading for, along and away from two crossings at various report ages: the same
    tracks kept, pinned at the kerb or dropped."""
    rng = np.random.default_rng(seed)
    ref = dataclasses.replace(arc_reference(None), crossings=(_zebra(30.0), _zebra(45.0, 3.0)))
    tracks = []
    for i, p in enumerate(_walkers(rng, 30, 30.0 + 15.0 * (seed % 2))):
        t = -rng.uniform(0.0, 4.0)
        cls = ObjectClass.CYCLIST if i % 9 == 0 else ObjectClass.PEDESTRIAN
        tracks.append(dataclasses.replace(p.track, t=t, cls=cls))
    for i, (y0, age) in enumerate(((-12.0, 3.0), (-8.0, 4.8), (7.0, 4.5), (8.0, 0.5))):
        vy = -np.sign(y0) * rng.uniform(1.0, 1.6)  # towards the stripes, from the pavement
        x0 = 30.0 + 15.0 * (seed % 2) + rng.uniform(0.5, 2.5)
        tracks.append(
            Track(
                ("cam", 50 + i),
                ObjectClass.PEDESTRIAN,
                -age,
                x0,
                y0,
                0.0,
                vy,
                0.5,
                0.5,
                (0.1, 0, 0.1),
            )
        )
    from exp1_helpers import request

    req = request(0.0, ego_state(0.0, 0.0, 0.0, 6.0), ref, 6.0)
    rule = zebra.ZebraRule()
    old, new = _both(lambda: zebra.pin_lost_walkers(tracks, req, 1.5, 5.0, rule))
    assert old == new
    assert any(tr not in tracks for tr in new)  # some are pinned
    assert len(new) < len(tracks)  # and some dropped


@pytest.mark.parametrize("seed", range(3))
def test_sampler_through_the_compiled_step_equals_the_unrolled_function(seed):
    """`sample_rollout`'s mapaccum of the compiled step (through its buffer) gives the inlined
    SX function's states, bit for bit, on a curved window."""
    rng = np.random.default_rng(seed)
    ref = arc_reference(30.0 + 20.0 * seed)
    w = spline.fit_window(
        ref.s, ref.x, ref.y, ref.heading, ref.b_left, ref.b_right, ref.speed_limit, -2.0, 70, 5
    )
    x0 = np.array([0.1, 0.05, 0.02, rng.uniform(0, 12), rng.normal(), rng.normal(0, 0.1), 0.2])
    for n, sub in ((35, 2), (7, 1), (12, 3)):
        inputs = np.column_stack([rng.normal(0, 1.5, n), rng.normal(0, 0.2, n), np.zeros(n)])
        old, new = _both(
            lambda: sample_rollout(x0, inputs, 0.2, sub, 1.651, 2.701, w.knots, w.coeffs)
        )
        assert new.shape == (n * sub + 1, 7)
        assert np.array_equal(old, new)
        if (n, sub) == (35, 2):  # the planner's size: the loop compiled too
            got = sample_rollout(x0, inputs, 0.2, sub, 1.651, 2.701, w.knots, w.coeffs, True)
            assert np.array_equal(old, got)


def test_cycle_planner_past_a_zebra_plans_the_same_bit_for_bit():
    """The default CA-MPC planner, in closed loop up to a zebra with a walker stepping onto it
    and others at its kerbs: with every legacy switch on, the same trajectories."""
    from planners.ca_mpc.planner import CaMpcPlanner

    ref = dataclasses.replace(
        arc_reference(None, b_left=4.8, b_right=1.6), crossings=(_zebra(40.0, 4.0, 6.0),)
    )

    def objects(t):
        return [
            (7, ObjectClass.PEDESTRIAN, 41.0, -7.5 + 1.3 * t, 0.0, 1.3, 0.3, 0.6),
            (8, ObjectClass.PEDESTRIAN, 46.0, 7.0, 0.0, 0.0, 0.3, 0.6),
            (9, ObjectClass.PEDESTRIAN, 30.0, 6.5, 1.2, -0.3, 0.3, 0.6),
            (5, ObjectClass.STATIC, 20.0, 3.5, 0.0, 0.0, 1.0, 1.0),
        ]

    cfg = CaMpcSettings(v_ref_from_target=True)
    new = CaMpcPlanner(cfg)
    reqs, trajs, _ = closed_loop(new, ref, ego_state(0.0, 0.0, 0.0, 6.0), 6.0, 30, objects)
    old = CaMpcPlanner(cfg, legacy=True)
    got, stops = replan_with_switches(old, reqs, _legacy)
    assert_same_plans(got, trajs)
    assert old.stats.statuses == new.stats.statuses
    assert stops > 0  # the car yields at the zebra in some cycles


def test_median_and_gradient_without_numpys_overhead_are_numpys():
    """`cycle._median` is `np.median` (odd and even sizes, repeated values, nan) and
    `spline.gradient` is `np.gradient` along the last axis (equal and unequal steps)."""
    rng = np.random.default_rng(1)
    for n in (1, 2, 3, 8, 75, 76):
        for a in (rng.normal(size=n), np.round(rng.normal(size=n), 1), np.ones(n)):
            assert cycle_module._median(a) == float(np.median(a))
    a = rng.normal(size=9)
    a[4] = np.nan
    assert np.isnan(cycle_module._median(a)) and np.isnan(np.median(a))
    for x in (np.linspace(3.0, 70.0, 6), 111.3 + 68.4 * np.arange(6) / 5, np.arange(6.0)):
        f = rng.normal(size=(3, x.size))
        want = np.gradient(f, x, axis=1)
        assert np.array_equal(spline.gradient(f, x), want)
        assert np.array_equal(spline.gradient(f[0], x), np.gradient(f[0], x))
    x = np.cumsum(rng.uniform(0.5, 2.0, 7))
    f = rng.normal(size=(5, 7))
    assert np.array_equal(spline.gradient(f, x), np.gradient(f, x, axis=1))


def test_projections_kept_per_reference_are_the_polylines():
    """Points projected with others, again, alone, with signed zeros: each the numbers of
    `project_on_polyline`; a new reference starts afresh."""
    from hdmap.polyline import project_on_polyline

    rng = np.random.default_rng(4)
    for radius in (None, 25.0):
        ref = arc_reference(radius)
        px, py = rng.uniform(-5, 60, 30), rng.uniform(-8, 8, 30)
        px[:3], py[:3] = 0.0, -0.0
        px[3] = -0.0
        for sel in (slice(0, 30), slice(0, 5), slice(10, 12), slice(0, 30)):
            s, d = spline.project_on_reference(ref, px[sel], py[sel])
            for i, k in enumerate(range(30)[sel]):
                (s1,), (d1,) = project_on_polyline(ref.x, ref.y, ref.s, [px[k]], [py[k]])
                assert s[i].tobytes() == s1.tobytes() and d[i].tobytes() == d1.tobytes()


def test_tmpc_shared_parameters_plan_the_same_bit_for_bit():
    """T-MPC (its local planners one after another in this process) with the guided planners'
    parameters made from the cycle's (`legacy`: packed per planner) and the legacy switches
    on: the same trajectories, candidates and choices."""
    from exp1_helpers import cpm, request

    from planners.ca_mpc.settings import TMpcSettings
    from planners.ca_mpc.tmpc import TMpcPlanner

    ref = arc_reference(None, b_left=4.8, b_right=1.6)
    walker = lambda t: [  # noqa: E731
        (5, ObjectClass.STATIC, 30.0, 0.6, 0.0, 0.0, 1.0, 1.0),
        (7, ObjectClass.PEDESTRIAN, 40.0, -4.0 + 1.3 * t, 0.0, 1.3, 0.3, 0.6),
    ]
    reqs = [
        request(
            0.1 * k, ego_state(0.6 * k, 0.0, 0.0, 6.0), ref, 6.0, [cpm(0.1 * k, walker(0.1 * k))], k
        )
        for k in range(8)
    ]
    cfg = CaMpcSettings(v_ref_from_target=True)
    new = TMpcPlanner(cfg, tmpc=TMpcSettings(workers=0))
    old = TMpcPlanner(cfg, tmpc=TMpcSettings(workers=0), legacy=True)
    for r in reqs:
        b = new.plan(r)
        _legacy(True)
        try:
            a = old.plan(r)
        finally:
            _legacy(False)
        for name in ("t", "x", "y", "heading", "speed", "accel", "curvature"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert a.status == b.status and old.chosen_label == new.chosen_label
        assert [(c.slot, c.label, c.score) for c in old.last_candidates] == [
            (c.slot, c.label, c.score) for c in new.last_candidates
        ]
    assert len(new.last_candidates) >= 2


def test_curvature_preview_by_doubling_windows_is_the_sliding_maximum():
    """`cycle._max_ahead` (windows doubling in width) is the sliding window's max of the
    padded curvatures, nan included, for every size and width."""
    rng = np.random.default_rng(5)
    for n in range(1, 30):
        for width in range(1, 36):
            a = np.abs(rng.normal(size=n))
            if n > 4 and width % 5 == 0:
                a[rng.integers(n)] = np.nan
            pad = np.concatenate([a, np.full(width - 1, -np.inf)])
            want = np.lib.stride_tricks.sliding_window_view(pad, width).max(axis=1)
            got = cycle_module._max_ahead(a, width)
            assert got.shape == want.shape and np.array_equal(got, want, equal_nan=True)
