"""EXP1 under stress (issue 21) in SUMO: seeded variants of urban-vru's `[spaces.stress]`
(heavier traffic, faster walkers and cyclists, a walker stepping out over the junction's east
arm, 30-60 % V2X loss, 0.1-0.3 s latency) with the default ca-mpc, predictions from V2X only,
lockstep, in-process. Asserted from each run's log and metrics: no collision, the clearance to
every VRU while the car moves at least the planner's margin, no emergency braking while the car
stands, the zebra passed within 30 s, and a decisive pull-away after the last stand.

Runs are 45 s of the space's 90 s (the car meets the zebra streams at 15-30 s); the benchmark
`benchmarks/bench_exp1_stress.py` runs 50 whole variants."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.features.vru.metrics import MOVING_SPEED
from cosim.links import InProcessLink
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import load_scenario
from planners.registry import make_planner

pytestmark = [pytest.mark.slow, pytest.mark.sumo]

VARIANTS = (0, 1)
"""Variant indices of seed 0 (1: 2.7x traffic, walkers 1.7x, 39 % loss, 0.26 s latency)."""
DRIVE_TIME = 45.0
TIME_TO_PASS = 30.0


class _SharedLink(InProcessLink):
    def close(self) -> None:  # the planner outlives each run
        pass


@pytest.fixture(scope="module")
def stress_runs(tmp_path_factory):
    from cosim.batch.apply import variant_scenarios

    base = load_scenario("urban-vru")
    space = base.space("stress").with_fixed(drive_time=DRIVE_TIME)
    work = tmp_path_factory.mktemp("stress")
    planner = make_planner("ca-mpc", dict(base.egos[0].planner_options))
    out = []
    for i, (params, scen) in enumerate(variant_scenarios(base, space, max(VARIANTS) + 1, 0, work)):
        if i not in VARIANTS:
            continue
        planner.reset()
        planner.stats.events.clear()
        res = CoSimulation(scen, link_factory=lambda spec: _SharedLink(planner)).run()
        out.append((params, res, run_metrics(res), list(planner.stats.events)))
    return planner, out


def test_no_vru_is_brushed_while_the_car_moves(stress_runs):
    planner, runs = stress_runs
    margin = planner.settings.vru_clearance
    assert margin == 0.5
    for params, res, m, _ in runs:
        e = m["run"]["vru"]["EGO"]
        assert e["collisions"] == 0, params
        log = res.log
        moving = log[log.speed > MOVING_SPEED]
        assert moving.d_vru.min() >= margin, params  # from the log itself
        assert e["min_dist_vru_moving"] == pytest.approx(moving.d_vru.min())


def test_no_emergency_braking_while_standing(stress_runs):
    _, runs = stress_runs
    for params, res, m, events in runs:
        e = m["run"]["vru"]["EGO"]
        log = res.log
        t = log.t.to_numpy()
        speed = log.speed.to_numpy()
        for te, kind in events:
            if kind == "emergency-braking":
                assert speed[np.searchsorted(t, te - 1e-9)] > MOVING_SPEED, (params, te)
        assert e["emergency_standing"] == 0, params
        assert m["egos"]["EGO"]["invalid_trajectories"] == 0


def test_the_zebra_is_passed_in_time_with_a_decisive_pull_away(stress_runs):
    """Time to pass at most 30 s; once the way is clear after its last stand (the planner's
    first "pull-away" cycle after it: no stop ahead, no VRU within the margin) the car reaches
    5 m/s within 2.31 s (the quickest pull-away from rest at 2.5 m/s^2 and 4 m/s^3,
    `keepout.pull_away`, which bounds the plan) plus 1.5 s: the co-simulator's PID speed
    tracking follows that ramp at about 1.7 m/s^2 (it was about 7 s from rest to 5 m/s before
    issue 21)."""
    _, runs = stress_runs
    for params, res, m, events in runs:
        e = m["run"]["vru"]["EGO"]
        assert e["time_to_pass"] is not None and e["time_to_pass"] <= TIME_TO_PASS, params
        log = res.log
        t, v = log.t.to_numpy(), log.speed.to_numpy()
        stood = np.flatnonzero(v < MOVING_SPEED)
        assert stood.size, params  # it waited for the walkers somewhere
        t_clear = min(
            (te for te, kind in events if kind == "pull-away" and te > t[stood[-1]]), default=None
        )
        assert t_clear is not None, params
        fast = np.flatnonzero((v >= 5.0) & (t > t_clear))
        assert fast.size, params
        assert t[fast[0]] - t_clear <= 2.31 + 1.5, params
