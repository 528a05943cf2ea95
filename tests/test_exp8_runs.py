"""EXP8 in closed loop: the MPCC on the dynamic plant in `wet-evasion`, over 20 seeded variants of
its `[spaces.step-out]` (ego speed, gap at the step-out) in which braking alone cannot stop in
time (real SUMO, in-process planner, one MPCC built once and reset between runs)."""

import pytest

from cosim.batch.apply import apply_variant, variant_scenarios
from cosim.batch.space import VariantSpace
from cosim.features.evasion.variants import step_out, stopping_distance
from cosim.links import InProcessLink
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import load_scenario
from planners.mpcc import MpccPlanner

LEAD, AFTER = 1.5, 3.0
"""wet-evasion's [evasion] step_out_lead and step_out_after: the ego departs LEAD s before the
step-out; the run ends AFTER s past it [s]."""


@pytest.fixture(scope="module")
def setting():
    base = load_scenario("wet-evasion")
    ev = base.feature("evasion")
    assert (ev.step_out_lead, ev.step_out_after) == (LEAD, AFTER)
    t_so, x_cross = step_out(base, ev.person, ev.step_out_horizon)
    return base, t_so, x_cross, MpccPlanner()


def _run(setting, scen):
    planner = setting[3]
    planner.reset()
    res = CoSimulation(scen, link_factory=lambda spec: InProcessLink(planner)).run()
    return scen, res, run_metrics(res)


@pytest.fixture(scope="module")
def runs(setting, tmp_path_factory):
    base = setting[0]
    got = variant_scenarios(base, base.space("step-out"), 20, 2026, tmp_path_factory.mktemp("v"))
    return [(params, *_run(setting, scen)) for params, scen in got]


def test_the_scenario_uses_the_mpcc_on_the_dynamic_plant():
    scen = load_scenario("wet-evasion")
    assert scen.egos[0].planner == "mpcc"
    assert scen.plant.model == "dynamic" and scen.plant.controller == "feed-through"
    assert scen.info.friction == 0.5 and scen.planner_friction == 0.5


@pytest.mark.slow
@pytest.mark.sumo
def test_the_pedestrian_steps_out_in_front_of_the_ego(setting):
    _, t_so, x_cross, _ = setting
    assert 14.0 < t_so < 17.0 and 248.5 <= x_cross <= 251.5  # onto the crossing


@pytest.mark.slow
@pytest.mark.sumo
def test_braking_alone_cannot_stop_in_any_variant(runs, setting):
    _, t_so, x_cross, _ = setting
    speeds = {round(v["ego_speed"], 3) for v, *_ in runs}
    assert len(runs) >= 20 and len(speeds) == len(runs)  # distinct (speed, step-out) pairs
    for v, scen, res, _ in runs:
        speed, gap_share = v["ego_speed"], v["step_out_gap_share"]
        gap = gap_share * stopping_distance(speed, scen.info.friction)
        assert stopping_distance(speed, scen.info.friction) > gap, v  # the closed form
        # ... and the run is set up as the variant says: at constant speed the ego's front
        # would be `gap` short of the crossing at the step-out time
        first = res.log.iloc[0]
        front = float(first.x) + scen.vehicle.cog_to_front
        t_free = t_so - float(first.t)
        assert first.speed == pytest.approx(speed)
        assert x_cross - (front + speed * t_free) == pytest.approx(gap, abs=0.05 * speed)


@pytest.mark.slow
@pytest.mark.sumo
def test_the_mpcc_avoids_the_pedestrian_in_every_variant(runs, setting):
    _, _, x_cross, _ = setting
    for v, scen, res, m in runs:
        e = m["egos"]["EGO"]
        assert e["collisions"] == 0, v
        assert e["min_dist_vru"] is not None and e["min_dist_vru"] > 0.3, v
        assert e["fallback_stops"] == 0, v
        last = res.log.iloc[-1]
        # reached the pedestrian's line (beside or past it, without touching), or stopped
        assert last.x + scen.vehicle.cog_to_front > x_cross or last.speed < 0.1, v


@pytest.mark.slow
@pytest.mark.sumo
def test_evasion_metrics_are_reported_and_physical(runs):
    for v, _scen, _res, m in runs:
        x = m["run"]["evasion"]["EGO"]
        for key in (
            "collisions",
            "min_dist_vru",
            "a_lat_max",
            "a_lat_max_over_mu_g",
            "friction_use_max",
            "sideslip_max",
            "yaw_rate_max",
            "road_departure",
            "road_departure_max",
            "solve_time_median",
            "solve_time_p99",
        ):
            assert key in x, key
        # the tyres cannot give more than the road's mu g (a few % for the CoG's extra terms)
        assert x["a_lat_max_over_mu_g"] <= 1.03, v
        assert x["a_lat_max_over_mu_g"] <= x["friction_use_max"] <= 1.1, v
        assert x["sideslip_max"] < 0.15 and x["yaw_rate_max"] < 1.0, v
        assert not x["road_departure"], v
        assert x["solves"] >= (LEAD + AFTER) / 0.1 - 1


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("belief", [0.3, 0.8])
def test_planner_friction_belief_differs_from_the_road(setting, belief, tmp_path):
    """The mu-mismatch variant: the planner is told `belief`, the plant's road has 0.5."""
    params = {"ego_speed": 15.0, "step_out_gap_share": 0.85, "planner_friction": belief}
    scen = apply_variant(setting[0], params, tmp_path, VariantSpace().with_fixed(**params))
    scen, res, m = _run(setting, scen)
    assert scen.planner_friction == belief and scen.info.friction == 0.5
    x = m["run"]["evasion"]["EGO"]
    assert x["a_lat_max_over_mu_g"] <= 1.03  # the plant's physics holds whatever the belief
    if belief < 0.5:  # a cautious belief still avoids
        assert m["egos"]["EGO"]["collisions"] == 0


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.zenoh
def test_same_variant_twice_gives_the_same_log(setting, tmp_path, monkeypatch):
    """Determinism with the MPCC (iteration caps, not time limits): a variant run in process and
    again with a fresh MPCC in its own planner process over Zenoh (not the planner object of the
    first run) gives the same log, bit for bit but for the wall-clock columns."""
    import pandas as pd

    from cosim.recorder import NONDETERMINISTIC_COLUMNS
    from cosim.remote_planners import STARTUP_TIMEOUT_ENV
    from cosim.runner import run_scenario

    base = setting[0]
    ((_, scen),) = variant_scenarios(base, base.space("step-out"), 1, 2026, tmp_path / "v")
    _, res, _ = _run(setting, scen)
    monkeypatch.setenv(STARTUP_TIMEOUT_ENV, "900")  # a hang guard on a loaded machine
    _, again, _ = run_scenario(scen, tmp_path / "run", planners="process", deadline=120.0)
    assert again.links["EGO"]["deadline_misses"] == 0
    cols = list(NONDETERMINISTIC_COLUMNS)
    pd.testing.assert_frame_equal(
        res.log.drop(columns=cols).reset_index(drop=True),
        again.log.drop(columns=cols).reset_index(drop=True),
        check_exact=True,
    )


@pytest.mark.slow
@pytest.mark.sumo
def test_the_scenario_as_shipped_avoids_the_pedestrian(setting):
    """`wet-evasion` itself (ego from x = 10 m at 13.89 m/s), through the encounter."""
    _, _, _, planner = setting
    planner.reset()
    scen = load_scenario("wet-evasion").with_overrides(duration=22.0)
    res = CoSimulation(scen, link_factory=lambda spec: InProcessLink(planner)).run()
    m = run_metrics(res)
    x = m["run"]["evasion"]["EGO"]
    assert x["collisions"] == 0 and x["min_dist_vru"] > 0.5
    assert x["sideslip_max"] < 0.1 and not x["road_departure"]
    assert res.log.x.iloc[-1] > 260.0  # past the crossing
