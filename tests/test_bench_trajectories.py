"""The EXP2 trajectory benchmark: a short run of every generator against its golden table, and
the CLI's outputs.

The golden table holds every generator of `planners.trajgen.GENERATORS` (25 s of the benchmark
scenario). Each column is compared with its own tolerances, set from its scale (`tolerances`):
rtol = RTOL, atol = RTOL x the column's smallest non-zero magnitude over the generators, so no
value in any column may drift by more than about 2 x RTOL of itself; counts and flags exactly;
the wall-clock columns not at all. Regenerate it on purpose (say which numbers moved and why in
the commit) with:

    python tests/test_bench_trajectories.py

which runs `cosim bench trajectories --duration 25 --generators <all> --write-golden
tests/golden/trajectory_bench_short.csv` and prints the tolerances.
"""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cosim.cli import main
from cosim.features.platoon.bench_trajectories import (
    EXTRA_COLUMNS,
    TABLE_COLUMNS,
    TIMING_COLUMNS,
    run_benchmark,
)
from planners.trajgen import GENERATORS

GOLDEN = Path(__file__).parent / "golden" / "trajectory_bench_short.csv"
NAMES = list(GENERATORS)
DURATION = 25.0
RTOL = 1e-6
"""Relative tolerance of every float column. The benchmark is deterministic (seeded, in
process, iteration-capped solvers), so on this machine the table repeats bit for bit; 1e-6 leaves
room for another libm / BLAS rounding the last bits differently, and no more."""
EXACT = ("collisions", "invalid_trajectories", "below_discomfort")


def float_columns() -> list[str]:
    return [c for c in TABLE_COLUMNS + EXTRA_COLUMNS if c not in TIMING_COLUMNS + EXACT]


def tolerances(golden: pd.DataFrame) -> dict[str, tuple[float, float]]:
    """column -> (rtol, atol): atol from the column's scale, its smallest non-zero |value|."""
    out = {}
    for c in float_columns():
        v = np.abs(golden[c].to_numpy(dtype=float))
        nz = v[(v > 0) & np.isfinite(v)]
        scale = float(nz.min()) if nz.size else 1.0
        out[c] = (RTOL, RTOL * scale)
    return out


def differences(table: pd.DataFrame, golden: pd.DataFrame) -> list[str]:
    """Every cell beyond its column's tolerance (counts and flags: any difference)."""
    problems = []
    tol = tolerances(golden)
    for name in golden.index:
        if name not in table.index:
            problems.append(f"{name}: missing")
            continue
        for c, (rtol, atol) in tol.items():
            a, b = float(table.loc[name, c]), float(golden.loc[name, c])
            if not (math.isnan(a) and math.isnan(b)) and not np.isclose(a, b, rtol, atol):
                problems.append(
                    f"{name}.{c}: {a:.9g} != golden {b:.9g} (rtol {rtol}, atol {atol:.3g})"
                )
        for c in EXACT:
            if bool(table.loc[name, c] != golden.loc[name, c]):
                problems.append(f"{name}.{c}: {table.loc[name, c]} != golden {golden.loc[name, c]}")
    return problems


@pytest.fixture(scope="module")
def short():
    return run_benchmark(NAMES, duration=DURATION)


@pytest.mark.slow
@pytest.mark.sumo
def test_short_benchmark_matches_the_golden_table(short):
    table, _ = short
    golden = pd.read_csv(GOLDEN, index_col=0)
    assert list(golden.index) == NAMES  # every generator covered
    assert differences(table, golden) == []


def test_every_column_tolerance_is_set_from_its_scale():
    """The drifts the old uniform rtol = atol = 1e-3 let through are caught now: ek_norm_avg of
    raw by 49 %, bezier-eq-v's e_lat_avg by 26 %; a last-bit difference is not."""
    golden = pd.read_csv(GOLDEN, index_col=0)
    assert set(golden.index) == set(NAMES)
    for name, col, factor in (("raw", "ek_norm_avg", 1.49), ("bezier-eq-v", "e_lat_avg", 1.26)):
        drift = golden.copy()
        drift.loc[name, col] *= factor
        assert differences(drift, golden) == [differences(drift, golden)[0]]
        assert differences(drift, golden)[0].startswith(f"{name}.{col}")
    for c, (rtol, atol) in tolerances(golden).items():
        small = np.abs(golden[c].to_numpy(float))
        small = small[small > 0]
        assert rtol <= 1e-6 and (not small.size or atol <= 1e-6 * small.min() * (1 + 1e-12)), c
    ulp = golden.copy()
    ulp.loc["raw", "a_lat_max"] = np.nextafter(ulp.loc["raw", "a_lat_max"], np.inf)
    assert differences(ulp, golden) == []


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


def regenerate() -> None:
    """Write the golden table of every generator (the command in this module's docstring)."""
    import tempfile

    with tempfile.TemporaryDirectory() as out:
        cmd = [
            sys.executable,
            "-m",
            "cosim.cli",
            "bench",
            "trajectories",
            "--duration",
            f"{DURATION:g}",
            "--generators",
            ",".join(NAMES),
            "--write-golden",
            str(GOLDEN),
            "--out",
            out,
            "--quiet",
        ]
        subprocess.run(cmd, check=True)
    for c, (rtol, atol) in tolerances(pd.read_csv(GOLDEN, index_col=0)).items():
        print(f"{c:22s} rtol {rtol:g}  atol {atol:.3g}")


if __name__ == "__main__":
    regenerate()
