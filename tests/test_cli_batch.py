"""`cosim batch` bad input: one clear line on stderr and exit status 2, before anything runs."""

import shutil
import socket

import pytest

from cosim import cli
from sumo_nets import scenario_dir


def run(argv, capsys):
    rc = cli.main(["batch", *argv])
    err = capsys.readouterr().err.strip()
    return rc, err


def _bad_scenario(tmp_path, old: str, new: str):
    folder = tmp_path / "wet"
    shutil.copytree(scenario_dir("wet-evasion"), folder)
    toml = folder / "scenario.toml"
    text = toml.read_text()
    assert old in text
    toml.write_text(text.replace(old, new))
    return folder


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    "make_argv, match",
    [
        (lambda t: ["no-such-scenario", "--variants", "2"], "unknown scenario 'no-such-scenario'"),
        (
            lambda t: [str(_bad_scenario(t, "vru_delay =", "vru_dealy =")), "--variants", "2"],
            "'vru_dealy' is not a variant key",
        ),
        (
            lambda t: [
                str(
                    _bad_scenario(
                        t,
                        "friction = { uniform = [0.3, 0.7] }",
                        "friction = { uniform = [0.7, 0.3] }",
                    )
                ),
                "--variants",
                "2",
            ],
            "impossible range",
        ),
        (
            lambda t: [
                str(
                    _bad_scenario(
                        t,
                        "vru_delay = { uniform = [-1.0, 1.0] }",
                        "bollard_dx = { uniform = [-1.0, 1.0] }",
                    )
                ),
                "--variants",
                "2",
            ],
            "has no bollards",
        ),
        (lambda t: ["wet-evasion", "--variants", "0"], "--variants must be >= 1"),
        (lambda t: ["wet-evasion", "--variants", "2", "--seed", "-1"], "--seed must be in"),
        (
            lambda t: ["wet-evasion", "--variants", "2", "--planner", "warp-drive"],
            "unknown planner 'warp-drive'",
        ),
        (
            lambda t: ["wet-evasion", "--variants", "2", "--planner-option", "warp=9"],
            "planner option 'warp' is taken by none",
        ),
        (
            lambda t: ["wet-evasion", "--variants", "2", "--planner-option", "min_gap"],
            "--planner-option takes KEY=VALUE",
        ),
        (
            lambda t: ["wet-evasion", "--variants", "2", "--planner-option", "steps=2.5"],
            "planner 'mpcc': option 'steps' must be an integer",
        ),
        (
            lambda t: ["urban-vru", "--variants", "2", "--space", "nope"],
            "has no variant space 'nope'; its spaces: variants, zebra",
        ),
        (
            lambda t: ["urban-vru", "--variants", "2", "--baseline", "x.csv", "--no-thresholds"],
            "either --baseline or --no-thresholds",
        ),
        (
            lambda t: [
                "wet-evasion",
                "--variants",
                "2",
                "--jobs",
                "2",
                "--dask-scheduler",
                "tcp://x:1",
            ],
            "either --jobs or --dask-scheduler",
        ),
        (lambda t: ["wet-evasion", "--variants", "2", "--jobs", "0"], "--jobs must be >= 1"),
        (
            lambda t: ["wet-evasion", "--variants", "2", "--retry-failed"],
            "--retry-failed goes with --resume",
        ),
        (
            lambda t: ["wet-evasion", "--variants", "2", "--baseline", str(t / "none.parquet")],
            "does not exist",
        ),
        # these two import Dask's distributed, and the second waits out its 1 s timeout
        pytest.param(
            lambda t: ["wet-evasion", "--variants", "2", "--dask-scheduler", "localhost"],
            "tcp://HOST:PORT",
            marks=pytest.mark.slow,
        ),
        pytest.param(
            lambda t: [
                "wet-evasion",
                "--variants",
                "2",
                "--dask-timeout",
                "1",
                "--dask-scheduler",
                f"tcp://127.0.0.1:{_free_port()}",
            ],
            "cannot reach the Dask scheduler at tcp://127.0.0.1:",
            marks=pytest.mark.slow,
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(make_argv, match, tmp_path, capsys):
    rc, err = run([*make_argv(tmp_path), "--out", str(tmp_path / "out"), "--quiet"], capsys)
    assert rc == cli.EXIT_ERROR, err
    assert err.startswith("cosim: error: ") and match in err and "\n" not in err
    assert not (tmp_path / "out" / "rows").exists()  # nothing ran, nothing half-written


def test_baseline_naming_an_unknown_metric(tmp_path, capsys):
    limits = tmp_path / "limits.toml"
    limits.write_text("[metrics.lateral_g]\nmax = 0.3\n")
    rc, err = run(
        [
            "wet-evasion",
            "--variants",
            "2",
            "--baseline",
            str(limits),
            "--out",
            str(tmp_path / "out"),
        ],
        capsys,
    )
    assert rc == cli.EXIT_ERROR
    assert "unknown metric 'lateral_g'" in err and "a_lat_max" in err and "\n" not in err


def test_an_existing_batch_directory_needs_resume(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "batch.json").write_text('{"format": 1, "definition": {"seed": 1}}')
    rc, err = run(["wet-evasion", "--variants", "2", "--out", str(out)], capsys)
    assert rc == cli.EXIT_ERROR and "already holds a batch; pass --resume" in err
    rc, err = run(["wet-evasion", "--variants", "2", "--out", str(out), "--resume"], capsys)
    assert rc == cli.EXIT_ERROR and "cannot resume" in err and "another" in err


def test_help_lists_the_options(capsys):
    with pytest.raises(SystemExit):
        cli.main(["batch", "--help"])
    out = capsys.readouterr().out
    for flag in (
        "--variants",
        "--seed",
        "--planner",
        "--jobs",
        "--dask-scheduler",
        "--baseline",
        "--out",
        "--resume",
        "--report",
    ):
        assert flag in out


def test_dry_run_prints_the_variants_and_runs_nothing(tmp_path, capsys):
    import io

    import pandas as pd

    from cosim.scenario import load_scenario

    out = tmp_path / "out"
    rc = cli.main(
        [
            "batch",
            "roundabout-platoon",
            "--variants",
            "5",
            "--seed",
            "9",
            "--dry-run",
            "--out",
            str(out),
        ]
    )
    captured = capsys.readouterr()
    assert rc == 0 and not out.exists()
    df = pd.read_csv(io.StringIO(captured.out))
    space = load_scenario("roundabout-platoon").variants
    assert list(df.columns) == ["variant", *space.keys]
    for i in range(5):
        assert df.iloc[i].drop("variant").to_dict() == pytest.approx(space.draw(9, i))


def test_a_baseline_of_another_seed_is_refused_before_running(tmp_path, capsys):
    from cosim.batch.table import build_table, write_table
    from cosim.scenario import load_scenario

    space = load_scenario("wet-evasion").variants
    rows = [
        {"variant": i, "scenario": "wet-evasion", "status": "ok", "error": "", **space.draw(1, i)}
        for i in range(2)
    ]
    write_table(build_table(rows, space), tmp_path)
    out = tmp_path / "out"
    rc, err = run(
        [
            "wet-evasion",
            "--variants",
            "2",
            "--seed",
            "2",
            "--out",
            str(out),
            "--baseline",
            str(tmp_path / "results.parquet"),
        ],
        capsys,
    )
    assert rc == cli.EXIT_ERROR and "another --seed" in err and not out.exists()
