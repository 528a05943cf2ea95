"""Fidelity to the D4.2 text (issue 20): Table 1's reference velocity, constraints on every stage
of eq. 2.1, the numbers stated in docstrings, and Table 2's timing interval and e_lat points."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import planners.models as models
from cosim.scenario import load_scenario, load_scenario_file
from planners.ca_mpc.settings import CaMpcSettings
from planners.errors import PlannerOptionError
from planners.registry import make_planner

ROOT = Path(__file__).resolve().parents[1]
URBAN = ROOT / "sumo_nets" / "urban-vru"


# -- 1. Table 1's reference velocity ------------------------------------------------------------


@pytest.mark.slow
def test_v_ref_defaults_to_table_1s_2_5_m_s_in_both_planners():
    assert CaMpcSettings().v_ref == 2.5
    for name in ("ca-mpc", "t-mpc"):
        planner = make_planner(name, {"workers": 0} if name == "t-mpc" else {})
        try:
            assert planner.settings.v_ref == 2.5, name
        finally:
            getattr(planner, "close", lambda: None)()


@pytest.mark.slow
def test_v_ref_tops_the_adaptive_reference_velocity_or_the_target_speed_does():
    from planners.ca_mpc.cycle import reference_top

    class _Req:
        target_speed = 8.3

    assert reference_top(_Req(), CaMpcSettings()) == 2.5
    assert reference_top(_Req(), CaMpcSettings(v_ref_from_target=True)) == 8.3
    _Req.target_speed = 1.0  # never faster than the request asks
    assert reference_top(_Req(), CaMpcSettings()) == 1.0
    assert make_planner("ca-mpc", {"v_ref_from_target": "true"}).settings.v_ref_from_target
    with pytest.raises(PlannerOptionError):
        make_planner("ca-mpc", {"v_ref": -1.0})


@pytest.mark.slow
def test_by_default_the_car_drives_at_table_1s_2_5_m_s_whatever_the_target_speed():
    from exp1_helpers import arc_reference, closed_loop, ego_state

    from planners.ca_mpc.planner import CaMpcPlanner

    planner = CaMpcPlanner(CaMpcSettings())
    _, _, egos = closed_loop(planner, arc_reference(None), ego_state(0.0, 0.0, 0.0, 2.5), 8.3, 30)
    assert all(abs(e.speed - 2.5) < 0.25 for e in egos[5:])


@pytest.mark.slow
def test_table1_toml_runs_exp1_with_every_planner_option_at_table_1():
    scen = load_scenario_file(URBAN / "table1.toml")
    (ego,) = scen.egos
    assert ego.planner == "ca-mpc" and ego.planner_options == {}
    assert ego.depart_speed == CaMpcSettings().v_ref == 2.5
    cfg = make_planner("ca-mpc", ego.planner_options).settings
    assert (cfg.horizon_steps, cfg.dt, cfg.n_segments, cfg.n_obstacles, cfg.epsilon) == (
        35,
        0.2,
        5,
        4,
        0.05,
    )
    assert "vru" in tomllib.loads((URBAN / "table1.toml").read_text())


def test_urban_vru_departs_from_table_1_explicitly_and_its_docs_say_so():
    for path in ("scenario.toml", "t-mpc.toml"):
        data = tomllib.loads((URBAN / path).read_text())
        assert data["ego"][0]["planner_options"] == {"v_ref_from_target": True}, path
    assert load_scenario("urban-vru").egos[0].planner_options["v_ref_from_target"] is True
    doc = (ROOT / "docs" / "experiments" / "exp1-urban-vru.md").read_text()
    assert "table1.toml" in doc and "v_ref_from_target = true" in doc


# -- 4. the slip-angle claim of planners/models.py ----------------------------------------------


def _slip_excess(delta: float) -> float:
    """(exact - small-angle) / small-angle slip angle with Table 3's axles [-]."""
    p = models.VehicleParams()
    small = math.atan(p.l_r * delta / p.wheelbase)
    return (models.slip_angle(delta, p) - small) / small


def test_slip_angle_claim_states_the_computed_differences():
    assert round(100.0 * _slip_excess(0.2), 2) == 1.34
    # 0.5 % is reached at about 0.12 rad (bisection)
    lo, hi = 0.01, 0.2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _slip_excess(mid) < 0.005 else (lo, mid)
    assert round(lo, 2) == 0.12
    assert abs(_slip_excess(0.1) - 0.1**2 / 3.0) < 2e-4  # about delta^2 / 3
    doc = " ".join(models.__doc__.split())
    assert "1.34 % at |delta| = 0.2 rad" in doc and "0.5 % at |delta| = 0.12 rad" in doc
    assert "less than 0.5 %" not in doc
    assert np.isclose(models.VehicleParams().wheelbase, 2.701)


# -- 2. every stage constrained (eq. 2.1) -------------------------------------------------------


def _last_stage_case(terminal: bool):
    """(solve without obstacles, solve with an obstacle on the free solution's last state only,
    disc offsets, that obstacle) on a straight lane at 6 m/s."""
    from exp1_helpers import arc_reference, ego_state, request

    from planners.ca_mpc.cycle import prepare
    from planners.ca_mpc.local import cold_start
    from planners.ca_mpc.problem import LocalSolver
    from planners.ca_mpc.settings import CaMpcWeights

    cfg = CaMpcSettings(v_ref_from_target=True, terminal_constraints=terminal, sqp_iters=8)
    solver = LocalSolver(cfg)
    req = request(0.0, ego_state(0.0, 0.0, 0.0, 6.0), arc_reference(None), 6.0)
    cyc = prepare(req, cfg, CaMpcWeights(), solver.layout, [], None)
    w0 = cold_start(cyc, solver.layout)
    free = solver.solve(cyc.params, cyc.x_init, w0, s_max=cyc.s_max)
    x_n = solver.layout.split(free.w)[0][-1]
    obs = solver.layout.empty_obstacles()
    ob = np.array([x_n[0], x_n[1] + 1.0, 1.5, 0.0, 0.0, 0.0])  # 1 m left of x_N, r = 1.5 m
    obs[-1, 0, :] = ob  # stage N only: no other stage sees it
    half_w = 0.5 * req.ego.width + cfg.road_margin
    p = solver.layout.pack(
        cyc.window,
        cyc.l_r,
        cyc.wheelbase,
        half_w,
        cyc.discs.offsets,
        CaMpcWeights(),
        obs,
        solver.layout.empty_homotopy(),
    )
    res = solver.solve(p, cyc.x_init, free.w, s_max=cyc.s_max)
    return solver, free, res, np.asarray(cyc.discs.offsets), ob


def _last_clearance(solver, res, offsets, ob) -> float:
    x_n = solver.layout.split(res.w)[0][-1]
    cx = x_n[0] + offsets * math.cos(x_n[2])
    cy = x_n[1] + offsets * math.sin(x_n[2])
    return float(np.min(np.hypot(cx - ob[0], cy - ob[1])) - ob[2])


@pytest.mark.slow
def test_the_last_stage_carries_the_road_and_chance_constraints():
    on = CaMpcSettings()
    assert on.terminal_constraints
    from planners.ca_mpc.problem import LocalSolver

    solver = LocalSolver(on)
    n, nx = on.horizon_steps, 7
    nr = solver.stage.size1_out(2)
    assert solver.terminal.size1_out(1) == nr
    assert solver.lbg.size == n * nx + (n - 1) * nr + nr  # rows on stages 1 .. N
    assert not solver.equality[-nr:].any()

    solver, free, res, offsets, ob = _last_stage_case(terminal=True)
    assert free.success and res.success
    # the obstacle seen only at k = N moves the last state out of it (up to the slack d_max)
    assert _last_clearance(solver, free, offsets, ob) < -0.3
    assert _last_clearance(solver, res, offsets, ob) >= -on.slack_max - 1e-3


@pytest.mark.slow
def test_without_terminal_constraints_the_last_state_is_free_of_them():
    solver, free, res, offsets, ob = _last_stage_case(terminal=False)
    assert res.success
    assert _last_clearance(solver, res, offsets, ob) < -0.3  # as before issue 20
    assert np.allclose(res.w, free.w, atol=1e-6)


# -- 3. and 6. Table 2: the seed's timing interval, e_lat of one point --------------------------


@pytest.fixture(scope="module")
def bench_short():
    from cosim.features.platoon.bench_trajectories import run_benchmark

    return run_benchmark(["raw"], duration=6.0)


@pytest.mark.sumo
@pytest.mark.slow
def test_table_2_times_the_seeds_interval_and_reports_the_generator_beside_it(bench_short):
    import cosim.features.platoon.bench_trajectories as bt

    table, _ = bench_short
    row = table.loc["raw"]
    for c in ("t_avg", "t_max", "t_gen_avg", "t_gen_max"):
        assert c in table.columns and row[c] > 0.0
    # the interval holds the generator's time and more (breadcrumbs, time parameterisation)
    assert row["t_avg"] > row["t_gen_avg"] and row["t_max"] >= row["t_gen_max"]
    doc = " ".join(bt.__doc__.split())
    assert "from receiving the global trajectory until the dynamic one is published" in doc
    assert "from the request's arrival to the trajectory being ready" not in doc
    assert "t_gen_avg" in bt.markdown(table)


@pytest.mark.slow
@pytest.mark.sumo
def test_table_2_measures_both_e_lat_at_the_control_point(bench_short):
    import cosim.features.platoon.bench_trajectories as bt

    table, runs = bench_short
    res, _ = runs["raw"]
    ref = res.egos["P2"].ref
    ss = np.append(np.arange(0.0, ref.length, 0.5), ref.length)
    cx, cy = (np.asarray(a) for a in ref.position(ss))
    d, _ = bt.centre_errors(res, "P2", ss, cx, cy)
    row = table.loc["raw"]
    assert row["e_lat_avg_cent"] == pytest.approx(float(np.abs(d).mean()))
    # the centre of gravity's error (the log's e_lat) is beside it, labelled, and differs
    assert row["e_lat_avg_cent_cog"] == pytest.approx(
        float(np.abs(res.log[res.log.ego == "P2"].e_lat).mean())
    )
    assert row["e_lat_avg_cent"] != row["e_lat_avg_cent_cog"]
    doc = (ROOT / "docs" / "experiments" / "exp2-roundabout-platoon.md").read_text()
    assert "e_lat_avg_cent_cog" in doc and "of the same control point" in doc


# -- 5. EXP2's vehicle --------------------------------------------------------------------------


def test_exp2_docs_say_where_each_vehicle_value_comes_from():
    p = models.VehicleParams()
    doc = (ROOT / "docs" / "experiments" / "exp2-roundabout-platoon.md").read_text()
    assert (p.l_f, p.l_r, round(p.wheelbase, 3)) == (1.050, 1.651, 2.701)
    assert "l_f = 1.050 m, l_r = 1.651 m" in doc and "L = 2.701 m | D4.2 Table 3" in doc
    assert (p.length, p.width) == (4.69, 1.85)
    assert "length 4.69 m, width 1.85 m | Tesla Model 3 outer dimensions" in doc
