"""EXP4 in real libsumo runs of the `roadworks` scenario: camera + DENM, DENM only, camera only,
neither; the strict [roadworks] tables; the planner over Zenoh sees the same map versions."""

import json

import numpy as np
import pandas as pd
import pytest

from cosim.errors import ScenarioError
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics, summary_table
from cosim.recorder import NONDETERMINISTIC_COLUMNS
from cosim.runner import run_scenario
from cosim.scenario import load_scenario, load_scenario_file
from sumo_nets import scenario_dir

DURATION = 30.0
"""The ego (13.89 m/s from x = 10 m) is at x = 427 m: past the works (200..360 m) and back."""

VARIANTS = {
    "both": (True, True),
    "denm-only": (False, True),
    "camera-only": (True, False),
    "neither": (False, False),
}

pytestmark = pytest.mark.usefixtures("planner_startup_guard")


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name, (cam, denm) in VARIANTS.items():
        scen = load_scenario("roadworks").with_overrides(
            duration=DURATION, features={"roadworks": {"perception": cam, "denm": denm}}
        )
        res = CoSimulation(scen).run()
        out[name] = (res, run_metrics(res))
    return out


def _ego(res):
    return res.log[res.log.ego == "EGO"]


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("name", ["both", "denm-only", "camera-only"])
def test_ego_leaves_the_closed_lane_passes_and_returns(runs, name):
    res, m = runs[name]
    rw = m["run"]["roadworks"]["EGO"]
    log = _ego(res)
    x, y = log.x.to_numpy(), log.y.to_numpy()
    # beside the straight part of the row (bollards at y = -0.2) the ego is in the open lane
    beside = (x > 225.0) & (x < 335.0)
    assert beside.any() and y[beside].min() > 1.2
    # after the row's taper-out it is back in its own lane
    after = x > 415.0
    assert after.any() and np.all(np.abs(y[after] + 1.75) < 0.5)
    assert m["run"]["collisions"] == 0
    assert rw["boundary_violations"] == 0 and rw["closure_violations"] == 0
    assert rw["min_clearance_bollards"] > 0.5
    assert rw["a_lat_max"] < 2.0 and rw["lat_jerk_max"] < 25.0
    assert m["egos"]["EGO"]["fallback_stops"] == 0


@pytest.mark.slow
@pytest.mark.sumo
def test_camera_map_versions_and_perception_figures(runs):
    res, m = runs["both"]
    rw = m["run"]["roadworks"]["EGO"]
    stack = res.features["roadworks"].stacks["EGO"]
    versions = [u.version for u in stack.map.history]
    assert versions == list(range(1, len(versions) + 1))
    assert stack.map.history[0].source == "denm" and rw["camera_updates"] > 5
    assert rw["detection_precision"] > 0.85 and rw["detection_recall"] > 0.85
    assert rw["track_recall"] > 0.9 and rw["position_error_mean"] < 0.2
    assert rw["boundary_error_mean"] < 0.15 and rw["boundary_error_max"] < 0.4
    # first sight to the first camera version: a few frames (3 hits on 3 bollards)
    assert 0.0 < rw["map_update_latency"] < 2.0
    assert rw["first_sight"] < rw["first_camera_update"]


@pytest.mark.slow
@pytest.mark.sumo
def test_denm_only_closes_the_lane_before_the_camera_could(runs):
    res, m = runs["denm-only"]
    rw = m["run"]["roadworks"]["EGO"]
    assert rw["camera_updates"] == 0 and rw["denm_updates"] == 1 and rw["frames"] == 0
    assert rw["first_denm_update"] < 1.0
    assert rw["detection_precision"] is None and rw["boundary_error_mean"] is None


@pytest.mark.slow
@pytest.mark.sumo
def test_without_perception_and_denm_the_collision_is_reported(runs):
    res, m = runs["neither"]
    rw = m["run"]["roadworks"]["EGO"]
    assert rw["map_versions"] == 0
    assert m["run"]["collisions"] > 0 and m["egos"]["EGO"]["collisions_overlap"] > 0
    hits = [e for e in res.events if e.kind == "collision-overlap"]
    assert hits and all("bollard" in e.detail for e in hits)
    assert rw["closure_violations"] > 0 and rw["closure_violation_max"] > 1.0
    assert rw["min_clearance_bollards"] == 0.0
    assert "closure violations" in summary_table(m)


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.zenoh
def test_planner_process_over_zenoh_gets_the_same_map(tmp_path):
    scen = load_scenario("roadworks").with_overrides(duration=3.0)
    _, local, _ = run_scenario(scen, tmp_path / "a", planners="in-process")
    # lockstep with a deadline no healthy planner reaches: the answers, not the load, shape the log
    run_dir, remote, metrics = run_scenario(
        scen, tmp_path / "b", planners="process", deadline=120.0
    )
    cols = [c for c in local.log.columns if c not in NONDETERMINISTIC_COLUMNS]
    # exact (the whole run, through the bollards, in tests/test_determinism.py)
    pd.testing.assert_frame_equal(local.log[cols], remote.log[cols], check_exact=True)
    ups = json.loads((run_dir / "map_updates.json").read_text())
    assert [u["map_version"] for u in ups] == [1] and ups[0]["source"] == "denm"
    assert (run_dir / "roadworks.png").is_file()
    assert metrics["run"]["roadworks"]["EGO"]["denm_updates"] == 1


ROADWORKS_TOML = (scenario_dir("roadworks") / "scenario.toml").read_text()


def _load_with(tmp_path, text):
    folder = scenario_dir("roadworks")
    p = tmp_path / "scenario.toml"
    # keep the scenario's files: point at them by absolute path
    text = text.replace('net = "roadworks.net.xml"', f'net = "{folder / "roadworks.net.xml"}"')
    text = text.replace(
        'routes = ["traffic.rou.xml"]', f'routes = ["{folder / "traffic.rou.xml"}"]'
    )
    text = text.replace(
        'additional = ["objects.add.xml"]', f'additional = ["{folder / "objects.add.xml"}"]'
    )
    p.write_text(text)
    return load_scenario_file(p)


def test_roadworks_tables_load_strictly(tmp_path):
    scen = _load_with(tmp_path, ROADWORKS_TOML)
    rw = scen.feature("roadworks")
    assert rw.camera.max_range == 80.0 and rw.prior_map == "open"
    bad = ROADWORKS_TOML.replace("pixel_noise = 1.0", "pixel_nosie = 1.0")
    with pytest.raises(ScenarioError, match=r"\[roadworks\].*camera.*unknown key 'pixel_nosie'"):
        _load_with(tmp_path, bad)
    bad = ROADWORKS_TOML.replace("miss_rate = 0.05", "miss_rate = 1.5")
    with pytest.raises(ScenarioError, match="miss_rate must be in"):
        _load_with(tmp_path, bad)
    bad = ROADWORKS_TOML.replace('prior_map = "open"', 'prior_map = "closed"')
    with pytest.raises(ScenarioError, match="prior_map.*must be one of"):
        _load_with(tmp_path, bad)
    bad = ROADWORKS_TOML.replace("perception = true", 'perception = "yes"')
    with pytest.raises(ScenarioError, match="perception.*true or false"):
        _load_with(tmp_path, bad)
    bad = ROADWORKS_TOML.replace("lane_index = 0", 'lane_index = 0\negos = ["NOPE"]')
    with pytest.raises(ScenarioError, match=r"\[roadworks\]: 'NOPE' in egos is not an ego"):
        _load_with(tmp_path, bad)
    bad = ROADWORKS_TOML.replace("heading_sigma = 0.003", "heading_sigma = -1.0")
    with pytest.raises(ScenarioError, match="GNSS sigmas"):
        _load_with(tmp_path, bad)


def test_roadworks_switches_need_a_roadworks_scenario(capsys):
    with pytest.raises(ScenarioError, match="no \\[roadworks\\] table"):
        load_scenario("urban-vru").with_overrides(features={"roadworks": {"perception": False}})
    from cosim.cli import main

    assert main(["run", "urban-vru", "--no-perception", "--in-process", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cosim: error:") and "[roadworks]" in err and len(err.splitlines()) == 1


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("seed", [1, 6])
def test_other_seeds_keep_the_boundary_error_bound_and_no_violation(seed):
    """Seeds 1 and 6 once made the camera confirm a false bollard far beyond the works (now
    one track, no row); the bound is the one stated in test_perception."""
    from test_perception import BOUNDARY_ERROR_MAX_BOUND, BOUNDARY_ERROR_MEAN_BOUND

    scen = load_scenario("roadworks").with_overrides(duration=DURATION, seed=seed)
    res = CoSimulation(scen).run()
    m = run_metrics(res)
    rw = m["run"]["roadworks"]["EGO"]
    assert m["run"]["collisions"] == 0
    assert rw["boundary_violations"] == 0 and rw["closure_violations"] == 0
    assert rw["boundary_error_mean"] < BOUNDARY_ERROR_MEAN_BOUND
    assert rw["boundary_error_max"] < BOUNDARY_ERROR_MAX_BOUND
