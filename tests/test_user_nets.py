"""Any SUMO network a user brings: every network shipped inside the installed eclipse-sumo
wheel (found at run time) runs one ego on a seeded route between far-apart edges, the run
directory complete (plot included); a sharp junction turn stays drivable; generated traffic
lands in the run directory; a failing artefact never loses the run (exit 3).

`COSIM_NETS_DURATION=S` lengthens the shipped-net runs (default 4 s), `COSIM_NETS_TRAFFIC=S`
adds background traffic generated every S s (randomTrips + duarouter), and
`COSIM_NETS_REPORT=FILE` appends one JSON line per net (docs/networks.md's table)."""

import json
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cosim.cli import main
from cosim.routes import random_route, read_sumo_net, route_length
from cosim.runner import EXIT_ARTEFACT_FAILED, run_scenario
from cosim.scenario import custom_scenario, load_scenario

pytestmark = [pytest.mark.sumo]


def _sumo_home() -> Path:
    import sumo

    return Path(sumo.SUMO_HOME)


def shipped_nets() -> list[Path]:
    """Every .net.xml(.gz) inside the wheel (data and tools), sorted."""
    home = _sumo_home()
    found = {p for pat in ("*.net.xml", "*.net.xml.gz") for p in home.rglob(pat)}
    return sorted(found)


def _label(p: Path) -> str:
    return str(p.relative_to(_sumo_home()))


NETS = shipped_nets()
DURATION = float(os.environ.get("COSIM_NETS_DURATION", "4"))
TRAFFIC = os.environ.get("COSIM_NETS_TRAFFIC")


def _far_route(net) -> tuple[str, ...]:
    """A seeded route at least 40 % of the net's diagonal long (200 m to 2000 m)."""
    xmin, ymin, xmax, ymax = net.getBoundary()
    length = min(max(0.4 * math.hypot(xmax - xmin, ymax - ymin), 200.0), 2000.0)
    return random_route(net, seed=1, length=length)


def test_the_wheel_ships_networks():
    assert len(NETS) >= 10, NETS


@pytest.mark.slow
@pytest.mark.parametrize("net_file", NETS, ids=_label)
def test_every_shipped_network_runs_or_is_refused(net_file, tmp_path, capsys):
    net = read_sumo_net(net_file)
    drivable = any(
        e.getFunction() == "" and any(ln.allows("passenger") for ln in e.getLanes())
        for e in net.getEdges()
    )
    if not drivable:  # no ego can drive: `nets check` says so, a run is refused
        assert main(["nets", "check", str(net_file)]) == 2
        assert "no edge that passenger cars may use" in capsys.readouterr().out
        return
    route = _far_route(net)
    traffic: tuple[Path, ...] = ()
    if TRAFFIC:
        from cosim.traffic import generate_traffic

        traffic, _ = generate_traffic(
            net_file,
            net,
            tmp_path / "gen",
            period=float(TRAFFIC),
            seed=1,
            end=DURATION,
            keep_clear=(route[0],),
        )
    scen = custom_scenario(
        net_file, route, traffic, duration=DURATION, seed=1, target_speed=8.3, net=net
    )
    run_dir, result, metrics = run_scenario(scen, tmp_path, planners="in-process")
    assert not [e for e in result.events if e.kind == "artefact-failed"], result.events
    for f in ("log.parquet", "metrics.json", "events.json", "settings.json", "plot.png"):
        assert (run_dir / f).is_file(), f
    log = pd.read_parquet(run_dir / "log.parquet")
    assert len(log) > 0 and np.isfinite(log[["x", "y", "speed"]].to_numpy()).all()
    ego = metrics["egos"]["EGO"]
    assert ego["distance"] > 1.0 and ego["collisions"] == 0
    report = os.environ.get("COSIM_NETS_REPORT")
    if report:
        row = {
            "net": _label(net_file),
            "route_m": round(route_length(net, route), 1),
            "duration_s": DURATION,
            "traffic_period_s": TRAFFIC,
            "reached_goal": ego["reached_goal"],
            "distance_m": ego["distance"],
            "e_lat_max": ego["e_lat_max"],
            "min_dist": ego["min_dist"],
            "a_lat_max": ego["a_lat_max"],
        }
        with open(report, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(row) + "\n")


def _sharp_turn_net(folder: Path, *extra: str) -> Path:
    """A right-angle right turn whose junction radius is 1 m: SUMO's internal lane there
    bends at R ~ 2.6 m, tighter than the car's turning circle (R 3.95 m). `extra`:
    netconvert options (e.g. --lefthand)."""
    from cosim.nets import netconvert_binary

    (folder / "n.nod.xml").write_text(
        '<nodes><node id="A" x="0" y="0"/><node id="B" x="120" y="0" radius="1.0"/>'
        '<node id="C" x="120" y="-120"/></nodes>'
    )
    (folder / "n.edg.xml").write_text(
        '<edges><edge id="in" from="A" to="B" numLanes="1" speed="13.89"/>'
        '<edge id="out" from="B" to="C" numLanes="1" speed="13.89"/>'
        '<edge id="-in" from="B" to="A" numLanes="1" speed="13.89"/>'
        '<edge id="-out" from="C" to="B" numLanes="1" speed="13.89"/></edges>'
    )
    out = folder / "sharp.net.xml"
    subprocess.run(
        [
            str(netconvert_binary()),
            "-n",
            str(folder / "n.nod.xml"),
            "-e",
            str(folder / "n.edg.xml"),
            "-o",
            str(out),
            "--no-turnarounds",
            *extra,
        ],
        check=True,
        capture_output=True,
    )
    return out


def test_a_sharp_junction_turn_gets_a_drivable_reference(tmp_path):
    from hdmap.network import RoadNetwork
    from hdmap.refpath import DEFAULT_MAX_CURVATURE

    net_file = _sharp_turn_net(tmp_path)
    road = RoadNetwork.from_file(net_file)
    s = np.linspace(0.0, 235.0, 4000)
    raw = road.reference_path(["in", "out"], max_curvature=None)
    capped = road.reference_path(["in", "out"])
    assert np.abs(raw.curvature(s)).max() > 1.2 * DEFAULT_MAX_CURVATURE  # the problem
    assert np.abs(capped.curvature(s)).max() < DEFAULT_MAX_CURVATURE  # drivable
    b_left, b_right = capped.bounds(s)
    assert min(b_left.min(), b_right.min()) > 0.15  # inside the lanes
    # away from the turn (more than 40 m) the path is where it was
    from shapely import LineString, points

    line = LineString(np.column_stack(capped.position(s)))
    far = np.r_[0:80, 160:230]
    assert line.distance(points(np.column_stack(raw.position(far)))).max() < 0.01


@pytest.mark.slow
def test_a_sharp_junction_turn_is_driven_within_0_5_m(tmp_path):
    from cosim.loop import CoSimulation
    from cosim.metrics import run_metrics

    net_file = _sharp_turn_net(tmp_path)
    scen = custom_scenario(net_file, ("in", "out"), duration=40.0, target_speed=8.3)
    res = CoSimulation(scen).run()
    ego = run_metrics(res)["egos"]["EGO"]
    assert ego["reached_goal"]
    assert ego["e_lat_max"] < 0.5
    assert res.log["steer"].abs().max() < 0.59  # never saturated (0.60 rad)


@pytest.mark.slow
def test_a_left_hand_net_is_checked_and_driven(tmp_path, capsys):
    net_file = _sharp_turn_net(tmp_path, "--lefthand")
    assert main(["nets", "check", str(net_file)]) == 0
    assert "left-hand traffic" in capsys.readouterr().out
    argv = ["run", "--net", str(net_file), "--route", "-out,-in", "--duration", "12"]
    assert main([*argv, "--in-process", "--quiet", "--out", str(tmp_path / "runs")]) == 0
    (run_dir,) = list((tmp_path / "runs").iterdir())
    log = pd.read_parquet(run_dir / "log.parquet")
    assert (run_dir / "plot.png").is_file() and log["speed"].max() > 5.0
    assert log["e_lat"].abs().max() < 0.5


def _body(path: Path) -> str:
    return re.sub(r"<!--.*?-->", "", path.read_text(), flags=re.S).strip()


@pytest.mark.slow
def test_generated_traffic_is_seeded_and_kept_in_the_run_directory(tmp_path, capsys):
    net = load_scenario("urban-vru").net_file  # sidewalks: pedestrians too
    runs = []
    for out in ("a", "b"):
        argv = ["run", "--net", str(net), "--route", "main_WC,main_CE", "--traffic-period"]
        argv += ["1.5", "--connected-share", "0.5", "--duration", "12", "--seed", "3"]
        argv += ["--in-process", "--quiet", "--out", str(tmp_path / out)]
        assert main(argv) == 0, capsys.readouterr().err
        (run_dir,) = [p for p in (tmp_path / out).iterdir() if not p.name.startswith(".")]
        assert not [p for p in (tmp_path / out).iterdir() if p.name.startswith(".")]
        runs.append(run_dir)
    a, b = runs
    gen = a / "generated"
    for f in ("trips.trips.xml", "traffic.rou.xml", "persons.rou.xml", "vtypes.add.xml"):
        assert (gen / f).is_file(), f
        # seeded: the same but for the tools' header comments (time, paths)
        assert _body(gen / f) == _body(b / "generated" / f), f
    settings = json.loads((a / "settings.json").read_text())
    assert settings["provenance"]["traffic"]["connected_share"] == 0.5
    assert settings["provenance"]["route"] == ["main_WC", "main_CE"]
    assert all(Path(r).is_file() and str(a) in r for r in settings["scenario"]["info"]["routes"])
    rou = (gen / "traffic.rou.xml").read_text()
    assert 'key="v2x" value="true"' in rou
    traffic = pd.read_parquet(a / "traffic.parquet")
    others = traffic[traffic["id"] != "EGO"]
    assert (others["cls"] == "vehicle").any() and (others["cls"] == "pedestrian").any()


@pytest.mark.slow
def test_generated_traffic_with_relative_paths(tmp_path, capsys, monkeypatch):
    """A user's usual call, `cosim run --net my.net.xml --traffic-period 2` from the net's
    folder: the net and the run directory relative to the cwd (the tools run in the generated
    folder, so every path they get is resolved first)."""
    shutil.copy(load_scenario("urban-vru").net_file, tmp_path / "my.net.xml")
    monkeypatch.chdir(tmp_path)
    argv = ["run", "--net", "my.net.xml", "--route", "main_WC,main_CE", "--traffic-period", "2"]
    argv += ["--duration", "6", "--seed", "3", "--in-process", "--quiet", "--out", "runs"]
    assert main(argv) == 0, capsys.readouterr().err
    (run_dir,) = [p for p in Path("runs").iterdir() if not p.name.startswith(".")]
    assert (run_dir / "generated" / "traffic.rou.xml").is_file()
    traffic = pd.read_parquet(run_dir / "traffic.parquet")
    assert (traffic["id"] != "EGO").any()


@pytest.mark.slow
def test_a_failing_plot_is_exit_3_and_a_complete_run_directory(tmp_path, capsys, monkeypatch):
    import cosim.runner

    def broken(result, path):
        raise AttributeError("'MultiPolygon' object has no attribute 'exterior'")

    monkeypatch.setattr(cosim.runner, "plot_run", broken)
    net = load_scenario("wet-evasion").net_file
    argv = ["run", "--net", str(net), "--route", "WM,ME", "--duration", "3", "--in-process"]
    code = main([*argv, "--quiet", "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == EXIT_ARTEFACT_FAILED == 3
    warn = [ln for ln in err.splitlines() if ln.startswith("cosim: warning:")]
    assert len(warn) == 1 and "plot.png" in warn[0] and "MultiPolygon" in warn[0]
    (run_dir,) = list(tmp_path.iterdir())
    assert not run_dir.name.startswith(".")
    for f in ("log.parquet", "traffic.parquet", "metrics.json", "settings.json", "sumo.log"):
        assert (run_dir / f).is_file(), f
    assert not (run_dir / "plot.png").exists()
    events = json.loads((run_dir / "events.json").read_text())
    failed = [e for e in events if e["kind"] == "artefact-failed"]
    assert len(failed) == 1 and failed[0]["detail"].startswith("plot.png: AttributeError")
    assert f"run directory: {run_dir}" in out
