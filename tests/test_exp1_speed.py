"""Issue 22's faster EXP1 paths give the plans of the code before it, bit for bit: the cycle
prepared once, the vectorised guidance, the curvature preview and spline window, and T-MPC's
shared pool of fewer workers than planners. Synthetic requests, no SUMO."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from exp1_helpers import arc_reference, closed_loop, cpm, ego_state, request

from planners.ca_mpc import guidance
from planners.ca_mpc import predict as predict_module
from planners.ca_mpc.cycle import prepare, reference_top, reference_velocity
from planners.ca_mpc.planner import CaMpcPlanner
from planners.ca_mpc.predict import ObstacleTracker, Track, predict
from planners.ca_mpc.problem import Layout
from planners.ca_mpc.settings import CaMpcSettings, CaMpcWeights, TMpcSettings
from planners.ca_mpc.spline import hermite
from planners.ca_mpc.tmpc import SharedPool, TMpcPlanner
from v2x.plan import ObjectClass

CFG = CaMpcSettings(v_ref_from_target=True)
BOX = (5, ObjectClass.STATIC, 30.0, 0.6, 0.0, 0.0, 1.0, 1.0)
"""A 1 m box near the centre of the ego's lane, 30 m ahead."""


def _walker(t):
    """A pedestrian crossing the lane 40 m ahead, and the box."""
    return [BOX, (7, ObjectClass.PEDESTRIAN, 40.0, -4.0 + 1.3 * t, 0.0, 1.3, 0.3, 0.6)]


def _same(a, b) -> None:
    for name in ("t", "x", "y", "heading", "speed", "accel", "curvature"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(a.controls["steer"], b.controls["steer"])
    assert a.status == b.status


def _cycle(ref, ego, objects, t=0.0):
    req = request(t, ego, ref, 6.0, [cpm(t, objects)])
    tracker = ObstacleTracker(CFG.track_timeout, CFG.sigma_pos_min)
    preds = predict(tracker.update(req), t, CFG.horizon_steps, CFG.dt, CFG.sigma_speed)
    return prepare(req, CFG, CaMpcWeights(), Layout(CFG), preds, None)


def test_reference_velocity_preview_is_the_largest_curvature_ahead():
    """The sliding maximum gives what shifting one sample at a time gave (a max is exact), on
    a reference whose curvature varies sample by sample."""
    ref = arc_reference(None)
    rng = np.random.default_rng(2)
    ref = dataclasses.replace(ref, curvature=rng.uniform(-0.2, 0.2, ref.s.size))
    req = request(0.0, ego_state(0.0, 0.0, 0.0, 6.0), ref, 6.0)
    got = reference_velocity(req, CFG)
    ds = float(np.median(np.diff(ref.s)))
    look = 2.5 * reference_top(req, CFG) + 5.0
    k_abs = np.abs(ref.curvature)
    k_ahead = k_abs.copy()
    for shift in range(1, max(int(math.ceil(look / max(ds, 1e-3))), 1) + 1):
        if shift >= k_abs.size:
            break
        np.maximum(k_ahead[:-shift], k_abs[shift:], out=k_ahead[:-shift])
    v_curve = np.sqrt(CFG.a_lat_comfort / np.maximum(k_ahead, 1e-9))
    s_stop = ref.route_length - req.ego.cog_to_front - CFG.stop_margin
    v_stop = np.sqrt(2.0 * CFG.a_stop * np.maximum(s_stop - ref.s, 0.0))
    top = np.full(ref.s.size, reference_top(req, CFG))
    want = np.minimum.reduce([top, ref.speed_limit, v_curve, v_stop])
    assert np.array_equal(got, want)
    assert np.any(got == v_curve) and not np.array_equal(k_ahead, k_abs)


def test_predictions_of_all_tracks_at_once_equal_track_by_track():
    """Static, standing, slow and moving road users of every class, reports of various ages:
    the same means and covariances as one track at a time."""
    rng = np.random.default_rng(0)
    classes = [ObjectClass.STATIC, ObjectClass.PEDESTRIAN, ObjectClass.VEHICLE, ObjectClass.CYCLIST]
    tracks = []
    for i in range(40):
        v = rng.normal(size=2) * (0.0 if i % 7 == 0 else (0.1 if i % 5 == 0 else 2.0))
        var = (rng.uniform(0.01, 1.0), rng.normal() * 0.1, rng.uniform(0.01, 1.0))
        xy = rng.normal(size=2) * 30.0
        tracks.append(
            Track(("cpm", 1, i), classes[i % 4], rng.uniform(-1.0, 0.5), *xy, *v, 1.0, 0.5, var)
        )
    for args in ((0.3, 35, 0.2, 0.3), (0.0, 10, 0.1, 0.5, 1.0, 0.8, 2.0)):
        predict_module.LEGACY = True
        try:
            old = predict(tracks, *args)
        finally:
            predict_module.LEGACY = False
        new = predict(tracks, *args)
        assert len(old) == len(new) == 40
        for a, b in zip(old, new):
            assert a.track is b.track and a.radius == b.radius
            assert np.array_equal(a.mu, b.mu) and np.array_equal(a.sigma, b.sigma)
    assert predict([], 0.0, 35, 0.2, 0.3) == []


def test_spline_window_channels_at_once_equal_one_by_one():
    """The five channels' Hermite coefficients in one call equal the per-channel ones."""
    cyc = _cycle(arc_reference(30.0), ego_state(0.0, 0.0, 0.0, 6.0), [BOX])
    w = cyc.window
    rng = np.random.default_rng(3)
    values = rng.normal(size=(5, w.knots.size))
    slopes = rng.normal(size=(5, w.knots.size))
    many = hermite(values, slopes, w.knots)
    for i in range(5):
        assert np.array_equal(many[i], hermite(values[i], slopes[i], w.knots))


@pytest.mark.parametrize("speed", [6.0, 0.0])
def test_vectorised_guidance_equals_the_candidates_one_by_one(speed):
    """Every candidate path (speeds, offsets, positions, cost, collision check, classes) and
    the chosen guidance paths are those of the legacy loop, bit for bit."""
    ref = arc_reference(None, b_left=4.8, b_right=4.8)
    cyc = _cycle(ref, ego_state(0.0, 0.3, 0.0, speed), _walker(0.0))
    tcfg = TMpcSettings()
    out = {}
    for legacy in (True, False):
        guidance.LEGACY = legacy
        try:
            out[legacy] = (
                guidance.candidates(cyc, CFG, tcfg, cyc.discs.radius, 1.2),
                guidance.guidance_paths(cyc, CFG, tcfg, cyc.discs.radius, 1.2),
            )
        finally:
            guidance.LEGACY = False
    (old, old_paths), (new, new_paths) = out[True], out[False]
    assert len(old) == len(new) == 20
    if speed > 0.0:  # the classes differ among the candidates (standing: all "short")
        assert len({c.signature for c in new}) > 1
    for a, b in zip(old + old_paths, new + new_paths):
        assert a.signature == b.signature and a.label == b.label
        assert a.cost == b.cost and a.collision_free == b.collision_free
        for name in ("s", "d", "speed", "xy"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_classify_many_equals_classify_path_by_path():
    ref = arc_reference(None, b_left=4.8, b_right=4.8)
    cyc = _cycle(ref, ego_state(0.0, 0.0, 0.0, 6.0), _walker(0.5))
    rng = np.random.default_rng(0)
    n = CFG.horizon_steps + 1
    s = cyc.x_init[6] + np.cumsum(rng.uniform(0.0, 1.5, size=(40, n)), axis=1)
    d = rng.uniform(-3.0, 3.0, size=(40, 1)) + rng.normal(0.0, 0.3, size=(40, n))
    many = guidance.classify_many(cyc, s, d, cyc.predictions)
    guidance.LEGACY = True
    try:
        one = [guidance.classify(cyc, s[i], d[i], cyc.predictions) for i in range(40)]
    finally:
        guidance.LEGACY = False
    assert many == one
    assert len({c for sig in one for c in sig}) >= 3


@pytest.mark.slow
def test_ca_mpc_legacy_path_plans_the_same_bit_for_bit():
    """`CaMpcPlanner(legacy=True)` (the cycle prepared twice, the warm start and the rollout
    computed again) and the default plan the same trajectories, bit for bit, in closed loop past
    a box and a crossing pedestrian."""
    ref = arc_reference(None, b_left=4.8, b_right=1.6)
    new = CaMpcPlanner(CFG)
    reqs, trajs, _ = closed_loop(new, ref, ego_state(0.0, 0.0, 0.0, 6.0), 6.0, 25, _walker)
    old = CaMpcPlanner(CFG, legacy=True)
    for req, traj in zip(reqs, trajs):
        _same(old.plan(req), traj)
    assert old.stats.statuses == new.stats.statuses
    assert sum(new.stats.solve_cpus) > 0.0 and len(new.stats.solve_cpus) == len(reqs)


def _requests():
    ref = arc_reference(None, b_left=4.8, b_right=1.6)
    out = []
    for k in range(12):
        t = 0.1 * k
        ego = ego_state(6.0 * t, 0.0, 0.0, 6.0)
        out.append(request(t, ego, ref, 6.0, [cpm(t, _walker(t))], seq=k))
    return out


@pytest.mark.slow
def test_shared_pool_of_two_workers_plans_what_one_process_plans():
    """4 guided + 1 unguided planners on 2 workers (the jobs go to whichever is free, the warm
    starts travel with them): the trajectories, candidates and choices of the sequential
    planners, bit for bit."""
    seq = TMpcPlanner(CFG, tmpc=TMpcSettings(workers=0))
    par = TMpcPlanner(CFG, tmpc=TMpcSettings(workers=2))
    try:
        assert isinstance(par.pool, SharedPool) and len(par.pool.procs) == 2
        for r in _requests():
            _same(seq.plan(r), par.plan(r))
            assert seq.chosen_label == par.chosen_label
            assert [(c.slot, c.label, c.score) for c in seq.last_candidates] == [
                (c.slot, c.label, c.score) for c in par.last_candidates
            ]
            assert len(par.cycle_cpu[-1]["jobs"]) == len(par.slot_plan) >= 2
        par.reset()
        assert par.pool.previous == {}
    finally:
        par.close()
    assert not any(p.is_alive() for p in par.pool.procs)
