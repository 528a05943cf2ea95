"""`cosim replay`: the same planner with the same settings, re-driven open loop on a run's
recorded PlanRequests, reproduces the recorded trajectories exactly; another planner gives a
per-cycle diff; bad input is one line."""

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from cosim.recording import MCAP_NAME, ReplayError
from cosim.replay import horizon_diff, read_recording, replay_run, same_trajectory
from v2x.plan import Trajectory


def _run(tmp_path, name, duration, planner=None, options=None):
    from cosim.runner import run_scenario
    from cosim.scenario import load_scenario

    scen = load_scenario(name).with_overrides(duration=duration)
    if planner is not None:
        egos = tuple(
            dataclasses.replace(e, planner=planner, planner_options=options or {}, role="none")
            for e in scen.egos
        )
        scen = dataclasses.replace(scen, egos=egos, features={})
    run_dir, result, _ = run_scenario(scen, tmp_path, planners="in-process", mcap=True)
    return run_dir, result


def _all_identical(res) -> None:
    assert res.rows
    bad = [r for r in res.rows if not r.identical]
    assert not bad, bad[:3]
    compared = [r for r in res.rows if r.samples]
    assert compared and all(r.pos_max == 0.0 and r.speed_max == 0.0 for r in compared)


@pytest.mark.sumo
@pytest.mark.slow
def test_lane_follow_replay_reproduces_the_recorded_trajectories(tmp_path):
    run_dir, result = _run(tmp_path, "roundabout-platoon", 6.0, planner="lane-follow")
    rec = read_recording(run_dir)
    n_cycles = sum(len(v) for v in rec.requests.values())
    assert n_cycles > 50
    res = replay_run(run_dir)
    _all_identical(res)
    assert len(res.rows) == n_cycles
    assert all(s["planner"] == "lane-follow" for s in res.planners.values())
    diff = pd.read_csv(res.out / "diff.csv")
    assert len(diff) == n_cycles and diff["identical"].all()
    summary = json.loads((res.out / "summary.json").read_text())
    for ego, s in summary["egos"].items():
        assert s["identical"] == s["cycles"] == len(rec.requests[ego])
    assert (res.out / "trajectories.mcap").stat().st_size > 0
    # a second replay goes beside the first, never over it
    again = replay_run(run_dir)
    assert again.out != res.out and again.out.parent == res.out.parent


@pytest.mark.sumo
@pytest.mark.slow
def test_ca_mpc_replay_reproduces_a_short_urban_vru_run(tmp_path):
    """EXP1's planner (CasADi, warm-started from its previous solution) on its own scenario:
    a fresh planner fed the same requests in the same order answers bit for bit the same."""
    run_dir, result = _run(tmp_path, "urban-vru", 3.0)
    res = replay_run(run_dir)
    assert {s["planner"] for s in res.planners.values()} == {"ca-mpc"}
    _all_identical(res)
    assert len(res.rows) >= 25


@pytest.mark.sumo
@pytest.mark.slow
def test_another_planner_gives_a_per_cycle_diff(tmp_path):
    run_dir, _ = _run(tmp_path, "roundabout-platoon", 4.0, planner="lane-follow")
    # lane-follow with a shorter horizon (text, typed by the planner): other answers, compared
    # over the common part of the horizons
    res = replay_run(run_dir, options={"horizon": "2.0"})
    assert res.out.name == "lane-follow"
    assert all(s["options"] == {"horizon": "2.0"} for s in res.planners.values())
    assert not any(r.identical for r in res.rows)
    rows = [r for r in res.rows if r.samples]
    assert len(rows) == len(res.rows)
    assert all(math.isfinite(r.pos_max) and r.pos_max >= r.pos_rms >= 0.0 for r in rows)
    assert all(r.solve_time_replayed >= 0.0 and r.plan_wall_replayed > 0.0 for r in res.rows)
    other = replay_run(run_dir, planner="platoon-leader")
    assert other.out.name == "platoon-leader" and not any(r.identical for r in other.rows)


def _traj(t, x, speed, **kw):
    n = len(t)
    return Trajectory(
        t=np.asarray(t, float),
        x=np.asarray(x, float),
        y=np.zeros(n),
        heading=np.zeros(n),
        speed=np.asarray(speed, float),
        accel=np.zeros(n),
        curvature=np.zeros(n),
        **kw,
    )


def test_horizon_diff_closed_form():
    rec = _traj([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 3.0], [1.0, 1.0, 1.0, 1.0])
    # shifted by 0.5 m, 0.2 m/s faster, defined on [1, 4]: compared at t = 1, 2, 3
    new = _traj([1.0, 2.0, 3.0, 4.0], [1.5, 2.5, 3.5, 4.5], [1.2, 1.2, 1.2, 1.2])
    pos_max, pos_rms, speed_max, n = horizon_diff(rec, new)
    assert n == 3
    assert pos_max == pytest.approx(0.5) and pos_rms == pytest.approx(0.5)
    assert speed_max == pytest.approx(0.2)
    apart = _traj([5.0, 6.0], [0.0, 1.0], [1.0, 1.0])
    assert horizon_diff(rec, apart)[3] == 0 and math.isnan(horizon_diff(rec, apart)[0])


def test_same_trajectory_ignores_only_the_solve_time():
    a = _traj([0.0, 1.0], [0.0, 1.0], [1.0, 1.0], planner_id="p", solve_time=0.01, seq=3)
    assert same_trajectory(a, dataclasses.replace(a, solve_time=0.5))
    assert not same_trajectory(a, dataclasses.replace(a, seq=4))
    b = _traj([0.0, 1.0], [0.0, np.nextafter(1.0, 2.0)], [1.0, 1.0], planner_id="p", seq=3)
    assert not same_trajectory(a, b)
    c = dataclasses.replace(a, controls={"steer": np.zeros(2)})
    assert not same_trajectory(a, c)


def _cosim(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "cosim.cli", *args], cwd=cwd, capture_output=True, text=True
    )


def test_replay_without_a_recording_says_so_in_one_line(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.json").write_text("{}")
    r = _cosim("replay", "run", cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "cosim: error: run has no recording (run.mcap); run with `cosim run ... --mcap`"
    ]
    with pytest.raises(ReplayError, match="no recording"):
        replay_run(tmp_path / "run")
    (tmp_path / "run" / MCAP_NAME).write_bytes(b"not an mcap file")
    with pytest.raises(ReplayError, match="cannot read the recording"):
        replay_run(tmp_path / "run")


@pytest.mark.slow
@pytest.mark.sumo
def test_replay_with_an_unknown_planner_says_which_in_one_line(tmp_path):
    run_dir, _ = _run(tmp_path, "roundabout-platoon", 1.0, planner="lane-follow")
    r = _cosim("replay", str(run_dir), "--planner", "no-such-planner", cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown planner 'no-such-planner'" in lines[0]
    r = _cosim("replay", str(run_dir), "--planner-option", "no_such_option=1", cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "no_such_option" in r.stderr
    assert not (run_dir / "replay").exists()  # nothing written
    r = _cosim("replay", str(run_dir), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "cycles identical" in r.stdout and "replay: " in r.stdout
