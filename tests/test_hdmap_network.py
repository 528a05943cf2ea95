"""RoadNetwork and network-built reference paths, on tiny nets built with netconvert."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from shapely import Point

from hdmap import MapError, NetLoadError, RoadNetwork, RouteError
from hdmap.network import _utm_inverse

R = 22.0
"""Radius of the circular test lane [m]."""
W = 3.5
"""Lane width of the two-lane test roads [m]."""


def _netconvert() -> str:
    found = shutil.which("netconvert")
    if found:
        return found
    beside = Path(sys.executable).with_name("netconvert")
    if beside.exists():
        return str(beside)
    import sumo  # the eclipse-sumo wheel

    return str(Path(sumo.SUMO_HOME) / "bin" / "netconvert")


def build_net(folder: Path, name: str, nodes: str, edges: str, *options: str) -> Path:
    """Write plain-XML nodes and edges and run netconvert on them (with extra ``options``);
    returns the .net.xml."""
    folder.mkdir(parents=True, exist_ok=True)
    nod, edg, net = (folder / f"{name}.{ext}.xml" for ext in ("nod", "edg", "net"))
    nod.write_text(f"<nodes>\n{nodes}\n</nodes>\n")
    edg.write_text(f"<edges>\n{edges}\n</edges>\n")
    done = subprocess.run(
        [_netconvert(), "-n", str(nod), "-e", str(edg), "-o", str(net), "--no-warnings", *options],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return net


def u_turn_edges(step_deg: float) -> tuple[str, str]:
    """Straight s1 east, a half circle of radius R turning left, straight s2 west."""
    cx, cy = 100.0, R
    a = np.radians(np.arange(-90.0, 90.0 + 1e-9, step_deg))
    shape = " ".join(f"{cx + R * math.cos(v):.4f},{cy + R * math.sin(v):.4f}" for v in a)
    nodes = (
        '<node id="A" x="0" y="0"/><node id="B" x="100" y="0"/>'
        f'<node id="C" x="100" y="{2 * R}"/><node id="D" x="0" y="{2 * R}"/>'
    )
    edges = (
        '<edge id="s1" from="A" to="B" numLanes="1" speed="13.89" spreadType="center"/>\n'
        f'<edge id="arc" from="B" to="C" numLanes="1" speed="10" spreadType="center" '
        f'shape="{shape}"/>\n'
        '<edge id="s2" from="C" to="D" numLanes="1" speed="13.89" spreadType="center"/>'
    )
    return nodes, edges


ROAD_NODES = (
    '<node id="n0" x="0" y="0"/><node id="n1" x="200" y="0"/>'
    '<node id="n2" x="400" y="0"/><node id="n3" x="600" y="0"/>'
)


def road_edges(close_middle_right_lane: bool) -> str:
    closed = '<lane index="0" disallow="all"/>' if close_middle_right_lane else ""
    return (
        f'<edge id="a" from="n0" to="n1" numLanes="2" speed="13.89" width="{W}"/>\n'
        f'<edge id="b" from="n1" to="n2" numLanes="2" speed="8.33" width="{W}">{closed}</edge>\n'
        f'<edge id="c" from="n2" to="n3" numLanes="2" speed="13.89" width="{W}"/>'
    )


CROSS_NODES = (
    '<node id="J" x="0" y="0" type="priority"/><node id="W" x="-150" y="0"/>'
    '<node id="E" x="150" y="0"/><node id="N" x="0" y="150"/>'
    '<node id="S" x="0" y="-150"/>'
)
CROSS_EDGES = "\n".join(
    f'<edge id="{a}{b}" from="{a}" to="{b}" numLanes="{n}" priority="{n}"/>'
    for a, b, n in [
        ("W", "J", 2),
        ("J", "W", 2),
        ("E", "J", 2),
        ("J", "E", 2),
        ("N", "J", 1),
        ("J", "N", 1),
        ("S", "J", 1),
        ("J", "S", 1),
    ]
)

WALK_NODES = (
    '<node id="A" x="0" y="0"/><node id="B" x="100" y="0" type="priority"/>'
    '<node id="C" x="200" y="0"/><node id="D" x="100" y="100"/>'
)
WALK_EDGES = "\n".join(
    f'<edge id="{e}" from="{e[0]}" to="{e[1]}" numLanes="1" sidewalkWidth="2.0"/>'
    for e in ("AB", "BC", "BD")
)

GEO_NODES = (
    '<location netOffset="-500000.00,-4982950.40" convBoundary="0.00,0.00,100.00,0.00" '
    'origBoundary="9,45,9.001,45.001" '
    'projParameter="+proj=utm +zone=32 +ellps=WGS84 +datum=WGS84 +units=m +no_defs"/>'
    '<node id="A" x="0" y="0"/><node id="B" x="100" y="0"/>'
)


@pytest.fixture(scope="session")
def nets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("hdmap_nets")
    out = {f"u{step}": build_net(root, f"u{step}", *u_turn_edges(step)) for step in (2, 3, 5)}
    out["open"] = build_net(root, "open", ROAD_NODES, road_edges(False))
    out["closed"] = build_net(root, "closed", ROAD_NODES, road_edges(True))
    out["cross"] = build_net(root, "cross", CROSS_NODES, CROSS_EDGES)
    out["walk"] = build_net(
        root, "walk", WALK_NODES, WALK_EDGES, "--crossings.guess", "true", "--walkingareas", "true"
    )
    out["geo"] = build_net(root, "geo", GEO_NODES, '<edge id="e" from="A" to="B" numLanes="1"/>')
    return out


@pytest.fixture(scope="session")
def u_net(nets: dict[str, Path]) -> RoadNetwork:
    return RoadNetwork.from_file(nets["u3"])


@pytest.fixture(scope="session")
def u_path(u_net: RoadNetwork):
    return u_net.reference_path(["s1", "arc", "s2"])


@pytest.fixture(scope="session")
def closed_net(nets: dict[str, Path]) -> RoadNetwork:
    return RoadNetwork.from_file(nets["closed"])


@pytest.fixture(scope="session")
def cross_net(nets: dict[str, Path]) -> RoadNetwork:
    return RoadNetwork.from_file(nets["cross"])


def span_of(path, lane_id: str):
    (span,) = [sp for sp in path.spans if sp.lane_id == lane_id]
    return span


# ---------------------------------------------------------------------- geometry


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("step", [2, 3, 5])
def test_curvature_on_the_circular_lane_is_one_over_r(nets: dict[str, Path], step: int) -> None:
    path = RoadNetwork.from_file(nets[f"u{step}"]).reference_path(["s1", "arc", "s2"])
    arc = span_of(path, "arc_0")
    # away from the joins, where the curvature step 0 -> 1/R is spread by the smoothing
    s = np.linspace(arc.s_start + 15.0, arc.s_end - 15.0, 1000)
    assert np.max(np.abs(path.curvature(s) * R - 1.0)) < 0.02
    straight = span_of(path, "s1_0")
    s = np.linspace(straight.s_start, straight.s_end - 15.0, 1000)
    assert np.max(np.abs(path.curvature(s))) < 1e-3


@pytest.mark.slow
@pytest.mark.sumo
def test_lanes_of_the_u_turn_are_followed(u_path) -> None:
    lanes = [sp.lane_id for sp in u_path.spans]
    assert lanes[0] == "s1_0" and lanes[-1] == "s2_0" and "arc_0" in lanes
    assert u_path.edges == ("s1", "arc", "s2")
    assert u_path.edge_at(50.0) == "s1"
    assert u_path.speed_limit(50.0) == pytest.approx(13.89)
    arc = span_of(u_path, "arc_0")
    assert u_path.speed_limit(0.5 * (arc.s_start + arc.s_end)) == pytest.approx(10.0)
    assert u_path.length == pytest.approx(99.87 * 2 + math.pi * R, abs=1.0)


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("route", [["s1", "arc", "s2"]])
def test_position_and_heading_are_c1_across_lane_and_junction_joins(u_net, route) -> None:
    path = u_net.reference_path(route)
    joins = [sp.s_start for sp in path.spans[1:]]
    assert len(joins) >= 2
    check_c1_at_joins(path, joins, kappa_bound=1.2 / R)


@pytest.mark.slow
@pytest.mark.sumo
def test_left_turn_through_an_internal_junction_is_c1(cross_net: RoadNetwork) -> None:
    path = cross_net.reference_path(["WJ", "JN"])
    lanes = [sp.lane_id for sp in path.spans]
    # lane change to the left lane, then both halves of the split internal lane
    internal = [ln for ln in lanes if ln.startswith(":")]
    assert lanes[:2] == ["WJ_0", "WJ_1"] and len(internal) == 2 and lanes[-1] == "JN_0"
    assert path.edge_at(path.spans[2].s_start + 0.5).startswith(":J")
    check_c1_at_joins(path, [sp.s_start for sp in path.spans[1:]], kappa_bound=0.25)
    # the turn turns left by 90 degrees
    assert path.heading(path.length) - path.heading(0.0) == pytest.approx(math.pi / 2, abs=0.01)
    assert path.curvature(span_of(path, lanes[2]).s_end) > 0


def check_c1_at_joins(path, joins: list[float], kappa_bound: float) -> None:
    s = np.asarray(joins)
    x0, y0 = path.position(s)
    x1, y1 = path.position(s + 1e-6)
    assert np.max(np.hypot(x1 - x0, y1 - y0)) < 2e-6
    assert np.max(np.abs(path.heading(s + 1e-6) - path.heading(s))) < 1e-5
    for sj in joins:
        # heading changes smoothly over the join: finite differences agree with curvature,
        # and |dheading/ds| stays bounded
        ss = np.linspace(max(sj - 5.0, 1e-3), min(sj + 5.0, path.length - 1e-3), 2001)
        h = 1e-4
        rate = (path.heading(ss + h) - path.heading(ss - h)) / (2 * h)
        assert np.max(np.abs(rate)) < kappa_bound
        assert np.allclose(rate, path.curvature(ss), atol=1e-4)


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("route", [["s1", "arc", "s2"]])
def test_arc_length_parameterisation_on_a_net_path(u_net, route) -> None:
    path = u_net.reference_path(route)
    s = np.linspace(1e-3, path.length - 1e-3, 5001)
    h = 1e-4
    x0, y0 = path.position(s - h)
    x1, y1 = path.position(s + h)
    assert np.max(np.abs(np.hypot(x1 - x0, y1 - y0) / (2 * h) - 1.0)) < 1e-3


@pytest.mark.slow
@pytest.mark.sumo
@settings(max_examples=200, deadline=None)
@given(u=st.floats(0.0, 1.0), v=st.floats(-1.0, 1.0))
def test_frenet_round_trip_on_a_net_path(u_path, u: float, v: float) -> None:
    kappa_max = float(np.max(np.abs(u_path.curvature(np.linspace(0, u_path.length, 5000)))))
    s = u * u_path.length
    d = 0.8 * v / kappa_max
    x, y = u_path.to_xy(s, d)
    s2, d2 = u_path.project(x, y)
    assert float(s2) == pytest.approx(s, abs=1e-6)
    assert float(d2) == pytest.approx(d, abs=1e-6)


# ---------------------------------------------------------------------- corridor bounds


@pytest.mark.slow
@pytest.mark.sumo
def test_bounds_on_a_two_lane_one_way_road(nets: dict[str, Path]) -> None:
    path = RoadNetwork.from_file(nets["open"]).reference_path(["a", "b", "c"])
    assert {sp.lane_id for sp in path.spans if not sp.lane_id.startswith(":")} == {
        "a_0",
        "b_0",
        "c_0",
    }
    s = np.linspace(1.0, path.length - 1.0, 600)
    b_left, b_right = path.bounds(s)
    assert np.allclose(b_right, W / 2, atol=1e-3)
    assert np.allclose(b_left, 1.5 * W, atol=1e-3)
    assert path.speed_limit(300.0) == pytest.approx(8.33)
    assert path.edge_at(100.0) == "a" and path.edge_at(300.0) == "b"


@pytest.mark.slow
@pytest.mark.sumo
def test_closed_lane_makes_the_path_change_lanes_before_it(closed_net: RoadNetwork) -> None:
    path = closed_net.reference_path(["a", "b", "c"])
    closed = closed_net.lanes["b_0"]
    open_lane = closed_net.lanes["b_1"]
    assert not closed.allows("passenger") and open_lane.allows("passenger")
    s = np.linspace(0.0, path.length, 3001)
    x, y = path.position(s)
    # never on the closed lane (its polygon reaches up to y = -W)
    assert all(not closed.polygon.contains(Point(px, py)) for px, py in zip(x, y))
    x0, x1 = closed.centerline.coords[0][0], closed.centerline.coords[-1][0]
    alongside = (x >= x0) & (x <= x1)
    assert np.min(np.abs(y[alongside] - closed.centerline.coords[0][1])) > W - 0.01
    # the lane change happens on edge a, over its last 40 m
    a_len = closed_net.lanes["a_0"].length
    s_a, d_a = path.project([a_len - 60.0, a_len - 1.0], [-1.5 * W, -1.5 * W])
    assert d_a[0] == pytest.approx(0.0, abs=1e-3)  # still on a_0 60 m before the end
    assert d_a[1] == pytest.approx(-W, abs=0.02)  # on a_1 at the end of edge a
    assert path.lane_at(a_len - 60.0) == "a_0" and path.lane_at(a_len - 1.0) == "a_1"
    # on edge b the corridor is the single open lane; on a the whole road before the change
    on_b = np.array([path.edge_at(v) == "b" for v in s])
    assert on_b.sum() > 100
    assert np.allclose(y[on_b], open_lane.centerline.coords[0][1], atol=0.02)
    b_left, b_right = path.bounds(s[on_b])
    assert np.allclose(b_left, W / 2, atol=0.02) and np.allclose(b_right, W / 2, atol=0.02)
    b_left, b_right = path.bounds(50.0)
    assert float(b_left) == pytest.approx(1.5 * W) and float(b_right) == pytest.approx(W / 2)
    # during the change the corridor stays the road's: bounds add up to 2 W
    s_lc = np.linspace(a_len - 35.0, a_len - 5.0, 50)
    b_left, b_right = path.bounds(s_lc)
    assert np.allclose(b_left + b_right, 2 * W, atol=0.02)
    assert np.all(np.diff(b_left) < 0)


@pytest.mark.slow
@pytest.mark.sumo
def test_lane_change_length_is_capped_at_80_percent_of_the_lane(closed_net) -> None:
    path = closed_net.reference_path(["a", "b"], lane_change_length=1000.0)
    a_len = closed_net.lanes["a_0"].length
    _, d = path.project([0.15 * a_len, 0.25 * a_len, 0.6 * a_len], [-1.5 * W] * 3)
    assert d[0] == pytest.approx(0.0, abs=1e-3)  # before 0.2 * length: no change yet
    assert -W < d[1] < -1e-3 and -W < d[2] < d[1]  # then blending over the rest


@pytest.mark.slow
@pytest.mark.sumo
def test_a_lane_disallowing_the_vclass_is_never_the_start(closed_net) -> None:
    path = closed_net.reference_path(["b", "c"])
    assert path.spans[0].lane_id == "b_1"


# ---------------------------------------------------------------------- errors


@pytest.mark.slow
@pytest.mark.sumo
def test_route_errors(closed_net: RoadNetwork) -> None:
    with pytest.raises(RouteError, match="'nope'"):
        closed_net.reference_path(["a", "nope"])
    with pytest.raises(RouteError, match="'a'.*'c'"):
        closed_net.reference_path(["a", "c"])
    with pytest.raises(RouteError, match="'c'.*'a'"):
        closed_net.reference_path(["c", "a"])
    with pytest.raises(RouteError, match="empty"):
        closed_net.reference_path([])
    with pytest.raises(RouteError, match="internal"):
        closed_net.reference_path([":n1_0"])
    with pytest.raises(RouteError, match="vClass"):
        closed_net.reference_path(["a"], vclass="hovercraft")


@pytest.mark.slow
@pytest.mark.sumo
def test_route_error_for_a_vclass_without_lanes(tmp_path: Path) -> None:
    net = RoadNetwork.from_file(
        build_net(
            tmp_path,
            "bus",
            '<node id="A" x="0" y="0"/><node id="B" x="50" y="0"/>',
            '<edge id="e" from="A" to="B" numLanes="1" allow="bus"/>',
        )
    )
    assert net.reference_path(["e"], vclass="bus").length == pytest.approx(50.0, abs=0.5)
    with pytest.raises(RouteError, match="'e'.*passenger"):
        net.reference_path(["e"])


def test_missing_file_raises_net_load_error(tmp_path: Path) -> None:
    missing = tmp_path / "missing.net.xml"
    with pytest.raises(NetLoadError) as info:
        RoadNetwork.from_file(missing)
    message = str(info.value)
    assert str(missing) in message and "\n" not in message and "no such file" in message


@pytest.mark.parametrize(
    "content",
    ["this is not <xml at all\n\n<<<", "\x00\xff\x10garbage", '<?xml version="1.0"?>\n<routes/>\n'],
)
def test_garbage_file_raises_net_load_error(tmp_path: Path, content: str) -> None:
    bad = tmp_path / "bad.net.xml"
    bad.write_text(content, encoding="latin-1")
    with pytest.raises(NetLoadError) as info:
        RoadNetwork.from_file(bad)
    message = str(info.value)
    assert str(bad) in message and "\n" not in message
    assert issubclass(NetLoadError, MapError)


# ---------------------------------------------------------------------- lanes and index


@pytest.mark.slow
@pytest.mark.sumo
def test_lanes_and_bounds(closed_net: RoadNetwork) -> None:
    lane = closed_net.lanes["a_1"]
    assert (lane.edge_id, lane.index, lane.width, lane.internal) == ("a", 1, W, False)
    assert lane.speed == pytest.approx(13.89) and lane.allows("passenger")
    assert lane.polygon.area == pytest.approx(lane.centerline.length * W, rel=1e-6)
    assert closed_net.lanes["b_0"].allowed == frozenset()
    assert any(ln.internal and ln.id.startswith(":") for ln in closed_net.lanes.values())
    assert closed_net.bounds == pytest.approx((0.0, 0.0, 600.0, 0.0))
    assert [ln.id for ln in closed_net.edge_lanes("a")] == ["a_0", "a_1"]


@pytest.mark.slow
@pytest.mark.sumo
def test_lanes_near_finds_the_lane_under_a_point(closed_net: RoadNetwork) -> None:
    assert closed_net.lanes_near(100.0, -1.5 * W, 0.0)[0].id == "a_0"
    assert [ln.id for ln in closed_net.lanes_near(100.0, -0.5 * W, 0.0)] == ["a_1"]
    near = [ln.id for ln in closed_net.lanes_near(100.0, -0.5 * W, 2.0)]
    assert near == ["a_1", "a_0"]
    assert closed_net.lanes_near(100.0, 50.0, 5.0) == []
    assert {ln.id for ln in closed_net.lanes_near(300.0, -W, 0.1)} == {"b_0", "b_1"}


@pytest.mark.slow
@pytest.mark.sumo
def test_lanes_near_finds_junction_internal_lanes(cross_net: RoadNetwork) -> None:
    lane = cross_net.lanes[":J_16_0"]
    mid = lane.centerline.interpolate(0.5, normalized=True)
    ids = [ln.id for ln in cross_net.lanes_near(mid.x, mid.y, 0.0)]
    assert ":J_16_0" in ids and cross_net.lanes[":J_16_0"].internal


@pytest.mark.slow
@pytest.mark.sumo
def test_sidewalks_crossings_and_walking_areas(nets: dict[str, Path]) -> None:
    net = RoadNetwork.from_file(nets["walk"])
    functions = {ln.function for ln in net.lanes.values()}
    assert {"normal", "internal", "crossing", "walkingarea"} <= functions
    for lane in net.lanes.values():
        if lane.function in ("crossing", "walkingarea"):
            assert lane.internal and lane.allowed == {"pedestrian"} and lane.polygon.area > 1.0
    # the car path keeps off the sidewalk (lane 0), whose corridor is not the car's
    path = net.reference_path(["AB", "BC"])
    assert [sp.lane_id for sp in path.spans if not sp.lane_id.startswith(":")] == ["AB_1", "BC_1"]
    b_left, b_right = path.bounds(50.0)
    assert float(b_left) == pytest.approx(1.6) and float(b_right) == pytest.approx(1.6)
    sidewalk = net.lanes["AB_0"]
    mid = sidewalk.centerline.interpolate(0.5, normalized=True)
    assert net.lanes_near(mid.x, mid.y, 0.0)[0].id == "AB_0"
    # pedestrians get their own path on the sidewalk
    assert net.reference_path(["AB"], vclass="pedestrian").spans[0].lane_id == "AB_0"


# ---------------------------------------------------------------------- geo-projection


@pytest.mark.slow
@pytest.mark.sumo
def test_lonlat_on_a_utm_net(nets: dict[str, Path]) -> None:
    net = RoadNetwork.from_file(nets["geo"])
    lon, lat = net.lonlat(0.0, 0.0)
    assert lon == pytest.approx(9.0, abs=1e-9) and lat == pytest.approx(45.0, abs=1e-7)
    lon, lat = net.lonlat(np.array([0.0, 100.0]), np.array([0.0, 0.0]))
    # 100 m east at 45 deg N: about 100 / (111.3 km * cos 45 deg) deg of longitude
    assert lon[1] - lon[0] == pytest.approx(
        100.0 / (111_319.5 * math.cos(math.radians(45))), rel=5e-3
    )


def test_utm_inverse_against_independent_values() -> None:
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    for lat in (0.0, 20.0, 45.0, 60.0, 70.0):
        # on the central meridian the northing is k0 times the meridian arc
        arc, _ = quad(
            lambda p: a * (1 - e2) / (1 - e2 * math.sin(p) ** 2) ** 1.5, 0.0, math.radians(lat)
        )
        lon_g, lat_g = _utm_inverse(
            "+proj=utm +zone=32", np.array(500000.0), np.array(0.9996 * arc)
        )
        assert float(lon_g) == pytest.approx(9.0, abs=1e-12)
        assert float(lat_g) == pytest.approx(lat, abs=1e-8)
    # (0 N, 0 E) lies 3 deg west of zone 31's meridian: easting 166021.443 m
    lon_g, lat_g = _utm_inverse("+proj=utm +zone=31", np.array(166021.443), np.array(0.0))
    assert float(lon_g) == pytest.approx(0.0, abs=1e-8) and float(lat_g) == pytest.approx(0.0)


@pytest.mark.slow
@pytest.mark.sumo
def test_lonlat_without_projection_raises_map_error(closed_net: RoadNetwork) -> None:
    with pytest.raises(MapError, match="no geo-projection"):
        closed_net.lonlat(0.0, 0.0)


# ---------------------------------------------------------------------- layering


@pytest.mark.slow
def test_hdmap_imports_no_simulator_or_upper_layer() -> None:
    code = (
        "import sys, hdmap, hdmap.network, hdmap.refpath; "
        "bad = [m for m in sys.modules if m.split('.')[0] in "
        "{'cosim', 'planners', 'v2x', 'libsumo', 'traci'}]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=Path(__file__).resolve().parents[1],
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr
