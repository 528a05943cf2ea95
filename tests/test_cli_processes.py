"""`cosim run` with planner processes: Ctrl-C leaves no orphan process and no run directory."""

import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

HANG_GUARD = 600.0
"""Polls end after this long [s] only so that a hang fails instead of blocking the suite: no
duration is asserted."""


def processes_with(text: str) -> list[int]:
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if text in cmd and "pytest" not in cmd:
                pids.append(int(d.name))
    return pids


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.zenoh
def test_ctrl_c_stops_the_planners_and_keeps_no_half_run(tmp_path):
    run_id = f"ctrlc-{uuid.uuid4().hex[:8]}"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cosim.cli",
            "run",
            "roundabout-platoon",
            "--run-id",
            run_id,
            "--out",
            str(tmp_path),
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    # events, not times: the three planner processes are up (the loop only guards against a
    # hang, HANG_GUARD s), then Ctrl-C
    end = time.monotonic() + HANG_GUARD
    while len(processes_with(f"--run {run_id}")) < 3 and time.monotonic() < end:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    planners = processes_with(f"--run {run_id}")
    assert len(planners) == 3, "three planner processes should have started"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=HANG_GUARD)
    assert proc.returncode == 130, err.decode()
    assert b"interrupted" in err
    end = time.monotonic() + HANG_GUARD  # the planners are reaped before cosim exits
    while processes_with(f"--run {run_id}") and time.monotonic() < end:
        time.sleep(0.1)
    assert processes_with(f"--run {run_id}") == []
    assert list(tmp_path.iterdir()) == []


def test_planner_serve_rejects_an_unknown_planner(capsys):
    from cosim.cli import main

    code = main(["planner", "serve", "--planner", "nope", "--ego", "E", "--run", "r"])
    err = capsys.readouterr().err
    assert code == 2 and "unknown planner 'nope'" in err and "lane-follow" in err
