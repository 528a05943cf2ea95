"""EXP1 in SUMO: the ca-mpc planner over seeded urban-vru variants around the zebra (short runs,
in-process planner, one solver for every variant), the EXP1 metrics of a run, and the whole
60 s urban-vru scenario as `cosim run urban-vru` runs it."""

from __future__ import annotations

import pytest

from cosim.features.vru.variants import zebra_s, zebra_variants
from cosim.links import InProcessLink
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import load_scenario
from planners.registry import make_planner

pytestmark = [pytest.mark.slow, pytest.mark.sumo]

ZEBRA_S = zebra_s(load_scenario("urban-vru"), ("main_WC", "main_CE"), 0)
"""Arc length of the west zebra's near edge along the ego's route, read from the net [m]."""
N_VARIANTS = 20
OPTIONS = dict(load_scenario("urban-vru").egos[0].planner_options)
"""The planner options urban-vru's scenario.toml gives its ego (v_ref_from_target: the
target speed), as `cosim run urban-vru` uses them."""
DRIVE_TIME = 6.0
"""Seconds of driving per variant: the ego departs 2-4.5 s before the zebra and meets the
pedestrians on or at it."""


class _SharedLink(InProcessLink):
    def close(self) -> None:  # the planner outlives each run
        pass


@pytest.fixture(scope="module")
def variant_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("zebra")
    planner = make_planner("ca-mpc", OPTIONS)
    out = []
    for scen in zebra_variants(N_VARIANTS, seed=0, drive_time=DRIVE_TIME, workdir=tmp):
        planner.reset()
        res = CoSimulation(scen, link_factory=lambda spec: _SharedLink(planner)).run()
        out.append((scen, res, run_metrics(res)))
    return out


def test_no_collision_and_the_ego_yields_at_the_zebra(variant_runs):
    """Every variant: no collision, clearance to every VRU kept; the ego meets pedestrians on
    or at the zebra and, where they are in its way, waits or passes behind them (it never
    drives through the zebra at its departure speed while slowed by nobody)."""
    yielded = 0
    front = load_scenario("urban-vru").vehicle.cog_to_front
    for scen, res, m in variant_runs:
        e = m["run"]["vru"]["EGO"]
        assert e["collisions"] == 0, scen.egos[0]
        assert e["min_dist_vru"] is not None and e["min_dist_vru"] > 0.3, scen.egos[0]
        log = res.log
        v0 = scen.egos[0].depart_speed
        near = log[(log.s > ZEBRA_S - 25.0) & (log.s < ZEBRA_S)]
        if len(near) and near.speed.min() < 0.6 * v0:
            yielded += 1
        # where it stood, it stood before the stripes, never on them
        stood = log[(log.speed < 0.05) & (log.s + front > ZEBRA_S - 15.0)]
        assert (stood.s + front <= ZEBRA_S + 0.05).all(), scen.egos[0]
    assert yielded >= N_VARIANTS // 2  # the pedestrians are timed to be on the zebra


def test_vru_metrics_are_in_metrics_json(variant_runs):
    scen, res, m = variant_runs[0]
    e = m["run"]["vru"]["EGO"]
    for key in (
        "collisions",
        "min_dist_vru",
        "time_to_pass",
        "a_lon_max",
        "a_lat_max",
        "jerk_lon_max",
        "jerk_lat_max",
        "boundary_violations",
        "boundary_excess_max",
        "solved_in_period",
        "solve_time_p50",
        "solve_time_p99",
        "solver_status",
    ):
        assert key in e
    assert e["cycles"] == pytest.approx(10 * (scen.info.duration - scen.egos[0].depart), abs=1.5)
    assert 0.0 <= e["solved_in_period"] <= 1.0
    assert sum(e["solver_status"].values()) >= e["cycles"]
    assert e["a_lat_max"] < 3.0 and e["boundary_excess_max"] < 0.2


def test_the_whole_urban_vru_run_yields_at_the_zebra_and_reaches_its_goal():
    """`cosim run urban-vru` as it is (60 s, ca-mpc, predictions from V2X only), in process:
    the ego yields to the pedestrians of the zebra, passes it once it is clear and reaches the
    end of its route, with no collision and no fallback of the co-simulator."""
    scen = load_scenario("urban-vru")
    assert scen.egos[0].planner == "ca-mpc" and scen.v2x.self_perception
    planner = make_planner("ca-mpc", OPTIONS)
    res = CoSimulation(scen, link_factory=lambda spec: _SharedLink(planner)).run()
    m = run_metrics(res)
    e = m["run"]["vru"]["EGO"]
    assert e["collisions"] == 0 and e["min_dist_vru"] > 0.15
    assert e["time_to_pass"] is not None
    assert res.egos["EGO"].t_goal is not None  # it reached the end of its route
    assert not any(ev.kind.startswith("fallback") for ev in res.events)
    log = res.log
    front = scen.vehicle.cog_to_front
    stood = log[(log.speed < 0.05) & (log.s + front > ZEBRA_S - 15.0) & (log.s < ZEBRA_S)]
    assert len(stood) > 0  # it waited at the zebra ...
    assert (stood.s + front <= ZEBRA_S + 0.05).all()  # ... before the stripes
    # every cycle answered with a usable trajectory (how fast is a benchmark's question, not a
    # test's: bench_ca_mpc.py; under a loaded machine the wall clock says nothing here)
    assert e["failed_cycles"] == 0 and m["egos"]["EGO"]["invalid_trajectories"] == 0
