"""Planner options typed by one converter (`planners.options`): every registered planner's
options keep their field types, bad values and names are one-line errors naming the planner,
and `cosim planner serve --option` refuses a bad value before any Zenoh session opens."""

import dataclasses
import math
import typing
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from planners.ca_mpc.options import ca_mpc_settings
from planners.ca_mpc.settings import CaMpcWeights, weights_toml
from planners.errors import PlannerError, PlannerOptionError, UnknownOptionError
from planners.options import convert_value
from planners.registry import (
    _REGISTRY,
    UnknownPlannerError,
    check_planner_options,
    make_planner,
    planner_names,
    planner_options,
)


def _fields():
    """(planner, field, annotation) of every option of every registered planner."""
    for name in planner_names():
        seen = set()
        for cls in _REGISTRY[name][1]:
            hints = typing.get_type_hints(cls)
            for f in dataclasses.fields(cls):
                if f.name not in seen:
                    seen.add(f.name)
                    yield name, f, hints[f.name]


FIELDS = list(_fields())


def _python_type(hint) -> type:
    if typing.get_origin(hint) is typing.Literal:
        return type(typing.get_args(hint)[0])
    return typing.get_origin(hint) or hint


def _cli_text(value) -> str:
    """What `cosim.remote_planners` passes as `--option KEY=TEXT`."""
    return value if isinstance(value, str) else repr(value)


def test_there_are_options_of_every_kind():
    kinds = {_python_type(h) for _, _, h in FIELDS}
    assert {int, float, bool, str, tuple} <= kinds
    assert {"mpcc", "ca-mpc", "t-mpc", "lane-follow", "roadworks-mpc"} <= {n for n, _, _ in FIELDS}


@pytest.mark.parametrize("name,field,hint", FIELDS, ids=[f"{n}.{f.name}" for n, f, _ in FIELDS])
def test_every_default_round_trips_with_its_type(name, field, hint):
    default = field.default if field.default is not dataclasses.MISSING else field.default_factory()
    want = _python_type(hint)
    for raw in (default, _cli_text(default)):
        got = check_planner_options(name, {field.name: raw})[field.name]
        assert type(got) is want, (raw, got)
        assert got == default


def test_an_integer_option_stays_an_integer():
    for raw in (25, "25", 25.0, "25.0", " 25 "):
        typed = check_planner_options("mpcc", {"steps": raw})
        assert typed == {"steps": 25} and type(typed["steps"]) is int
    assert make_planner("roadworks-mpc", {"n_stages": "30"}).lane_settings.n_stages == 30


@given(st.integers(min_value=-(2**62), max_value=2**62))
def test_any_int_round_trips_for_an_int_field(n):
    for raw in (n, str(n)):
        got = check_planner_options("mpcc", {"steps": raw})["steps"]
        assert type(got) is int and got == n


@given(st.floats(allow_nan=False))
def test_any_float_round_trips_bit_for_bit_through_its_repr(x):
    got = check_planner_options("lane-follow", {"min_gap": repr(x)})["min_gap"]
    assert type(got) is float and got == x and math.copysign(1.0, got) == math.copysign(1.0, x)


def test_an_int_for_a_float_field_becomes_a_float():
    typed = check_planner_options("lane-follow", {"min_gap": 3, "horizon": "5"})
    assert typed == {"min_gap": 3.0, "horizon": 5.0}
    assert all(type(v) is float for v in typed.values())


@pytest.mark.parametrize(
    "name,option,raw,message",
    [
        ("mpcc", "steps", "2.5", "planner 'mpcc': option 'steps' must be an integer, got '2.5'"),
        ("mpcc", "steps", 2.5, "planner 'mpcc': option 'steps' must be an integer, got 2.5"),
        ("mpcc", "steps", True, "planner 'mpcc': option 'steps' must be an integer, got True"),
        (
            "lane-follow",
            "horizon",
            "abc",
            "planner 'lane-follow': option 'horizon' must be a number, got 'abc'",
        ),
        (
            "ca-mpc",
            "solver",
            "simplex",
            "planner 'ca-mpc': option 'solver' must be one of 'ipopt', 'fatrop', 'sqp-hpipm', "
            "got 'simplex'",
        ),
        (
            "ca-mpc",
            "zebra_yield",
            "maybe",
            "planner 'ca-mpc': option 'zebra_yield' must be true or false (or 1 / 0), got 'maybe'",
        ),
        ("ca-mpc", "weights_file", 3.0, "planner 'ca-mpc': option 'weights_file' must be a string"),
        (
            "t-mpc",
            "lateral_offsets",
            "1,x",
            "option 'lateral_offsets' must be a list, each a number",
        ),
    ],
)
def test_a_bad_value_is_a_one_line_error_naming_planner_option_and_type(name, option, raw, message):
    with pytest.raises(PlannerOptionError) as err:
        check_planner_options(name, {option: raw})
    assert message in str(err.value) and "\n" not in str(err.value)
    assert not isinstance(err.value, UnknownPlannerError)


def test_a_settings_check_failing_is_an_option_error_too():
    with pytest.raises(PlannerOptionError, match=r"^planner 'ca-mpc': epsilon must be in"):
        check_planner_options("ca-mpc", {"epsilon": "0.7"})


def test_an_unknown_option_lists_the_allowed_ones():
    with pytest.raises(UnknownOptionError) as err:
        check_planner_options("mpcc", {"horizon": 20})
    text = str(err.value)
    assert text.startswith("planner 'mpcc' has no option 'horizon'; options: ")
    assert text.split("options: ")[1].split(", ") == planner_options("mpcc")
    with pytest.raises(UnknownOptionError, match=r"'raw' has no option 'x'; options: \(none\)"):
        check_planner_options("raw", {"x": 1})


def test_error_types():
    assert issubclass(PlannerOptionError, ValueError) and issubclass(
        PlannerOptionError, PlannerError
    )
    assert issubclass(UnknownPlannerError, PlannerError)
    assert not issubclass(UnknownPlannerError, KeyError)
    with pytest.raises(UnknownPlannerError, match="unknown planner 'warp'; valid planners: "):
        make_planner("warp")


def test_booleans_literals_tuples_optionals_and_paths():
    typed = check_planner_options(
        "t-mpc",
        {
            "zebra_yield": "False",
            "codegen": 1.0,
            "jit": "0",
            "unguided": True,
            "solver": "fatrop",
            "lateral_offsets": "(-1.5, 1.5)",
            "speed_factors": [1, 0.5],
        },
    )
    assert typed == {
        "zebra_yield": False,
        "codegen": True,
        "jit": False,
        "unguided": True,
        "solver": "fatrop",
        "lateral_offsets": (-1.5, 1.5),
        "speed_factors": (1.0, 0.5),
    }
    assert check_planner_options("t-mpc", {"speed_factors": "(0.5,)"})["speed_factors"] == (0.5,)
    assert convert_value("p", "o", int | None, "none") is None
    assert convert_value("p", "o", int | None, "7") == 7
    with pytest.raises(PlannerOptionError, match="must be an integer or none, got 'x'"):
        convert_value("p", "o", int | None, "x")
    assert convert_value("p", "o", Path, "a/b") == Path("a/b")
    assert convert_value("p", "o", str, Path("a/b")) == str(Path("a/b"))


def test_typed_options_give_the_same_settings_as_the_raw_ones():
    raw = {"time_gap": 2, "standstill": "4.5", "min_gap": 3.5}
    a = make_planner("platoon-follower", raw)
    b = make_planner("platoon-follower", check_planner_options("platoon-follower", raw))
    assert a.platoon == b.platoon and a.settings == b.settings
    assert a.platoon.time_gap == 2.0 and a.platoon.standstill == 4.5 and a.settings.min_gap == 3.5


def test_weights_file_then_weight_options_over_it(tmp_path):
    f = tmp_path / "w.toml"
    f.write_text(weights_toml(CaMpcWeights(q_s=0.3, q_c=0.02)))
    typed = check_planner_options("ca-mpc", {"weights_file": str(f), "q_c": "0.5", "n_discs": 2})
    settings, weights, left = ca_mpc_settings(typed)
    assert weights == CaMpcWeights(q_s=0.3, q_c=0.5) and settings.n_discs == 2 and not left
    with pytest.raises(
        PlannerOptionError, match="option 'weights_file': weights file .* not exist"
    ):
        ca_mpc_settings({"weights_file": str(tmp_path / "nope.toml")})


@pytest.mark.parametrize(
    "planner,option,line",
    [
        ("lane-follow", "horizon=abc", "planner 'lane-follow': option 'horizon' must be a number"),
        ("mpcc", "steps=abc", "planner 'mpcc': option 'steps' must be an integer, got 'abc'"),
        ("mpcc", "horizon=abc", "planner 'mpcc' has no option 'horizon'; options: d_safe"),
    ],
)
def test_planner_serve_refuses_a_bad_option_before_opening_zenoh(
    planner, option, line, capsys, monkeypatch
):
    import v2x.transport
    from cosim.cli import EXIT_ERROR, main

    def no_session(*_a, **_k):
        raise AssertionError("a Zenoh session was opened")

    monkeypatch.setattr(v2x.transport, "open_session", no_session)
    argv = ["planner", "serve", "--planner", planner, "--ego", "EGO", "--run", "r"]
    assert main(argv + ["--option", option]) == EXIT_ERROR
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cosim: error: ") and line in err[0]
