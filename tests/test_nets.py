"""Scenario networks: rebuilds reproduce the committed nets, scenario folders are complete,
ego routes are drivable, netconvert failures surface as NetBuildError, and the scenario
geometry is what the experiments need (ring radius, zebra on the ego path, bollards, friction).
"""

from __future__ import annotations

import math
import shutil
import subprocess
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import sumolib

from cosim import nets
from cosim.errors import NetBuildError, ScenarioError
from cosim.nets import netccfg_of, netconvert_binary, nets_equal, rebuild_nets, stale_nets
from sumo_nets import SCENARIO_ROOT, scenario_dir, scenario_names

NAMES = scenario_names()


def quick_for(name: str) -> list:
    """NAMES with every scenario but ``name`` marked slow: one stays in the quick tier."""
    return [n if n == name else pytest.param(n, marks=pytest.mark.slow) for n in NAMES]


def _toml(name: str) -> dict:
    return tomllib.loads((scenario_dir(name) / "scenario.toml").read_text(encoding="utf-8"))


def _net(name: str) -> sumolib.net.Net:
    return sumolib.net.readNet(
        str(scenario_dir(name) / _toml(name)["scenario"]["net"]), withPedestrianConnections=True
    )


def test_the_four_scenarios_are_there():
    assert NAMES == ["roadworks", "roundabout-platoon", "urban-vru", "wet-evasion"]
    assert SCENARIO_ROOT == Path(nets.__file__).resolve().parent.parent / "sumo_nets"
    with pytest.raises(ValueError):
        scenario_dir("../cosim")


def test_netconvert_binary_is_the_wheels():
    exe = netconvert_binary()
    assert exe.is_file() and exe.name.startswith("netconvert")


# --- rebuilds ------------------------------------------------------------------------------


@pytest.mark.sumo
@pytest.mark.parametrize("name", quick_for("urban-vru"))
def test_rebuild_reproduces_the_committed_net(name, tmp_path):
    committed = scenario_dir(name) / _toml(name)["scenario"]["net"]
    before = committed.read_bytes()
    (fresh,) = rebuild_nets([name], out_dir=tmp_path)
    assert fresh == tmp_path / name / committed.name
    assert nets_equal(committed, fresh), f"{committed} is stale: run cosim nets rebuild {name}"
    assert committed.read_bytes() == before  # out_dir leaves the committed file alone
    assert not list((tmp_path / name).glob(".*"))  # no temporary left behind


@pytest.mark.slow
@pytest.mark.sumo
def test_two_builds_are_identical_below_the_header(tmp_path):
    a = rebuild_nets(NAMES, out_dir=tmp_path / "a")
    b = rebuild_nets(NAMES, out_dir=tmp_path / "b")
    for x, y in zip(a, b):
        tx, ty = x.read_text(), y.read_text()
        assert tx.split("-->", 1)[1] == ty.split("-->", 1)[1]


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("name", NAMES)
def test_netconvert_is_warning_free(name, tmp_path):
    cfg = netccfg_of(scenario_dir(name))
    proc = subprocess.run(
        [str(netconvert_binary()), "-c", cfg.name, "-o", str(tmp_path / "n.xml")],
        cwd=cfg.parent,
        capture_output=True,
        text=True,
        check=True,
    )
    assert "Warning" not in proc.stderr + proc.stdout


@pytest.mark.slow
@pytest.mark.sumo
def test_in_place_rebuild_replaces_the_file_and_keeps_the_configured_name(tmp_path):
    root = tmp_path / "root"
    shutil.copytree(scenario_dir("wet-evasion"), root / "wet-evasion")
    net = root / "wet-evasion" / "wet.net.xml"
    net.write_text("stale")
    assert stale_nets(root=root) == ["wet-evasion"]
    assert rebuild_nets(root=root) == [net]
    assert nets_equal(net, scenario_dir("wet-evasion") / "wet.net.xml")
    assert '<output-file value="wet.net.xml"/>' in net.read_text().split("-->", 1)[0]
    assert sorted(p.name for p in net.parent.iterdir()) == sorted(
        p.name for p in scenario_dir("wet-evasion").iterdir()
    )
    assert stale_nets(root=root) == []


def _copy(tmp_path: Path, name: str) -> Path:
    root = tmp_path / "root"
    shutil.copytree(scenario_dir(name), root / name)
    return root


@pytest.mark.slow
@pytest.mark.sumo
def test_broken_source_raises_with_scenario_and_first_error_line(tmp_path):
    root = _copy(tmp_path, "roadworks")
    edg = root / "roadworks" / "roadworks.edg.xml"
    edg.write_text(edg.read_text().replace('to="C"', 'to="NO_SUCH_NODE"'))
    net = root / "roadworks" / "roadworks.net.xml"
    before = net.read_bytes()
    with pytest.raises(NetBuildError) as exc:
        rebuild_nets(["roadworks"], root=root)
    msg = str(exc.value)
    assert "'roadworks'" in msg and "Error:" in msg and "\n" not in msg
    assert net.read_bytes() == before  # a failed build leaves the old net in place
    assert not [p for p in net.parent.iterdir() if p.name.startswith(".")]


@pytest.mark.slow
@pytest.mark.sumo
def test_broken_netccfg_raises(tmp_path):
    root = _copy(tmp_path, "urban-vru")
    cfg = root / "urban-vru" / "urban.netccfg"
    cfg.write_text(cfg.read_text().replace("urban.con.xml", "missing.con.xml"))
    with pytest.raises(NetBuildError, match="'urban-vru': netconvert failed: Error:"):
        rebuild_nets(["urban-vru"], root=root, out_dir=tmp_path / "out")
    cfg.write_text("<configuration><input>")
    with pytest.raises(NetBuildError, match="'urban-vru'"):
        rebuild_nets(["urban-vru"], root=root)
    cfg.unlink()
    with pytest.raises(NetBuildError, match="expected one"):
        rebuild_nets(["urban-vru"], root=root)


def test_unknown_scenario_is_a_scenario_error(tmp_path):
    with pytest.raises(ScenarioError, match="no-such"):
        rebuild_nets(["no-such"], out_dir=tmp_path)


def test_missing_netconvert_raises(monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "sumo", None)  # `import sumo` fails
    monkeypatch.setattr(nets.shutil, "which", lambda _name: None)
    with pytest.raises(NetBuildError, match="netconvert not found"):
        netconvert_binary()


def test_nets_equal_ignores_only_the_generated_header(tmp_path):
    body = '\n<net version="1.20">\n    <edge id="a"/>\n</net>\n'
    decl = '<?xml version="1.0" encoding="UTF-8"?>\n\n'
    a, b, c = tmp_path / "a.xml", tmp_path / "b.xml", tmp_path / "c.xml"
    a.write_text(decl + "<!-- generated on 2020-01-01 by netconvert 1.0\n  x -->\n" + body)
    b.write_text(decl + "<!-- generated on 2026-12-31 by netconvert 1.28\n  y\n  z -->\n" + body)
    c.write_text(decl + "<!-- generated on 2026-12-31 -->\n" + body.replace('"a"', '"b"'))
    assert nets_equal(a, b)
    assert not nets_equal(a, c)


# --- scenario folders ----------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_scenario_folder_has_every_file_it_names(name):
    folder = scenario_dir(name)
    sc = _toml(name)["scenario"]
    for rel in [sc["net"], *sc["routes"], *sc["additional"]]:
        assert (folder / rel).is_file(), f"{name}: {rel} is missing"
    cfg = netccfg_of(folder)
    root = ET.parse(cfg).getroot()
    assert root.find("./output/output-file").get("value") == sc["net"]
    for tag in ("node-files", "edge-files", "connection-files"):
        for node in root.iter(tag):
            for rel in node.get("value").split(","):
                assert (folder / rel).is_file(), f"{name}: {cfg.name} names missing {rel}"


@pytest.mark.parametrize("name", NAMES)
def test_every_vtype_has_vclass_length_and_width(name):
    sc = _toml(name)["scenario"]
    for rel in sc["routes"]:
        for vt in ET.parse(scenario_dir(name) / rel).getroot().iter("vType"):
            for attr in ("vClass", "length", "width"):
                assert vt.get(attr), f"{name}/{rel}: vType {vt.get('id')} lacks {attr}"


@pytest.mark.parametrize("name", NAMES)
def test_every_ego_route_is_connected_in_the_net(name):
    net = _net(name)
    cfg = _toml(name)
    for ego in cfg["ego"]:
        route = ego["route"]
        for eid in route:
            assert net.hasEdge(eid), f"{name}: ego {ego['id']} edge {eid} not in the net"
            assert net.getEdge(eid).allows("passenger")
        for a, b in zip(route, route[1:]):
            outgoing = net.getEdge(a).getOutgoing()
            assert net.getEdge(b) in outgoing, f"{name}: ego {ego['id']}: no connection {a} -> {b}"
        assert 0.0 <= ego["depart_pos"] < net.getEdge(route[0]).getLength()
        assert ego["depart"] + 1.0 < cfg["scenario"]["duration"]


# --- scenario geometry ---------------------------------------------------------------------


def test_roundabout_ring_is_a_smooth_22m_circle():
    net = _net("roundabout-platoon")
    ring = ["ring_WS", "ring_SE", "ring_EN", "ring_NW"]
    (rb,) = net.getRoundabouts()
    assert sorted(rb.getEdges()) == sorted(ring)
    for eid in ring:
        lane = net.getEdge(eid).getLane(0)
        pts = lane.getShape()
        assert len(pts) >= 8
        for x, y in pts:
            assert math.hypot(x - 200.0, y - 200.0) == pytest.approx(22.0, abs=0.05)
        assert lane.getSpeed() == pytest.approx(8.3)
        # counter-clockwise: the cross product of consecutive radius vectors is positive
        (x0, y0), (x1, y1) = pts[0], pts[-1]
        assert (x0 - 200) * (y1 - 200) - (y0 - 200) * (x1 - 200) > 0


def test_urban_zebra_lies_on_the_ego_path():
    net = _net("urban-vru")
    node = net.getNode("C")
    crossings = [e for e in net.getEdges(withInternal=True) if e.getFunction() == "crossing"]
    assert len(crossings) == 4
    west = net.getEdge(":C_c3")
    (x0, y0), (x1, y1) = west.getLane(0).getShape()[0], west.getLane(0).getShape()[-1]
    assert x0 == pytest.approx(x1) and x0 < node.getCoord()[0]  # across the main street, west arm
    assert min(y0, y1) <= 96.8 and max(y0, y1) >= 103.2  # spans both 3.2 m lanes
    assert net.getEdge("main_WC").getLane(0).allows("pedestrian")
    assert net.getEdge("main_WC").getLane(1).getWidth() == pytest.approx(3.2)
    assert net.getEdge("main_WC").getLane(0).getWidth() == pytest.approx(2.0)
    root = ET.parse(scenario_dir("urban-vru") / "urban.net.xml").getroot()
    (edge,) = [e for e in root.iter("edge") if e.get("id") == ":C_c3"]
    assert sorted(edge.get("crossingEdges").split()) == ["main_CW", "main_WC"]
    # zebra: pedestrians entering the crossing have the major link ("M"), vehicles yield
    states = {c.get("state") for c in root.iter("connection") if c.get("to") == ":C_c3"}
    assert states == {"M"}


def test_roadworks_lane_closed_and_bollards_follow_the_taper():
    net = _net("roadworks")
    works = net.getEdge("works")
    assert not works.getLane(0).allows("passenger") and works.getLane(1).allows("passenger")
    assert not any(
        c.getFromLane().getIndex() == 0 for c in net.getEdge("approach").getOutgoing()[works]
    )
    pois = ET.parse(scenario_dir("roadworks") / "objects.add.xml").getroot().findall("poi")
    xy = [(float(p.get("x")), float(p.get("y"))) for p in pois]
    assert len(xy) > 40 and all(p.get("type") == "bollard" for p in pois)
    assert all(p.find("param").get("key") == "radius" for p in pois)
    assert xy[0] == pytest.approx((200.0, -3.5)) and xy[-1] == pytest.approx((360.0, -3.5))
    gaps = [math.dist(a, b) for a, b in zip(xy, xy[1:])]
    assert all(2.5 < g < 3.5 for g in gaps)
    assert all(y <= -0.2 + 1e-9 for _, y in xy)  # never into lane 1 (y > 0)
    along = [y for x, y in xy if 230.0 <= x <= 330.0]
    assert along and all(y == pytest.approx(-0.2) for y in along)


def test_wet_road_friction_crossing_and_occluder():
    text = (scenario_dir("wet-evasion") / "wet.net.xml").read_text()
    root = ET.fromstring(text)
    road_lanes = [
        ln for e in root.iter("edge") if not e.get("id").startswith(":") for ln in e.iter("lane")
    ]
    assert road_lanes and all(ln.get("friction") == "0.50" for ln in road_lanes)
    assert _toml("wet-evasion")["scenario"]["friction"] == 0.5
    net = _net("wet-evasion")
    crossing = net.getEdge(":M_c0")
    xs = [x for x, _ in crossing.getLane(0).getShape()]
    assert all(abs(x - 250.0) < 2.0 for x in xs)
    # priority="false": pedestrians get the minor link ("m") and vehicles keep right of way
    states = {c.get("state") for c in root.iter("connection") if c.get("to") == ":M_c0"}
    assert states == {"m"}
    (van,) = ET.parse(scenario_dir("wet-evasion") / "objects.add.xml").getroot().findall("poly")
    pts = [tuple(map(float, p.split(","))) for p in van.get("shape").split()]
    w = max(x for x, _ in pts) - min(x for x, _ in pts)
    h = max(y for _, y in pts) - min(y for _, y in pts)
    assert (w, h) == pytest.approx((5.0, 2.0))
    assert max(x for x, _ in pts) < 248.5 and max(y for _, y in pts) < -3.5  # right of the ego


def _depart_key(el: ET.Element) -> float:
    return float(el.get("depart", el.get("begin", "0")))


@pytest.mark.parametrize("name", NAMES)
def test_route_files_are_sorted_by_departure(name):
    # SUMO silently drops (with a warning) an element that departs before the one above it
    for rel in _toml(name)["scenario"]["routes"]:
        root = ET.parse(scenario_dir(name) / rel).getroot()
        departs = [
            _depart_key(el)
            for el in root
            if el.tag in ("vehicle", "flow", "person", "personFlow", "trip")
        ]
        assert departs == sorted(departs), f"{name}/{rel} is not sorted by departure"


# --- a full headless run with the egos as plain SUMO cars ---------------------------------


def _sumo_run(name: str, out: Path) -> dict:
    """Run scenario ``name`` with the sumo binary, the egos added as ordinary SUMO cars on their
    routes (depart time, position and speed from scenario.toml, maxSpeed = target speed)."""
    import sumo

    cfg = _toml(name)
    sc, folder = cfg["scenario"], scenario_dir(name)
    rows = ["<routes>"]
    for e in sorted(cfg["ego"], key=lambda e: e["depart"]):
        rows.append(
            f'<vType id="t_{e["id"]}" vClass="passenger" length="4.5" width="1.8" '
            f'maxSpeed="{e["target_speed"]}" sigma="0" speedDev="0"/>'
        )
        rows.append(
            f'<vehicle id="{e["id"]}" type="t_{e["id"]}" depart="{e["depart"]}" '
            f'departPos="{e["depart_pos"]}" departSpeed="{e["depart_speed"]}" '
            f'departLane="first"><route edges="{" ".join(e["route"])}"/></vehicle>'
        )
    rows.append("</routes>")
    (out / "egos.rou.xml").write_text("\n".join(rows))
    routes = [str(folder / r) for r in sc["routes"]] + [str(out / "egos.rou.xml")]
    cmd = [
        str(Path(sumo.SUMO_HOME) / "bin" / "sumo"),
        "-n",
        str(folder / sc["net"]),
        "-r",
        ",".join(routes),
        "--seed",
        str(sc["seed"]),
        "--step-length",
        "0.05",
        "--end",
        str(sc["duration"]),
        "--collision.check-junctions",
        "true",
        "--collision.action",
        "warn",
        "--no-step-log",
        "true",
        "--error-log",
        str(out / "err.log"),
        "--statistic-output",
        str(out / "stat.xml"),
        "--tripinfo-output",
        str(out / "trip.xml"),
        "--vehroute-output",
        str(out / "vr.xml"),
        "--vehroute-output.exit-times",
        "true",
        "--fcd-output",
        str(out / "fcd.xml"),
    ]
    if sc["additional"]:
        cmd += ["-a", ",".join(str(folder / a) for a in sc["additional"])]
    subprocess.run(cmd, capture_output=True, text=True, check=True, timeout=120)
    stat = ET.parse(out / "stat.xml").getroot()
    exits = {}
    for v in ET.parse(out / "vr.xml").getroot().iter("vehicle"):
        r = v.find("route")
        exits[v.get("id")] = dict(
            zip(r.get("edges").split(), map(float, r.get("exitTimes").split()))
        )
    on_crossing: dict[tuple[str, str], list[float]] = {}
    ego_x: dict[float, float] = {}
    for step in ET.parse(out / "fcd.xml").getroot().iter("timestep"):
        t = float(step.get("time"))
        for p in step.iter("person"):
            if "_c" in p.get("edge", ""):
                on_crossing.setdefault((p.get("id"), p.get("edge")), []).append(t)
        for v in step.iter("vehicle"):
            if v.get("id") == "EGO":
                ego_x[t] = float(v.get("x"))
    return {
        "err": (out / "err.log").read_text(),
        "teleports": int(stat.find("teleports").get("total")),
        "collisions": int(stat.find("safety").get("collisions")),
        "arrived": {
            t.get("id"): float(t.get("arrival"))
            for t in ET.parse(out / "trip.xml").getroot().iter("tripinfo")
        },
        "exits": exits,
        "on_crossing": on_crossing,
        "ego_x": ego_x,
    }


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    cache: dict[str, dict] = {}

    def get(name: str) -> dict:
        if name not in cache:
            cache[name] = _sumo_run(name, tmp_path_factory.mktemp(name))
        return cache[name]

    return get


@pytest.mark.sumo
@pytest.mark.parametrize("name", quick_for("wet-evasion"))
def test_full_run_is_clean_and_every_ego_arrives(name, runs):
    r = runs(name)
    assert r["err"].strip() == ""  # no warnings, no errors
    assert r["teleports"] == 0 and r["collisions"] == 0
    duration = _toml(name)["scenario"]["duration"]
    for ego in _toml(name)["ego"]:
        assert r["arrived"].get(ego["id"], duration) < duration, f"{ego['id']} did not arrive"


@pytest.mark.slow
@pytest.mark.sumo
def test_v1_takes_the_platoons_ring_sector(runs):
    """With the egos as plain SUMO cars V1 drives the platoon's S->E ring sector too (whether it
    cuts in between P1 and P2 depends on the egos' planners: tests/test_platoon.py runs that)."""
    ex = runs("roundabout-platoon")["exits"]
    assert all("ring_SE" in ex[v] for v in ("P1", "P2", "P3", "V1"))


@pytest.mark.slow
@pytest.mark.sumo
def test_pedestrians_are_on_the_zebra_when_the_ego_arrives(runs):
    crossing = runs("urban-vru")["on_crossing"]
    for pid in ("ped_1", "ped_2"):
        times = crossing[(pid, ":C_c3")]
        assert min(times) < 17.0 and max(times) > 19.0
    stream = {pid for pid, edge in crossing if edge == ":C_c3" and pid.startswith("peds_")}
    assert len(stream) >= 4


@pytest.mark.sumo
def test_wet_pedestrian_steps_out_when_the_ego_is_25_to_30_m_away(runs):
    r = runs("wet-evasion")
    times = r["on_crossing"][("PED", ":M_c0")]
    t0 = min(times)
    assert 250.0 - r["ego_x"][t0] == pytest.approx(27.5, abs=2.5)
    assert max(times) - t0 > 4.0  # walks all the way across
