"""The default path: each of the four scenarios run end to end as `cosim run SCENARIO` runs it --
the CLI in its own process, one planner process per ego over loopback Zenoh, the shipped
defaults (msgpack, lockstep awaiting every answer, the scenario's own planners and settings) -- over its
golden duration, which includes its encounter, and its metrics.json checked. One thing differs
from a user's shell: the planners' start-up timeout is raised (a hang guard for the loaded test
machine, `COSIM_PLANNER_STARTUP_TIMEOUT`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from golden_runs import DURATIONS
from test_determinism import ENCOUNTER, STARTUP

from cosim.remote_planners import STARTUP_TIMEOUT_ENV

pytestmark = [pytest.mark.slow, pytest.mark.sumo, pytest.mark.zenoh]
ROOT = Path(__file__).resolve().parents[1]


def cosim_run(name: str, out: Path) -> tuple[Path, dict]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    env[STARTUP_TIMEOUT_ENV] = STARTUP  # a hang guard only (shipped 60 s; see test_determinism)
    proc = subprocess.run(
        [sys.executable, "-m", "cosim.cli", "run", name, "--duration", f"{DURATIONS[name]:g}"]
        + ["--out", str(out), "--quiet"],
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = out.iterdir()
    return run_dir, json.loads((run_dir / "metrics.json").read_text())


@pytest.mark.parametrize("name", list(DURATIONS))
def test_cosim_run_with_planner_processes_reaches_the_encounter_safely(name, tmp_path):
    run_dir, m = cosim_run(name, tmp_path)
    settings = json.loads((run_dir / "settings.json").read_text())
    assert settings["planners"] == "process"  # the default: planner processes over Zenoh
    for f in ("log.parquet", "plot.png"):
        assert (run_dir / f).is_file()
    run = m["run"]
    assert run["sim_time"] == DURATIONS[name]
    assert ENCOUNTER[name](m), "the run ended before its encounter"
    assert run["collisions"] == 0 and run["invalid_trajectories"] == 0
    assert run["planner_down_cycles"] == 0  # every planner process stayed up
    for ego, em in m["egos"].items():
        link = run["planner_links"][ego]
        # every request answered or counted as a miss, each miss an event of the log
        assert link["requests"] == link["answered"] + link["deadline_misses"] > 0
        assert em["missed_answers"] == link["deadline_misses"]
        assert link["answered"] > 0 and em["solve_time_p50"] is not None  # planner time
        assert em["solve_time_p50"] <= em["solve_time_p99"]
    feature = {
        "roundabout-platoon": lambda: run["platoon"]["split"] and run["platoon"]["rerouted"],
        "urban-vru": lambda: run["vru"]["EGO"]["collisions"] == 0,
        "roadworks": lambda: run["roadworks"]["EGO"]["closure_violations"] == 0,
        "wet-evasion": lambda: run["evasion"]["EGO"]["collisions"] == 0,
    }[name]
    assert feature()
