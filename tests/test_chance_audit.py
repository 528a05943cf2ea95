"""The chance-constraint audit (cosim.chance_audit) against closed forms: a Gaussian belief that
is right gives the declared risk within binomial bounds, a perfect belief gives 0, a belief that
misses the motion entirely gives 1, through the planners' own prediction code."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cosim.chance_audit import ChanceAudit, summarise, wilson
from cosim.world import ActorArrays, WorldSnapshot
from planners.belief import chance_belief
from planners.ca_mpc.belief import outside_halfplane
from planners.mpcc_belief import outside_disc
from tests.exp1_helpers import arc_reference, cpm, ego_state, request
from v2x.plan import ObjectClass, ObjectState, PlanRequest


def _bound(p: float, n: int) -> float:
    return 4.5 * math.sqrt(p * (1 - p) / n)


@pytest.mark.parametrize("eps", [0.05, 0.1, 0.2])
def test_halfplane_rate_is_epsilon_when_the_gaussian_belief_is_right(eps):
    rng = np.random.default_rng(1)
    n = 40000
    # a different covariance per sample: rotated, anisotropic, growing
    ang = rng.uniform(-math.pi, math.pi, n)
    sa, sc = rng.uniform(0.1, 1.0, n), rng.uniform(0.05, 0.4, n)
    c, s = np.cos(ang), np.sin(ang)
    sxx = sa**2 * c * c + sc**2 * s * s
    syy = sa**2 * s * s + sc**2 * c * c
    sxy = (sa**2 - sc**2) * c * s
    z = rng.standard_normal((n, 2))
    err = np.stack([c * sa * z[:, 0] - s * sc * z[:, 1], s * sa * z[:, 0] + c * sc * z[:, 1]], 1)
    phi = rng.uniform(-math.pi, math.pi, n)  # normals independent of the errors
    normal = np.stack([np.cos(phi), np.sin(phi)], 1)
    rate = outside_halfplane(err, normal, np.stack([sxx, sxy, syy], 1), eps).mean()
    assert abs(rate - eps) < _bound(eps, n)
    assert not outside_halfplane(np.zeros((n, 2)), normal, np.stack([sxx, sxy, syy], 1), eps).any()


def test_disc_rate_is_one_minus_p_when_the_isotropic_belief_is_right():
    rng = np.random.default_rng(2)
    n = 40000
    var = rng.uniform(0.01, 0.5, n)
    err = rng.standard_normal((n, 2)) * np.sqrt(var)[:, None]
    rate = outside_disc(err, var).mean()
    assert abs(rate - 0.05) < _bound(0.05, n)
    assert not outside_disc(np.zeros((n, 2)), var).any()
    # exactly on the chi2_2(0.95) circle is inside, just beyond it outside
    r = math.sqrt(5.991464547107979 * 0.25)
    assert list(outside_disc([[r - 1e-9, 0.0], [0.0, r + 1e-6]], [0.25, 0.25])) == [False, True]


def test_wilson_interval_closed_form():
    lo, hi = wilson(5, 100)
    assert lo == pytest.approx(0.02154, abs=1e-4) and hi == pytest.approx(0.11175, abs=1e-4)
    assert wilson(0, 0) == (0.0, 1.0)
    s = summarise("mpcc", chance_belief("mpcc"), [])
    assert s["samples"] == 0 and s["outside_rate"] is None and s["declared_risk"] == 0.05
    assert chance_belief("ca-mpc").declared == 0.05 and chance_belief("lane-follow") is None


def _snap(t: float, x: float, y: float) -> WorldSnapshot:
    """Ground truth: one pedestrian 'ped' at (x, y) and the ego 'EGO' standing at (0, -20)."""
    actors = ActorArrays(
        ids=("EGO", "ped"),
        cls=(ObjectClass.VEHICLE, ObjectClass.PEDESTRIAN),
        x=np.array([0.0, x]),
        y=np.array([-20.0, y]),
        heading=np.array([math.pi / 2, math.pi / 2]),
        speed=np.array([0.0, 1.4]),
        accel=np.zeros(2),
        length=np.array([4.69, 0.5]),
        width=np.array([1.85, 0.5]),
        is_vru=np.array([False, True]),
    )
    return WorldSnapshot(t=t, actors=actors, statics=(), collisions=(), ego_front={})


def _run(audit: ChanceAudit, make_request, duration=6.0, dt=0.05, period=0.1):
    """A pedestrian walking north at 1.4 m/s from (5, -10); requests every `period`."""
    steps_per_plan = round(period / dt)
    for k in range(round(duration / dt) + 1):
        t = round(k * dt, 9)
        snap = _snap(t, 5.0, -10.0 + 1.4 * t)
        if k % steps_per_plan == 0:
            audit.request(make_request(t, snap), snap)
        audit.observe_ego("EGO", t, 0.0, -20.0, snap)
    return audit.result("EGO")


EGO = ego_state(-1.0, -20.0, 0.0, 0.0)
REF = arc_reference(None)


@pytest.mark.parametrize("planner", ["ca-mpc", "t-mpc"])
def test_ca_mpc_audit_of_a_perfect_v2x_belief_is_zero(planner):
    def make(t, snap):  # the CPM reports the pedestrian exactly, at once
        y = -10.0 + 1.4 * t
        return request(t, EGO, REF, 5.0, [cpm(t, [(7, ObjectClass.PEDESTRIAN, 5.0, y, 0.0, 1.4,
                                                   0.5, 0.5)])])  # fmt: skip

    res = _run(ChanceAudit({"EGO": (planner, {})}), make)
    assert res["planner"] == planner and res["declared_risk"] == 0.05
    # 4 checked stages per request, none beyond the 6 s run
    assert res["samples"] > 4 * 40 and res["unmatched_tracks"] == 0
    assert res["outside"] == 0 and res["outside_rate"] == 0.0
    assert res["by_class"]["vru"]["samples"] == res["samples"]


def test_ca_mpc_audit_of_a_belief_that_misses_the_motion_is_one():
    def make(t, snap):  # the CPM says the walking pedestrian stands
        y = -10.0 + 1.4 * t
        return request(t, EGO, REF, 5.0, [cpm(t, [(7, ObjectClass.PEDESTRIAN, 5.0, y, 0.0, 0.0,
                                                   0.5, 0.5)])])  # fmt: skip

    # the realised error 1.4 tau lies along the motion; the ego is behind the pedestrian, so
    # the normal towards it points against the motion: never outside towards the car
    res = _run(ChanceAudit({"EGO": ("ca-mpc", {"epsilon": 0.1})}), make)
    assert res["declared_risk"] == 0.1 and res["samples"] > 0 and res["outside"] == 0

    class Ahead(ChanceAudit):  # the same, the ego seen ahead of the pedestrian on its path
        def observe_ego(self, ego, t, cx, cy, snap):
            super().observe_ego(ego, t, 5.0, 40.0, snap)

    res = _run(Ahead({"EGO": ("ca-mpc", {"epsilon": 0.1})}), make)
    # standing: Sigma(tau) = (0.1^2 + (0.15 tau)^2) I, back-off at most 1.28 sqrt(0.1) = 0.40 m
    # at tau = 2 s, error 1.4 tau >= 0.56 m: all outside
    assert res["samples"] > 0 and res["outside_rate"] == 1.0


def test_mpcc_audit_of_ground_truth_objects_moving_straight_is_zero():
    def make(t, snap) -> PlanRequest:
        y = -10.0 + 1.4 * t
        o = ObjectState("ped", ObjectClass.PEDESTRIAN, 5.0, y, math.pi / 2, 1.4, 0.0, 0.5, 0.5)
        base = request(t, EGO, REF, 5.0)
        return dataclasses.replace(base, objects=(o,))

    res = _run(ChanceAudit({"EGO": ("mpcc", {})}), make)
    assert res["declared_risk"] == 0.05 and res["samples"] > 0 and res["outside"] == 0
    assert set(res["by_tau"]) == {"0.5", "1", "1.5", "2"}


def test_planners_without_a_declared_risk_are_not_audited():
    audit = ChanceAudit({"EGO": ("lane-follow", {})})
    assert _run(audit, lambda t, s: request(t, EGO, REF, 5.0), duration=1.0) is None
    assert audit.result("nobody") is None


def test_batch_columns_pool_the_audit_over_the_egos():
    from cosim.batch.table import flatten_metrics

    audit = {"A": summarise("mpcc", chance_belief("mpcc"), []), "B": None, "C": None}
    audit["B"] = {"declared_risk": 0.05, "samples": 200, "outside": 20, "outside_rate": 0.1}
    audit["C"] = {"declared_risk": 0.2, "samples": 100, "outside": 30, "outside_rate": 0.3}
    metrics = {
        "run": {"chance_outside_rate": 0.3, "missed_answers": 3, "planner_down_cycles": 0},
        "egos": {k: {"chance_audit": v} for k, v in audit.items()},
    }
    row = flatten_metrics(metrics)
    assert row["chance_outside_rate"] == 0.3 and row["chance_declared_risk"] == 0.2
    assert row["chance_samples"] == 300 and row["chance_outside"] == 50
    assert row["missed_answers"] == 3 and row["planner_down_cycles"] == 0
    none = flatten_metrics({"run": {}, "egos": {"A": {"chance_audit": None}}})
    assert all(math.isnan(none[k]) for k in ("chance_declared_risk", "chance_samples"))
