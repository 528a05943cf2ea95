"""`cosim search --dask-scheduler` on a real dask.distributed LocalCluster on loopback (two worker
processes): the same trials and objectives as the local pool with as many trials at a time."""

from __future__ import annotations

import pandas as pd
import pytest

from cosim import cli

pytestmark = [pytest.mark.slow, pytest.mark.sumo]

ARGS = ["search", "roadworks", "--objective", "min_dist", "--budget", "2", "--duration", "3",
        "--seed", "5", "--top", "1"]  # fmt: skip


def test_search_on_a_dask_cluster_matches_the_local_pool(tmp_path, capsys):
    from distributed import LocalCluster

    local, dask = tmp_path / "local", tmp_path / "dask"
    assert cli.main([*ARGS, "--jobs", "2", "--out", str(local)]) == 0
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0"
    ) as cluster:
        code = cli.main(
            [
                *ARGS,
                "--dask-scheduler",
                cluster.scheduler_address,
                "--dask-parallel",
                "2",
                "--out",
                str(dask),
            ]  # fmt: skip
        )
    assert code == 0
    out = capsys.readouterr().out
    assert "search: smallest min_dist" in out and "random: smallest min_dist" in out
    for name in ("search.csv", "random.csv"):
        a, b = pd.read_csv(local / name), pd.read_csv(dask / name)
        assert len(a) == 2 and (a["status"] == "ok").all(), a.to_dict("records")
        pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert (dask / "report.md").is_file() and (dask / "search.png").is_file()
    assert len(list((dask / "worst").iterdir())) == 1


def test_both_jobs_and_a_scheduler_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "o"
    code = cli.main([*ARGS, "--jobs", "2", "--dask-scheduler", "tcp://127.0.0.1:1",
                     "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert code != 0 and err.count("\n") == 1 and "not both" in err
    assert not out.exists()
