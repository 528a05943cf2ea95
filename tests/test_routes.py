"""Routes on a user's net (edge lists with a leading '-', route and trip files, --from/--to,
--random-route), their checks, `cosim nets check`, and bad input as one line with exit 2 and
no run directory. No SUMO simulation runs here."""

import gzip
import math
from pathlib import Path

import pytest

from cosim.cli import build_parser, main
from cosim.routes import (
    RouteInputError,
    check_route,
    looks_like_file,
    random_route,
    read_sumo_net,
    route_from_file,
    route_length,
    shortest_route,
)
from cosim.scenario import load_scenario

URBAN = load_scenario("urban-vru").net_file
ROUNDABOUT = load_scenario("roundabout-platoon").net_file


def sumo_home() -> Path:
    import sumo

    return Path(sumo.SUMO_HOME)


def one_line_error(code, err):
    assert code == 2
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def urban():
    return read_sumo_net(URBAN)


@pytest.fixture(scope="module")
def roundabout():
    return read_sumo_net(ROUNDABOUT)


@pytest.mark.parametrize(
    "argv, attr, value",
    [
        (["--route", "-123#0,456"], "route", "-123#0,456"),
        (["--route", "-e1"], "route", "-e1"),
        (["--from", "-1#2", "--to", "-5"], "to_edge", "-5"),
        (["--from", "a", "--to", "b", "--via", "-7", "--via", "8"], "via", ["-7", "8"]),
        (["--random-route"], "random_route", 500.0),
        (["--random-route", "1200"], "random_route", 1200.0),
    ],
)
def test_run_options_take_edge_ids_with_a_leading_dash(argv, attr, value):
    args = build_parser().parse_args(["run", "--net", "x.net.xml", *argv, "--v2x-loss", "0.1"])
    assert getattr(args, attr) == value
    assert args.v2x_loss == 0.1 and args.scenario is None


def test_a_long_edge_list_is_never_tried_as_a_file_name():
    text = ",".join(f"-14257568{i}#4" for i in range(400))  # > 255 characters
    assert not looks_like_file(text)
    assert looks_like_file("some.rou.xml") and looks_like_file("x.rou.xml.gz")


def test_route_and_trip_files_plain_and_gz(tmp_path):
    rou = tmp_path / "a.rou.xml"
    rou.write_text('<routes><vehicle id="v" depart="0"><route edges="-a b c"/></vehicle></routes>')
    assert route_from_file(rou) == ("-a", "b", "c")
    gz = tmp_path / "b.rou.xml.gz"
    with gzip.open(gz, "wt") as fh:
        fh.write('<routes><trip id="t" depart="0" from="x" to="y" via="m n"/></routes>')
    assert route_from_file(gz) == ("x", "y", ("m", "n"))
    empty = tmp_path / "c.rou.xml"
    empty.write_text("<routes/>")
    with pytest.raises(RouteInputError, match="holds no"):
        route_from_file(empty)


def test_unknown_edge_is_named_with_the_closest_ids(urban):
    with pytest.raises(RouteInputError) as exc:
        check_route(urban, ["main_WC", "main_CX"])
    msg = str(exc.value)
    assert msg.startswith("unknown edge 'main_CX' in net 'urban.net.xml' (closest: main_")


def test_a_disconnected_route_names_the_first_gap(roundabout):
    with pytest.raises(RouteInputError) as exc:
        check_route(roundabout, ["W_in", "ring_WS", "N_in"])
    msg = str(exc.value)
    assert "'ring_WS' to edge 'N_in'" in msg and "route edges 2 and 3" in msg


def test_an_edge_the_ego_may_not_use_is_named():
    rail = read_sumo_net(sumo_home() / "tools/game/rail/net.net.xml")
    track = sorted(e.getID() for e in rail.getEdges())[0]
    with pytest.raises(RouteInputError, match=f"edge '{track}' has no lane that vClass"):
        check_route(rail, [track])


def test_shortest_route_from_to_via(roundabout):
    direct = shortest_route(roundabout, "W_in", "E_out")
    check_route(roundabout, direct)
    assert direct[0] == "W_in" and direct[-1] == "E_out"
    via = shortest_route(roundabout, "W_in", "E_out", via=["ring_EN"])
    assert "ring_EN" in via and via[-1] == "E_out"
    check_route(roundabout, via)
    assert route_length(roundabout, via) > route_length(roundabout, direct)


def test_random_route_is_seeded_long_enough_connected_and_without_u_turns():
    net = read_sumo_net(sumo_home() / "tools/game/A10KW/osm.net.xml")
    a = random_route(net, 7, 800.0)
    assert a == random_route(net, 7, 800.0)
    assert a != random_route(net, 8, 800.0)
    assert route_length(net, a) >= 800.0
    check_route(net, a)
    for x, y in zip(a, a[1:]):
        ex, ey = net.getEdge(x), net.getEdge(y)
        assert not (ex.getFromNode() is ey.getToNode() and ex.getToNode() is ey.getFromNode())


def test_default_max_curvature_is_the_default_cars_turning_circle():
    from hdmap.refpath import DEFAULT_MAX_CURVATURE
    from planners.models import VehicleParams

    p = VehicleParams()
    assert DEFAULT_MAX_CURVATURE == pytest.approx(math.tan(p.max_steer) / p.wheelbase, rel=1e-12)


# ------------------------------------------------------------------ bad input at the CLI


def test_run_bad_input_is_one_line_exit_2_and_no_run_directory(tmp_path, capsys):
    out = tmp_path / "runs"
    garbage = tmp_path / "garbage.net.xml"
    garbage.write_text("<net><edge")
    cases = [
        (["--net", tmp_path / "none.net.xml", "--route", "a"], "does not exist"),
        (["--net", garbage, "--route", "a"], "does not parse"),
        (["--net", URBAN, "--route", "-main_WC,main_CE"], "unknown edge '-main_WC'"),
        (["--net", ROUNDABOUT, "--route", "W_in,N_in"], "not connected"),
        (["--net", ROUNDABOUT, "--from", "W_in", "--to", "nowhere"], "unknown edge 'nowhere'"),
        (["--net", ROUNDABOUT, "--from", "W_in"], "--from and --to go together"),
        (["--net", ROUNDABOUT], "exactly one of --route"),
        (["--net", ROUNDABOUT, "--route", "W_in", "--random-route"], "exactly one of"),
        (["--net", ROUNDABOUT, "--route", "W_in", "--connected-share", "0.5"], "needs --traffic"),
        (["wet-evasion", "--route", "EM"], "--route needs --net"),
        (["--net", ROUNDABOUT, "--route", tmp_path / "no.rou.xml"], "does not exist"),
    ]
    for argv, what in cases:
        code, _, err = run_cli(capsys, "run", *argv, "--out", out, "--quiet")
        assert what in one_line_error(code, err), (argv, err)
    assert not out.exists() or not any(out.iterdir())


def test_traffic_on_a_net_without_passenger_edges_is_refused(tmp_path):
    from cosim.traffic import generate_traffic

    rail = sumo_home() / "tools/game/rail/net.net.xml"
    with pytest.raises(RouteInputError, match="no edge that passenger cars may use"):
        generate_traffic(rail, read_sumo_net(rail), tmp_path / "g", period=2.0, seed=1, end=10)
    assert not (tmp_path / "g").exists()


def test_nets_check_reports_what_a_run_uses(capsys):
    code, out, _ = run_cli(capsys, "nets", "check", sumo_home() / "tools/game/A10KW/osm.net.xml")
    assert code == 0
    assert "passenger cars: 125 edges, 186 lanes, 17.74 km (59 in the largest set" in out
    assert "traffic lights: 2" in out and "+proj=utm +zone=33" in out
    assert "MultiPolygon" in out and out.strip().endswith("usable: yes")
    code, out, _ = run_cli(capsys, "nets", "check", URBAN)
    assert code == 0 and "crossings" in out and "projection: none" in out
    code, out, _ = run_cli(capsys, "nets", "check", ROUNDABOUT)
    assert code == 0 and "(4 in the largest set" in out and "roundabouts: 1" in out


def test_nets_check_exits_2_where_no_ego_can_drive(capsys, tmp_path):
    code, out, _ = run_cli(capsys, "nets", "check", sumo_home() / "tools/game/rail/net.net.xml")
    assert code == 2
    assert "problem: no edge that passenger cars may use" in out
    code, _, err = run_cli(capsys, "nets", "check", tmp_path / "none.net.xml")
    assert "does not exist" in one_line_error(code, err)
