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


def test_v_ref_defaults_to_table_1s_2_5_m_s_in_both_planners():
    assert CaMpcSettings().v_ref == 2.5
    for name in ("ca-mpc", "t-mpc"):
        planner = make_planner(name, {"workers": 0} if name == "t-mpc" else {})
        try:
            assert planner.settings.v_ref == 2.5, name
        finally:
            getattr(planner, "close", lambda: None)()


def test_v_ref_tops_the_adaptive_reference_velocity_and_none_means_the_target_speed():
    from planners.ca_mpc.cycle import reference_top

    class _Req:
        target_speed = 8.3

    assert reference_top(_Req(), CaMpcSettings()) == 2.5
    assert reference_top(_Req(), CaMpcSettings(v_ref=None)) == 8.3
    _Req.target_speed = 1.0  # never faster than the request asks
    assert reference_top(_Req(), CaMpcSettings()) == 1.0
    assert make_planner("ca-mpc", {"v_ref": "none"}).settings.v_ref is None
    with pytest.raises(PlannerOptionError):
        make_planner("ca-mpc", {"v_ref": -1.0})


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
        assert data["ego"][0]["planner_options"] == {"v_ref": "none"}, path
    assert load_scenario("urban-vru").egos[0].planner_options["v_ref"] is None
    doc = (ROOT / "docs" / "experiments" / "exp1-urban-vru.md").read_text()
    assert "table1.toml" in doc and "v_ref" in doc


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


