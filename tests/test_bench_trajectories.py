"""The EXP2 trajectory benchmark: a short run against its golden table, and the CLI's outputs.

Regenerate the golden table on purpose with:

    cosim bench trajectories --duration 25 --generators raw,bezier-eq-v,mpc-q1-r10 \\
        --write-golden tests/golden/trajectory_bench_short.csv --out /tmp/bench
"""

from pathlib import Path

import pandas as pd
import pytest

from cosim.cli import main
from cosim.features.platoon.bench_trajectories import (
    TABLE_COLUMNS,
    compare_to_golden,
    run_benchmark,
)

GOLDEN = Path(__file__).parent / "golden" / "trajectory_bench_short.csv"
NAMES = ["raw", "bezier-eq-v", "mpc-q1-r10"]


@pytest.fixture(scope="module")
def short():
    return run_benchmark(NAMES, duration=25.0)


@pytest.mark.slow
@pytest.mark.sumo
def test_short_benchmark_matches_the_golden_table(short):
    table, _ = short
    golden = pd.read_csv(GOLDEN, index_col=0)
    assert list(golden.index) == NAMES
    assert compare_to_golden(table, golden) == []


@pytest.mark.slow
@pytest.mark.sumo
def test_every_generator_drives_cleanly(short):
    table, runs = short
    assert (table["invalid_trajectories"] == 0).all()
    assert (table["collisions"] == 0).all()
    for _name, (_res, trajs) in runs.items():
        assert len(trajs) > 200  # a trajectory every 0.1 s
        assert all(abs(tr.speed[0] - 8.3) < 1e-9 for tr in trajs)


@pytest.mark.slow
@pytest.mark.sumo
def test_the_cli_writes_the_table_and_plots(tmp_path, capsys):
    code = main(
        [
            "bench",
            "trajectories",
            "--duration",
            "6",
            "--generators",
            "raw,bezier-eq-va",
            "--out",
            str(tmp_path),
            "--quiet",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    (d,) = list(tmp_path.iterdir())
    for f in ("table.csv", "table.md", "a_lat.png", "trajectories.png"):
        assert (d / f).is_file()
    table = pd.read_csv(d / "table.csv", index_col=0)
    assert list(table.index) == ["raw", "bezier-eq-va"]
    assert set(TABLE_COLUMNS) <= set(table.columns)
    assert "a_lat < 3.1" in out


def test_unknown_generator_is_a_one_line_error(tmp_path, capsys):
    code = main(["bench", "trajectories", "--generators", "nope", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "unknown generator 'nope'" in err and "bezier-opt" in err
    assert not any(tmp_path.iterdir())


@pytest.mark.slow
@pytest.mark.sumo
def test_smoothing_splines_stay_in_the_lane_on_breadcrumbs():
    """Re-planned every 0.1 s on the leader's breadcrumbs, a spline that starts along the road
    keeps the follower in its lane (without the start tangent it oscillated off the road)."""
    table, _ = run_benchmark(["spline-3-s0.05"], duration=30.0)
    assert table.loc["spline-3-s0.05", "e_lat_max_cent"] < 1.0
