"""The `cosim` CLI: a run directory end to end, and bad input as one-line errors with exit 2."""

import json
import subprocess
import sys

import pandas as pd
import pytest

from cosim.cli import main


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_scenarios_lists_every_scenario_with_a_description(capsys):
    code, out, _ = run_cli(capsys, "scenarios")
    assert code == 0
    lines = out.strip().splitlines()
    assert [l.split()[0] for l in lines] == [
        "roadworks",
        "roundabout-platoon",
        "urban-vru",
        "wet-evasion",
    ]
    assert all(len(l.split(None, 1)[1]) > 10 for l in lines)


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.zenoh
def test_run_writes_a_complete_run_directory(tmp_path, capsys):
    code, out, err = run_cli(
        capsys, "run", "wet-evasion", "--duration", "8", "--out", str(tmp_path), "--quiet"
    )
    assert code == 0, err
    (run_dir,) = [p for p in tmp_path.iterdir()]
    assert run_dir.name.startswith("wet-evasion-")
    for f in (
        "log.parquet",
        "traffic.parquet",
        "metrics.json",
        "events.json",
        "settings.json",
        "plot.png",
    ):
        assert (run_dir / f).is_file(), f
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for key in (
        "a_lat_max",
        "a_lat_avg",
        "jerk_max",
        "e_lat_avg",
        "e_lat_max",
        "e_ang_avg",
        "e_ang_max",
        "min_dist",
        "min_dist_vru",
        "collisions",
        "time_to_goal",
    ):
        assert key in metrics["egos"]["EGO"]
    settings = json.loads((run_dir / "settings.json").read_text())
    assert settings["scenario"]["info"]["duration"] == 8.0
    log = pd.read_parquet(run_dir / "log.parquet")
    assert log["t"].max() == pytest.approx(8.0 - 0.05)
    assert "a_lat_max" in out and str(run_dir) in out
    assert (run_dir / "plot.png").read_bytes()[:4] == b"\x89PNG"


def one_line_error(code, err):
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cosim: error: ")
    return lines[0]


def test_unknown_scenario(tmp_path, capsys):
    line = one_line_error(*run_cli(capsys, "run", "nope", "--out", str(tmp_path))[::2])
    assert "unknown scenario 'nope'" in line and "roundabout-platoon" in line
    assert not any(tmp_path.iterdir())


HEAVY = ("pandas", "scipy.interpolate", "asn1tools", "libsumo", "matplotlib", "optuna", "dask")


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "no-such-scenario"],
        ["run", "roundabout-platoon", "--out", "/proc/no-such-dir"],
        ["--help"],
    ],
)
def test_bad_input_fails_before_the_heavy_imports(tmp_path, argv):
    # a typo is answered at once: the scenario name and the output folder are checked before
    # the plug-ins' planners, solvers, SUMO and the codecs are imported (about 2 s of a bad call)
    probe = (
        "import sys\n"
        "from cosim.cli import main\n"
        "try:\n"
        f"    code = main({argv!r})\n"
        "except SystemExit as exc:\n"
        "    code = exc.code\n"
        f"print('LOADED', [m for m in {HEAVY!r} if m in sys.modules], code)\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, cwd=tmp_path, timeout=60
    )
    line = [l for l in res.stdout.splitlines() if l.startswith("LOADED")][0]
    assert line.startswith("LOADED [] "), (line, res.stderr[-500:])
    assert line.split()[-1] == ("0" if argv == ["--help"] else "2"), (line, res.stderr[-500:])
    if argv != ["--help"]:
        assert len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_a_reader_that_left_is_no_traceback(tmp_path):
    """`cosim scenarios | head -0`: the pipe's reader is gone before the output is written;
    the CLI exits with 128 + SIGPIPE and nothing on stderr (no BrokenPipeError traceback)."""
    import os

    read, write = os.pipe()
    os.close(read)
    try:
        res = subprocess.run(
            [sys.executable, "-m", "cosim.cli", "scenarios"],
            stdout=write, stderr=subprocess.PIPE, text=True, cwd=tmp_path, timeout=60,
        )  # fmt: skip
    finally:
        os.close(write)
    assert res.returncode == 141, res.stderr
    assert res.stderr == ""


def test_malformed_scenario_file(tmp_path, capsys):
    folder = tmp_path / "bad"
    folder.mkdir()
    (folder / "scenario.toml").write_text(
        "[scenario]\ndescription = 'x'\nnet = 'a.net.xml'\nbogus = 1\n"
    )
    line = one_line_error(*run_cli(capsys, "run", str(folder), "--out", str(tmp_path / "out"))[::2])
    assert "bogus" in line and "scenario.toml" in line and "allowed keys" in line
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.slow
@pytest.mark.zenoh
def test_missing_and_unparsable_net(tmp_path, capsys):
    line = one_line_error(
        *run_cli(
            capsys,
            "run",
            "--net",
            str(tmp_path / "none.net.xml"),
            "--route",
            "a",
            "--out",
            str(tmp_path),
        )[::2]
    )
    assert "does not exist" in line
    garbage = tmp_path / "garbage.net.xml"
    garbage.write_text("this is not xml <")
    line = one_line_error(
        *run_cli(
            capsys, "run", "--net", str(garbage), "--route", "a", "--out", str(tmp_path / "o")
        )[::2]
    )
    assert "garbage.net.xml" in line


@pytest.mark.slow
@pytest.mark.zenoh
def test_unconnected_route(tmp_path, capsys):
    from cosim.scenario import load_scenario

    net = load_scenario("roundabout-platoon").net_file
    line = one_line_error(
        *run_cli(capsys, "run", "--net", str(net), "--route", "W_in,N_in", "--out", str(tmp_path))[
            ::2
        ]
    )
    assert "W_in" in line and "N_in" in line
    assert not any(tmp_path.iterdir())


@pytest.mark.slow
@pytest.mark.zenoh
def test_gui_without_display_says_so(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    line = one_line_error(
        *run_cli(capsys, "run", "wet-evasion", "--gui", "--out", str(tmp_path))[::2]
    )
    assert "display" in line.lower()
    assert not any(p for p in tmp_path.iterdir() if not p.name.startswith("."))
    assert not any(tmp_path.iterdir())


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.zenoh
def test_custom_net_with_its_own_traffic(tmp_path, capsys):
    from cosim.scenario import load_scenario

    scen = load_scenario("roundabout-platoon")
    code, out, err = run_cli(
        capsys,
        "run",
        "--net",
        str(scen.net_file),
        "--route",
        "W_in,ring_WS,ring_SE,E_out",
        "--traffic",
        str(scen.route_files[0]),
        "--duration",
        "10",
        "--out",
        str(tmp_path),
        "--quiet",
    )
    assert code == 0, err
    (run_dir,) = list(tmp_path.iterdir())
    traffic = pd.read_parquet(run_dir / "traffic.parquet")
    assert (traffic["id"] != "EGO").any()


@pytest.mark.slow
@pytest.mark.sumo
def test_v2x_overrides_reach_the_run(tmp_path, capsys):
    code, out, err = run_cli(
        capsys,
        "run",
        "roundabout-platoon",
        "--duration",
        "20",
        "--in-process",
        "--v2x-loss",
        "0.5",
        "--v2x-latency-ms",
        "50",
        "--out",
        str(tmp_path),
        "--quiet",
    )
    assert code == 0, err
    (run_dir,) = list(tmp_path.iterdir())
    settings = json.loads((run_dir / "settings.json").read_text())
    assert settings["scenario"]["v2x"]["loss"] == 0.5
    assert settings["scenario"]["v2x"]["latency"] == pytest.approx(0.05)
    assert settings["planners"] == "in-process"
    v2x = json.loads((run_dir / "metrics.json").read_text())["run"]["v2x"]
    assert v2x["loss_measured"] == pytest.approx(0.5, abs=0.08)


def test_bad_v2x_loss_is_a_one_line_error(tmp_path, capsys):
    line = one_line_error(
        *run_cli(capsys, "run", "roundabout-platoon", "--v2x-loss", "1.5", "--out", str(tmp_path))[
            ::2
        ]
    )
    assert "--v2x-loss" in line
