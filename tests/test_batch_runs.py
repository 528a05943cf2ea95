"""Real batches: SUMO through libsumo, in-process planners, one child process per variant.

- 6 variants of two scenarios on the local pool and on a Dask LocalCluster (loopback, two
  worker processes with one thread each) give identical tables;
- Ctrl-C stops a batch and keeps its finished variants; `--resume` runs only the missing ones;
- a variant whose process segfaults is an error row and the others finish;
- a deliberately worse planner setting (a shorter IDM gap, later braking) trips the regression
  check.

Runs are a few simulated seconds long to keep the suite short.
"""

import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd
import pytest

from cosim import cli
from cosim.batch.execute import DaskCluster, LocalPool
from cosim.batch.regression import DEFAULT_RULES, Thresholds, compare, failures
from cosim.batch.run import BatchConfig, run_batch
from cosim.batch.table import read_table
from cosim.batch.task import CRASH_ENV

pytestmark = [pytest.mark.usefixtures("planner_startup_guard"), pytest.mark.slow, pytest.mark.sumo]

N = 6
DURATION = 2.0
ROOT = Path(__file__).resolve().parents[1]


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


@pytest.fixture(scope="module", autouse=True)
def _close_zygotes():
    """The warm zygote processes of this test process end with this module."""
    from cosim.batch.zygote import ZygotePool

    yield
    ZygotePool.process_default().close()


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            kids = [
                int(k)
                for t in os.listdir(f"/proc/{p}/task")
                for k in Path(f"/proc/{p}/task/{t}/children").read_text().split()
            ]
        except OSError:
            kids = []
        out += kids
        todo += kids
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.fixture(scope="module")
def local_batches(tmp_path_factory):
    """roadworks straight through on 2 jobs; urban-vru interrupted with SIGINT, then resumed."""
    out = tmp_path_factory.mktemp("local")
    pool = LocalPool(2)
    road = run_batch(
        BatchConfig("roadworks", N, out / "roadworks", seed=3, duration=DURATION), pool
    )
    urban_dir = out / "urban-vru"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cosim.cli",
            "batch",
            "urban-vru",
            "--variants",
            str(N),
            "--seed",
            "3",
            "--duration",
            str(DURATION),
            "--jobs",
            "1",
            "--out",
            str(urban_dir),
            "--quiet",
        ],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    rows = urban_dir / "rows"
    # an event, not a time: Ctrl-C once the first variant's row is on disk (the batch runs one
    # variant at a time, so the next one is running and at least N - 1 are still to come)
    while not (rows.is_dir() and list(rows.glob("v*.json"))):
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    family = _descendants(proc.pid)  # its zygote and the simulation running in it
    seen = {p.name for p in rows.glob("v*.json")}
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    kept = {p.name: p.read_bytes() for p in rows.glob("v*.json")}
    for _ in range(200):  # reaped zygote and simulation: at most 200 polls
        if not any(_alive(p) for p in family):
            break
        time.sleep(0.05)
    interrupted = {
        "seen": seen,
        "rc": proc.returncode,
        "stderr": err,
        "kept": kept,
        "family": family,
        "table": read_table(urban_dir / "results.parquet"),
        "left": [p for p in family if _alive(p)],
    }
    urban = run_batch(
        BatchConfig("urban-vru", N, urban_dir, seed=3, duration=DURATION, resume=True), pool
    )
    return {
        "roadworks": road,
        "urban-vru": urban,
        "interrupted": interrupted,
        "urban_dir": urban_dir,
    }


@pytest.fixture(scope="module")
def dask_batches(tmp_path_factory):
    from distributed import LocalCluster

    out = tmp_path_factory.mktemp("dask")
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0"
    ) as cluster:
        ex = DaskCluster(cluster.scheduler_address)
        try:
            return {
                s: run_batch(BatchConfig(s, N, out / s, seed=3, duration=DURATION), ex)
                for s in ("roadworks", "urban-vru")
            }
        finally:
            ex.close()


@pytest.mark.parametrize("scenario", ["roadworks", "urban-vru"])
def test_local_pool_and_dask_give_identical_tables(local_batches, dask_batches, scenario):
    local, dask = local_batches[scenario].table, dask_batches[scenario].table
    assert len(local) == N and (local["status"] == "ok").all(), local["error"].tolist()
    assert list(local["variant"]) == list(range(N))
    pd.testing.assert_frame_equal(local, dask, check_exact=True)
    # the variant parameters are columns, and they really vary
    params = [c for c in local.columns if c in ("traffic_scale", "friction", "sumo_seed")]
    assert len(params) == 3 and all(local[p].nunique() == N for p in params)
    assert (local["sim_time"] == DURATION).all()
    # and the table on disk is that table, in parquet and CSV
    for name in ("results.parquet", "results.csv"):
        pd.testing.assert_frame_equal(
            read_table(local_batches[scenario].directory / name), local, check_dtype=False
        )


def test_ctrl_c_keeps_finished_variants_and_resume_runs_only_the_missing(local_batches):
    it = local_batches["interrupted"]
    assert it["rc"] == 130, it["stderr"]
    assert "--resume" in it["stderr"] and "\n" not in it["stderr"].strip()
    finished = len(it["kept"])
    # every row finished before the signal is kept; the signal came with variants left to run
    assert it["seen"] <= set(it["kept"]) and 1 <= finished < N
    assert len(it["table"]) == finished and (it["table"]["status"] == "ok").all()
    assert it["family"] and not it["left"]  # no zygote or simulation process left behind
    urban = local_batches["urban-vru"]
    assert urban.ran == N - finished
    rows = local_batches["urban_dir"] / "rows"
    for name, content in it["kept"].items():
        assert (rows / name).read_bytes() == content  # not run again
    assert len(list(rows.glob("v*.json"))) == N


def test_a_crashing_variant_is_an_error_row_and_the_rest_finish(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(CRASH_ENV, "1")
    out = tmp_path / "crash"
    rc = cli.main(
        [
            "batch",
            "wet-evasion",
            "--variants",
            "3",
            "--duration",
            "1.5",
            "--jobs",
            "2",
            "--out",
            str(out),
        ]
    )
    assert rc == 1
    captured = capsys.readouterr()
    assert "finished 3, failed 1, remaining 0" in captured.err  # the progress bar's last state
    assert "1 failed runs" in captured.out
    t = read_table(out / "results.parquet")
    assert list(t["status"]) == ["ok", "error", "ok"]
    assert t.loc[1, "error"] == "worker process crashed: killed by SIGSEGV"
    assert t.loc[[0, 2], "sim_time"].tolist() == [1.5, 1.5]
    suite = ET.parse(out / "junit.xml").getroot().find("testsuite")
    assert suite.get("errors") == "1" and suite.get("tests") == "3"


def test_a_worse_planner_setting_trips_the_regression_check(tmp_path, capsys):
    base, worse = tmp_path / "base", tmp_path / "worse"
    # lane-follow (not the scenario's MPCC): its IDM settings are the knob made worse here
    common = [
        "--variants",
        "2",
        "--seed",
        "0",
        "--duration",
        "20",
        "--jobs",
        "2",
        "--quiet",
        "--planner",
        "lane-follow",
    ]
    assert cli.main(["batch", "wet-evasion", *common, "--out", str(base)]) == 0
    table = read_table(base / "results.parquet")
    assert (table["status"] == "ok").all()
    params = [
        "vru_delay",
        "vru_speed_factor",
        "friction",
        "v2x_latency",
        "sensor_noise",
        "sumo_seed",
    ]
    assert failures(compare(table, Thresholds(DEFAULT_RULES, table, "self"), params)).empty
    capsys.readouterr()
    # an IDM keeping 0.3 s and 0.5 m (not 1.2 s and 2 m) and braking later (b = 5, not 2.5 m/s^2)
    rc = cli.main(
        [
            "batch",
            "wet-evasion",
            *common,
            "--out",
            str(worse),
            "--planner-option",
            "idm_time_gap=0.3",
            "--planner-option",
            "min_gap=0.5",
            "--planner-option",
            "idm_decel=5",
            "--baseline",
            str(base / "results.parquet"),
        ]
    )
    assert rc == 1
    err = capsys.readouterr().err
    assert "regression" in err and "min_dist_vru" in err
    checks = pd.read_csv(worse / "regression.csv")
    bad = checks[checks["passed"].astype(str) == "False"]
    assert set(bad["metric"]) >= {"min_dist_vru"} and set(bad["variant"]) == {0, 1}
    drop = bad[bad["metric"] == "min_dist_vru"]
    assert ((drop["baseline"] - drop["value"]) > DEFAULT_RULES["min_dist_vru"]["max_drop"]).all()
    suite = ET.parse(worse / "junit.xml").getroot().find("testsuite")
    assert suite.get("failures") == "2"
    report = (worse / "report.md").read_text()
    assert "min_dist_vru" in report and "Regressions" in report
    spec = json.loads((worse / "batch.json").read_text())["definition"]
    assert spec["planner_options"] == {"idm_decel": 5.0, "idm_time_gap": 0.3, "min_gap": 0.5}


def test_zygote_and_fresh_interpreter_give_the_same_row_and_limits_hold():
    import threading

    from cosim.batch.task import VariantTask, run_isolated

    task = VariantTask("urban-vru", 4, {"friction": 0.85, "sumo_seed": 11}, duration=1.0)
    fork, fresh = run_isolated(task), run_isolated(task, start="exec")
    assert fork["status"] == fresh["status"] == "ok"
    assert fork["metrics"] == fresh["metrics"] and fork["metrics"]["sim_time"] == 1.0
    long = VariantTask("urban-vru", 4, {}, duration=60.0, timeout=0.5)
    row = run_isolated(long)
    assert row["status"] == "error" and row["error"] == "timed out after 0.5 s wall clock"
    stop = threading.Event()
    threading.Timer(0.3, stop.set).start()
    assert run_isolated(VariantTask("urban-vru", 4, {}, duration=60.0), stop) is None


@pytest.mark.zenoh
def test_planner_processes_give_the_in_process_table_and_keep_runs(tmp_path):
    common = dict(seed=2, duration=1.5)
    inproc = run_batch(BatchConfig("wet-evasion", 1, tmp_path / "in", **common), LocalPool(1))
    procs = run_batch(
        BatchConfig(
            "wet-evasion", 1, tmp_path / "proc", planners="process", keep_runs=True, **common
        ),
        LocalPool(1),
    )
    assert (procs.table["status"] == "ok").all(), procs.table["error"].tolist()
    # exact; the whole runs, encounters included, in tests/test_determinism.py
    pd.testing.assert_frame_equal(inproc.table, procs.table, check_exact=True)
    run_dirs = list((tmp_path / "proc" / "runs" / "v00000").iterdir())
    assert len(run_dirs) == 1 and (run_dirs[0] / "metrics.json").is_file()
    settings = json.loads((run_dirs[0] / "settings.json").read_text())
    assert settings["planners"] == "process" and settings["scenario"]["info"]["seed"] != 42
