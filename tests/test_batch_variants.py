"""Variant spaces and their application to scenarios: strict parsing, draws that are independent
of the batch size, and SUMO files changed exactly as each key says (no simulation runs here)."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.batch.apply import apply_variant, check_space
from cosim.batch.errors import VariantSpaceError
from cosim.batch.space import VARIANT_KEYS, parse_variant_space
from cosim.errors import ScenarioError
from cosim.scenario import load_scenario, load_scenario_file
from sumo_nets import scenario_dir, scenario_names

W = "test.toml"


def space(table):
    return parse_variant_space(table, W)


@pytest.mark.parametrize("name", scenario_names())
def test_every_scenario_has_an_applicable_variant_space(name, tmp_path):
    scen = load_scenario(name)
    assert scen.variants, f"{name} has no [variants] table"
    check_space(scen)
    params = scen.variants.draw(0, 0)
    var = apply_variant(scen, params, tmp_path)
    assert var.info.net == scen.info.net
    for p in (*var.route_files, *var.additional_files):
        assert p.is_file()


@pytest.mark.parametrize(
    "table, match",
    [
        (
            {"traffic_scal": {"uniform": [0.5, 1.5]}},
            "'traffic_scal' is not a variant key; allowed keys",
        ),
        ({"friction": {"uniform": [0.9, 0.5]}}, "impossible range"),
        ({"friction": {"uniform": [0.5, 2.0]}}, "outside the key's domain"),
        ({"friction": {"uniform": [0.0, 1.0]}}, "outside the key's domain"),
        ({"v2x_loss": {"choice": [0.1, 1.2]}}, "outside the key's domain"),
        ({"v2x_latency": {"fixed": -0.01}}, "outside the key's domain"),
        ({"sensor_noise": {"normal": [0.2, 0.0]}}, "std must be > 0"),
        ({"sensor_noise": {"normal": [0.2, 0.1], "clip": [0.3, 0.5]}}, "outside clip"),
        ({"sumo_seed": {"uniform": [1, 5]}}, "is an integer"),
        ({"sumo_seed": {"integers": [5, 1]}}, "impossible range"),
        ({"friction": {"integers": [0, 1]}}, "is a real number"),
        ({"friction": {"uniform": [0.5, 0.9], "fixed": 0.7}}, "exactly one of"),
        ({"friction": {"uniform": [0.5, 0.9], "spread": 1}}, "unknown field 'spread'"),
        ({"friction": 0.7}, "must be an inline table"),
        ({"cut_in_time": {"uniform": [1.0, 2.0]}}, "needs actors"),
        ({"friction": {"uniform": [0.5, 0.9], "actors": ["V1"]}}, "takes no actors"),
        ({"friction": {"uniform": [0.5]}}, "needs two numbers"),
        ({"friction": {"choice": []}}, "non-empty list"),
    ],
)
def test_bad_entries_fail_with_one_line_naming_the_key(table, match):
    with pytest.raises(VariantSpaceError, match=match) as exc:
        space(table)
    assert "\n" not in str(exc.value) and W in str(exc.value)


def test_a_bad_variants_table_fails_the_scenario_load(tmp_path):
    src = (scenario_dir("wet-evasion") / "scenario.toml").read_text()
    folder = tmp_path / "wet"
    folder.mkdir()
    for f in scenario_dir("wet-evasion").iterdir():
        if f.suffix == ".xml":
            (folder / f.name).write_bytes(f.read_bytes())
    (folder / "scenario.toml").write_text(src.replace("vru_delay =", "vru_dealy ="))
    with pytest.raises(ScenarioError, match="'vru_dealy' is not a variant key"):
        load_scenario_file(folder / "scenario.toml")


finite = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    lo=st.floats(0.01, 1.0),
    width=st.floats(1e-3, 0.5),
    mean=st.floats(0.0, 5.0),
    std=st.floats(1e-3, 3.0),
    seed=st.integers(0, 2**32 - 1),
    index=st.integers(0, 10**6),
)
def test_draws_stay_in_range_and_domain(lo, width, mean, std, seed, index):
    sp = space(
        {
            "friction": {"uniform": [lo, min(lo + width, 1.5)]},
            "sensor_noise": {"normal": [mean, std]},
            "sumo_seed": {"integers": [3, 9]},
            "v2x_loss": {"choice": [0.0, 0.25, 0.5]},
        }
    )
    v = sp.draw(seed, index)
    assert lo <= v["friction"] <= min(lo + width, 1.5)
    assert VARIANT_KEYS["sensor_noise"].contains(v["sensor_noise"])
    assert isinstance(v["sumo_seed"], int) and 3 <= v["sumo_seed"] <= 9
    assert v["v2x_loss"] in (0.0, 0.25, 0.5)
    assert list(v) == ["friction", "sensor_noise", "sumo_seed", "v2x_loss"]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), index=st.integers(0, 10**6))
def test_a_variant_does_not_depend_on_the_other_keys_or_the_batch(seed, index):
    a = space({"friction": {"uniform": [0.3, 1.0]}})
    b = space({"v2x_loss": {"uniform": [0.0, 0.5]}, "friction": {"uniform": [0.3, 1.0]}})
    assert a.draw(seed, index)["friction"] == b.draw(seed, index)["friction"]
    assert a.draw(seed, index) == a.draw(seed, index)


def test_draws_differ_between_variants_and_cover_the_range():
    sp = space({"friction": {"uniform": [0.2, 0.8]}, "sumo_seed": {"integers": [0, 3]}})
    draws = [sp.draw(7, i) for i in range(2000)]
    f = np.array([d["friction"] for d in draws])
    assert len(set(f)) == 2000
    # uniform on [0.2, 0.8]: mean 0.5, variance 0.6^2 / 12; 2000 draws, 5 sigma
    assert abs(f.mean() - 0.5) < 5 * math.sqrt(0.03 / 2000)
    seeds = np.bincount([d["sumo_seed"] for d in draws], minlength=4)
    assert seeds.min() > 400  # each of the 4 integers about 500 times


def test_normal_is_clipped_to_clip_and_domain():
    sp = space({"sensor_noise": {"normal": [0.1, 2.0], "clip": [0.0, 0.3]}})
    v = np.array([sp.draw(1, i)["sensor_noise"] for i in range(500)])
    assert v.min() == 0.0 and v.max() == 0.3
    sp = space({"friction": {"normal": [0.5, 5.0]}})
    v = np.array([sp.draw(1, i)["friction"] for i in range(500)])
    assert v.min() > 0.0 and v.max() == 1.5


def _root(path):
    return ET.parse(path).getroot()


def _by_id(root):
    return {el.get("id"): el for el in root}


def test_traffic_scale_scales_flow_rates_and_keeps_scripted_actors(tmp_path):
    scen = load_scenario("roundabout-platoon")
    var = apply_variant(scen, {"traffic_scale": 2.0, "cut_in_time": 14.25}, tmp_path)
    old, new = _by_id(_root(scen.route_files[0])), _by_id(_root(var.route_files[0]))
    for fid in ("bg_NW", "bg_EN", "bg_EW"):
        assert float(new[fid].get("period")) == pytest.approx(float(old[fid].get("period")) / 2.0)
        assert new[fid].get("begin") == old[fid].get("begin")
    assert float(new["V1"].get("depart")) == 14.25
    for vid in ("CV1", "CV2", "CV3"):
        assert new[vid].get("depart") == old[vid].get("depart")
    departs = [
        float(el.get("depart", el.get("begin")))
        for el in _root(var.route_files[0])
        if el.tag in ("vehicle", "flow")
    ]
    assert departs == sorted(departs)


def test_vru_delay_speed_and_bollards(tmp_path):
    scen = load_scenario("urban-vru")
    var = apply_variant(scen, {"vru_delay": -1.0, "vru_speed_factor": 1.25}, tmp_path / "u")
    old, new = _by_id(_root(scen.route_files[0])), _by_id(_root(var.route_files[0]))
    for pid in ("ped_1", "ped_2"):  # the table's actors only
        assert float(new[pid].get("depart")) == pytest.approx(float(old[pid].get("depart")) - 1.0)
    assert new["peds_SN"].get("begin") == old["peds_SN"].get("begin")
    for tid in ("walker", "cyclist"):
        for attr in ("maxSpeed", "desiredMaxSpeed"):
            assert float(new[tid].get(attr)) == pytest.approx(1.25 * float(old[tid].get(attr)))
    assert new["car"].get("maxSpeed") == old["car"].get("maxSpeed")

    scen = load_scenario("roadworks")
    var = apply_variant(scen, {"bollard_dx": 4.5, "bollard_dy": -0.25}, tmp_path / "r")
    old = [
        (float(p.get("x")), float(p.get("y"))) for p in _root(scen.additional_files[0]).iter("poi")
    ]
    new = [
        (float(p.get("x")), float(p.get("y"))) for p in _root(var.additional_files[0]).iter("poi")
    ]
    assert len(old) == len(new) == 54
    np.testing.assert_allclose(np.subtract(new, old), [[4.5, -0.25]] * 54, atol=1e-6)
    assert var.route_files == scen.route_files  # untouched files are not copied


def test_settings_keys_land_in_the_scenario(tmp_path):
    scen = load_scenario("urban-vru")
    var = apply_variant(
        scen,
        {
            "friction": 0.8,
            "v2x_loss": 0.2,
            "v2x_latency": 0.05,
            "sensor_noise": 0.4,
            "sumo_seed": 77,
        },
        tmp_path,
    )
    assert var.info.friction == 0.8 and var.info.seed == 77
    assert var.v2x.loss == 0.2 and var.v2x.latency == 0.05 and var.v2x.sensor_noise == 0.4


@pytest.mark.parametrize(
    "name, table, match",
    [
        ("wet-evasion", {"bollard_dx": {"uniform": [-1.0, 1.0]}}, "has no bollards"),
        ("wet-evasion", {"traffic_scale": {"uniform": [0.5, 1.0]}}, "no flow"),
        ("roadworks", {"vru_delay": {"uniform": [0.0, 1.0]}}, "no pedestrians or cyclists"),
        ("roadworks", {"vru_speed_factor": {"uniform": [0.5, 1.0]}}, "no pedestrian"),
        (
            "roundabout-platoon",
            {"cut_in_time": {"uniform": [1.0, 2.0], "actors": ["V9"]}},
            "no vehicle or person 'V9'",
        ),
        (
            "roundabout-platoon",
            {"cut_in_time": {"uniform": [1.0, 2.0], "actors": ["bg_NW"]}},
            "is a flow",
        ),
        ("wet-evasion", {"vru_delay": {"uniform": [-20.0, 1.0]}}, "impossible range"),
    ],
)
def test_keys_a_scenario_cannot_vary_are_errors(name, table, match):
    scen = load_scenario(name)
    with pytest.raises(VariantSpaceError, match=match) as exc:
        check_space(scen, space(table))
    assert f"scenario '{name}'" in str(exc.value)
