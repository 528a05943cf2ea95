"""Loading scenario.toml: strict keys, clear one-line errors naming file and key."""

import pytest

from cosim.errors import ScenarioError
from cosim.scenario import load_scenario, load_scenario_file
from sumo_nets import scenario_names

GOOD = """
[scenario]
description = "test"
net = "x.net.xml"
duration = 10.0

[[ego]]
id = "EGO"
route = ["a", "b"]
"""


def write(folder, text):
    p = folder / "scenario.toml"
    p.write_text(text)
    return p


def test_good_file_loads_with_defaults(folder):
    scen = load_scenario_file(write(folder, GOOD))
    assert scen.egos[0].route == ("a", "b")
    assert scen.sim.step_length == 0.05
    assert scen.control.speed_kp == 1.0 and scen.control.lat_kd == 0.5
    assert scen.net_file == folder / "x.net.xml"


def test_unknown_key_names_file_key_and_allowed_keys(folder):
    path = write(folder, GOOD.replace("duration = 10.0", "duration = 10.0\nspeeed = 3"))
    with pytest.raises(ScenarioError) as exc:
        load_scenario_file(path)
    msg = str(exc.value)
    assert str(path) in msg and "'speeed'" in msg and "allowed keys" in msg and "duration" in msg
    assert "\n" not in msg


def test_unknown_table_names_the_file_the_table_and_the_known_features(folder):
    path = write(folder, GOOD + "\n[plantt]\nx = 1\n")
    with pytest.raises(ScenarioError) as exc:
        load_scenario_file(path)
    msg = str(exc.value)
    assert str(path) in msg and "unknown table [plantt]" in msg and "\n" not in msg
    for name in ("vru", "platoon", "roadworks", "evasion"):
        assert name in msg


def test_experiment_is_a_checked_label(folder):
    with pytest.raises(ScenarioError, match="experiment 'EXP9' is not a registered experiment"):
        load_scenario_file(
            write(
                folder, GOOD.replace('net = "x.net.xml"', 'net = "x.net.xml"\nexperiment = "EXP9"')
            )
        )
    # EXP1 without its feature's table would silently drop its metrics: refused
    with pytest.raises(ScenarioError, match="needs its feature's table \\[vru\\]"):
        load_scenario_file(
            write(
                folder, GOOD.replace('net = "x.net.xml"', 'net = "x.net.xml"\nexperiment = "EXP1"')
            )
        )
    scen = load_scenario_file(
        write(
            folder,
            GOOD.replace('net = "x.net.xml"', 'net = "x.net.xml"\nexperiment = "EXP1"')
            + "\n[vru]\n",
        )
    )
    assert scen.feature("vru") is not None and scen.feature("platoon") is None


def test_a_feature_table_is_loaded_strictly(folder):
    path = write(folder, GOOD + "\n[vru]\npass_befor = 3.0\n")
    with pytest.raises(ScenarioError) as exc:
        load_scenario_file(path)
    msg = str(exc.value)
    assert str(path) in msg and "[vru]" in msg and "'pass_befor'" in msg and "pass_before" in msg
    with pytest.raises(ScenarioError, match="\\[platoon\\]: 'X' in members is not an ego"):
        load_scenario_file(write(folder, GOOD + '\n[platoon]\nmembers = ["EGO", "X"]\n'))


def test_wrong_type(folder):
    with pytest.raises(ScenarioError, match="'duration' must be a number"):
        load_scenario_file(write(folder, GOOD.replace("10.0", '"ten"')))


def test_malformed_toml(folder):
    with pytest.raises(ScenarioError, match="malformed TOML"):
        load_scenario_file(write(folder, GOOD + "\n[[ego\n"))


def test_missing_net_file(folder):
    with pytest.raises(ScenarioError, match="'y.net.xml' does not exist"):
        load_scenario_file(write(folder, GOOD.replace("x.net.xml", "y.net.xml")))


def test_duplicate_ego(folder):
    with pytest.raises(ScenarioError, match="used twice"):
        load_scenario_file(write(folder, GOOD + '\n[[ego]]\nid = "EGO"\nroute = ["a"]\n'))


def test_bad_role_and_bad_planner_period(folder):
    with pytest.raises(ScenarioError, match="'role' must be one of"):
        load_scenario_file(write(folder, GOOD + 'role = "boss"\n'))
    with pytest.raises(ScenarioError, match="whole multiple"):
        load_scenario_file(write(folder, GOOD + "\n[sim]\nplanner_period = 0.07\n"))


def test_unknown_scenario_lists_the_valid_ones():
    with pytest.raises(ScenarioError) as exc:
        load_scenario("no-such-scenario")
    for name in scenario_names():
        assert name in str(exc.value)


@pytest.mark.parametrize("name", scenario_names())
def test_every_builtin_scenario_loads(name):
    scen = load_scenario(name)
    assert scen.egos and scen.info.description


def test_planner_options_reach_the_planner_and_unknown_ones_fail(folder):
    from planners.registry import make_planner

    scen = load_scenario_file(write(folder, GOOD + "planner_options = {min_gap = 3.5}\n"))
    assert scen.egos[0].planner_options == {"min_gap": 3.5}
    assert make_planner("lane-follow", scen.egos[0].planner_options).settings.min_gap == 3.5
    with pytest.raises(ScenarioError, match="has no option 'gap'"):
        load_scenario_file(write(folder, GOOD + "planner_options = {gap = 3.5}\n"))


def test_the_platoon_gap_law_goes_to_its_members_planners():
    scen = load_scenario("roundabout-platoon")
    for ego in scen.egos:
        assert ego.planner_options["time_gap"] == scen.feature("platoon").time_gap
        assert ego.planner_options["standstill"] == scen.feature("platoon").standstill
