"""Determinism, exactly: the same scenario, seed and settings give bit-identical logs (every
column but the wall-clock ones, `cosim.recorder.NONDETERMINISTIC_COLUMNS`) whichever way the
run is executed: in process, with planner processes over Zenoh, in a batch on 1 job, on 2 jobs,
on a Dask LocalCluster (loopback), and in a batch with planner processes.

Each of the four scenarios runs for its golden duration (`tests/golden_runs.py`), long enough to
include its encounter (the platoon split, the zebra, the bollards, the pedestrian stepping out),
with its shipped planners (platoon, ca-mpc, roadworks-mpc, mpcc): comparisons are exact
(`check_exact=True`, NaN equal to NaN), no tolerance. The runs are compared with each other,
never with fixed values, and each run is made once and reused by every comparison. The batch
comparisons are in `test_determinism_batch.py` (their own file, so that pytest-xdist runs them
beside these).

The planners' solvers run with iteration caps, not time limits, and single-threaded, so nothing
in a trajectory depends on the wall clock; the one thing that does, whether an answer arrives
before the link's deadline, is kept out by a lockstep deadline (`LOCKSTEP`) no healthy planner
reaches (a miss would be an event, and the comparison would show it).
"""

from __future__ import annotations

import os
import time

import numpy as np
import pandas as pd
import pytest
from golden_runs import DURATIONS

from cosim.recorder import NONDETERMINISTIC_COLUMNS
from cosim.runner import run_scenario
from cosim.scenario import load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.sumo, pytest.mark.zenoh]

SCENARIOS = list(DURATIONS)
LOCKSTEP = 120.0
"""Wall-clock wait for each trajectory [s]: lockstep mode waits for the answer; this bound only
turns a hung planner into a failure instead of a hang."""
VARIANTS, SEED = 2, 11
"""Batch variants per scenario (2: the 2-job pool runs them at the same time) and batch seed."""
WALL: dict[str, float] = {}
"""Wall time of every run made here [s] (printed at the end of the module: `-s`)."""


def strip(log: pd.DataFrame) -> pd.DataFrame:
    return log.drop(columns=list(NONDETERMINISTIC_COLUMNS)).reset_index(drop=True)


def same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    assert list(a.columns) == list(b.columns)
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    for c in a.columns:  # and bit for bit: the float columns' bytes too
        if a[c].dtype.kind == "f":
            assert np.array_equal(a[c].to_numpy(), b[c].to_numpy(), equal_nan=True), c


STARTUP = "900"
"""The planner processes' start-up timeout here [s] (`COSIM_PLANNER_STARTUP_TIMEOUT`; shipped 60 s):
on the shared 2-core machine under load a CasADi planner took over 60 s to build. Only a
hang guard: the comparison does not depend on it."""


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    from cosim.remote_planners import STARTUP_TIMEOUT_ENV

    old = os.environ.get(STARTUP_TIMEOUT_ENV)
    os.environ[STARTUP_TIMEOUT_ENV] = STARTUP  # before any zygote starts: children inherit it
    got: dict = {}
    yield got
    ex = got.pop("_dask", None)
    if ex is not None:
        ex[1].close()
        ex[0].close()
    from cosim.batch.zygote import ZygotePool

    ZygotePool.process_default().close()
    if old is None:
        os.environ.pop(STARTUP_TIMEOUT_ENV)
    else:
        os.environ[STARTUP_TIMEOUT_ENV] = old
    print(
        "\nwall time of the determinism runs: "
        + ", ".join(f"{k} {v:.0f} s" for k, v in WALL.items())
    )
    print(f"total {sum(WALL.values()):.0f} s")


def single(cache, tmp_path_factory, name: str, planners: str):
    """(log without wall-clock columns, metrics) of one run of `name` at its golden duration."""
    key = (name, planners)
    if key not in cache:
        scen = load_scenario(name).with_overrides(duration=DURATIONS[name])
        out = tmp_path_factory.mktemp(f"{name}-{planners}")
        t0 = time.perf_counter()
        _, res, metrics = run_scenario(scen, out, planners=planners, deadline=LOCKSTEP)
        WALL[f"{name} {planners}"] = time.perf_counter() - t0
        cache[key] = (strip(res.log), metrics)
    return cache[key]


def _executor(cache, kind: str):
    from cosim.batch.execute import DaskCluster, LocalPool

    if kind == "dask":
        if "_dask" not in cache:
            from distributed import LocalCluster

            cluster = LocalCluster(
                n_workers=2,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=":0",
            )
            cache["_dask"] = (cluster, DaskCluster(cluster.scheduler_address))
        return cache["_dask"][1]
    return LocalPool(1 if kind == "1 job" else 2)


def batch(cache, tmp_path_factory, name: str, kind: str) -> dict[int, pd.DataFrame]:
    """variant -> log (without wall-clock columns) of the batch of `name` run as `kind`:
    "1 job", "2 jobs", "dask" (in-process planners) or "2 jobs, planner processes"."""
    from cosim.batch.run import BatchConfig, run_batch

    key = (name, "batch", kind)
    if key not in cache:
        out = tmp_path_factory.mktemp(f"{name}-batch")
        planners = "process" if "processes" in kind else "in-process"
        cfg = BatchConfig(
            name,
            VARIANTS,
            out,
            seed=SEED,
            duration=DURATIONS[name],
            keep_runs=True,
            planners=planners,
        )
        t0 = time.perf_counter()
        result = run_batch(cfg, _executor(cache, kind.split(",")[0]))
        WALL[f"{name} batch {kind}"] = time.perf_counter() - t0
        assert (result.table["status"] == "ok").all(), result.table["error"].tolist()
        logs = {}
        for v in range(VARIANTS):
            (path,) = (out / "runs" / f"v{v:05d}").glob("*/log.parquet")
            logs[v] = strip(pd.read_parquet(path))
        cache[key] = (logs, result.table)
    return cache[key]


ENCOUNTER = {
    "roundabout-platoon": lambda m: m["run"]["platoon"]["split"] is True,
    "urban-vru": lambda m: bool(m["egos"]["EGO"]["vru_closest"]),
    "roadworks": lambda m: m["run"]["roadworks"]["EGO"]["camera_updates"] > 0,
    "wet-evasion": lambda m: m["run"]["evasion"]["EGO"]["min_dist_vru"] is not None,
}
"""The run reached its encounter: the platoon split, the ego met the zebra's pedestrians, the
camera saw the bollards, the pedestrian stepped out in front of the ego."""


@pytest.mark.parametrize("name", SCENARIOS)
def test_planner_processes_give_the_in_process_log(cache, tmp_path_factory, name):
    local, m = single(cache, tmp_path_factory, name, "in-process")
    remote, m2 = single(cache, tmp_path_factory, name, "process")
    assert ENCOUNTER[name](m) and ENCOUNTER[name](m2)
    # a miss against a 120 s lockstep deadline is a lost request or answer (or a stalled
    # process), not a planner computing differently: said so, and nothing compared
    assert m2["run"]["missed_answers"] == 0, "an answer missed the lockstep deadline: not compared"
    same(local, remote)


def _wall_clock(column: str) -> bool:
    from golden_runs import WALL_CLOCK_KEYS

    return column.startswith(("solve_time", "solver_time", "wall")) or column in WALL_CLOCK_KEYS


def test_the_wall_clock_columns_are_named_in_one_place():
    from golden_runs import WALL_CLOCK_COLUMNS

    from cosim.recorder import LOG_COLUMNS

    assert tuple(WALL_CLOCK_COLUMNS) == tuple(NONDETERMINISTIC_COLUMNS)
    assert set(NONDETERMINISTIC_COLUMNS) <= {c for c, _ in LOG_COLUMNS}


def test_a_difference_in_the_last_bit_is_caught():
    a = pd.DataFrame({"x": [1.0, 2.0, np.nan]})
    b = a.copy()
    b.loc[1, "x"] = np.nextafter(2.0, 3.0)
    with pytest.raises(AssertionError):
        same(a, b)
    same(a, a.copy())
