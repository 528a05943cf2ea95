"""The contract every registered feature and every registered planner keeps (in the spirit of
Gymnasium's env checker): it loads, runs a short real scenario, is deterministic, and reports
its metrics with units (features) or answers with valid trajectories (planners)."""

from __future__ import annotations

import dataclasses
import json
import math

import pandas as pd
import pytest

from cosim.batch.table import feature_columns, flatten_metrics, metric_columns
from cosim.features import FEATURES, Feature
from cosim.links import InProcessLink
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.recorder import NONDETERMINISTIC_COLUMNS
from cosim.scenario import load_scenario
from planners.registry import make_planner, planner_names
from sumo_nets import scenario_names

FEATURE_RUN = 4.0
"""Simulated seconds of a feature's contract run [s]."""
PLANNER_RUN = 3.0
"""... and of a planner's, after its last ego departed [s]."""
PLANNER_SCENARIO = {
    "ca-mpc": "urban-vru",
    "t-mpc": "urban-vru",
    "mpcc": "wet-evasion",
    "platoon-leader": "roundabout-platoon",
    "platoon-follower": "roundabout-platoon",
    "roadworks-mpc": "roadworks",
}
"""The scenario a planner's contract run uses (its experiment's); urban-vru for the others."""


def _scenario_with(name: str):
    for s in scenario_names():
        scen = load_scenario(s)
        if name in scen.features:
            return scen
    raise AssertionError(f"no built-in scenario turns on the feature '{name}'")


def _numbers(section: dict, egos):
    """(key, value) of every number or table of numbers in a metrics section (per ego or not)."""
    per_ego = set(section) <= set(egos) and all(isinstance(v, dict) for v in section.values())
    for metrics in section.values() if per_ego else [section]:
        for k, v in metrics.items():
            if isinstance(v, dict) or (isinstance(v, (int, float)) and not isinstance(v, bool)):
                yield k, v


def _deterministic(section, wall: frozenset):
    if isinstance(section, dict):
        return {k: _deterministic(v, wall) for k, v in section.items() if k not in wall}
    return section


def _differences(a, b, path=""):
    """The paths (and values) at which two nested metric sections differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [
            d
            for k in sorted(set(a) | set(b), key=str)
            for d in _differences(a.get(k), b.get(k), f"{path}/{k}")
        ]
    return [] if a == b else [(path, a, b)]


def _log_differences(a: pd.DataFrame, b: pd.DataFrame):
    """The shapes, or per differing column its first differing row and values."""
    if a.shape != b.shape or list(a.columns) != list(b.columns):
        return (a.shape, b.shape, list(a.columns), list(b.columns))
    out = []
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        same = (x == y) | (pd.isna(x) & pd.isna(y))
        if not same.all():
            i = int((~same).argmax())
            out.append((c, int((~same).sum()), a["t"].iloc[i], x[i], y[i]))
    return out


def test_every_feature_is_registered_once_with_its_own_label():
    labels = [f.experiment for f in FEATURES.values() if f.experiment]
    assert len(labels) == len(set(labels))
    for name, f in FEATURES.items():
        assert issubclass(f, Feature) and f.name == name and name.isidentifier()
        assert f.title and dataclasses.is_dataclass(f.Settings)
        assert set(f.smaller_is_worse) <= set(f.batch_columns)
        assert not set(f.batch_columns) & set(f.wall_clock_metrics)  # the table is deterministic
        for col, text in f.batch_columns.items():
            assert text.endswith("]"), (name, col)  # "meaning [unit]"


@pytest.fixture(scope="module", params=list(FEATURES))
def feature_runs(request):
    name = request.param
    scen = _scenario_with(name).with_overrides(duration=FEATURE_RUN)
    runs = []
    for _ in range(2):
        res = CoSimulation(scen).run()
        runs.append((res, run_metrics(res)))
    return name, scen, runs


@pytest.mark.slow
@pytest.mark.sumo
def test_feature_contract(feature_runs, tmp_path):
    name, scen, ((res, m), (res2, m2)) = feature_runs
    f = FEATURES[name]
    # it ran and reported its section, with a unit for every number
    assert name in res.features and isinstance(m["run"][name], dict) and m["run"][name]
    assert m["units"][name] == f.metric_units
    missing = sorted({k for k, _ in _numbers(m["run"][name], m["egos"])} - set(f.metric_units))
    assert not missing, f"{name}: metrics without a unit: {missing}"
    # its batch columns, prefixed, all numbers
    row = flatten_metrics(m)
    cols = feature_columns(name)
    assert set(cols) <= set(row) and set(cols) <= set(metric_columns([name]))
    assert all(isinstance(row[c], float) for c in cols)
    # deterministic: the same scenario twice gives the same section and the same log
    wall = f.wall_clock_metrics
    a, b = _deterministic(m["run"][name], wall), _deterministic(m2["run"][name], wall)
    assert a == b, f"{name}: the section differs between two runs: {_differences(a, b)}"
    cols_nd = list(NONDETERMINISTIC_COLUMNS)
    la, lb = res.log.drop(columns=cols_nd), res2.log.drop(columns=cols_nd)
    assert la.equals(lb), f"{name}: the log differs between two runs: {_log_differences(la, lb)}"
    # its tables and artefacts are written, and metrics.json takes them
    for stem, frame in res.features[name].frames().items():
        frame.to_parquet(tmp_path / f"{stem}.parquet")
    for file in res.features[name].artefacts(res, m, tmp_path):
        assert (tmp_path / file).is_file()
    json.dumps(m, allow_nan=False)


def test_feature_table_errors_name_the_file_the_table_and_the_key(tmp_path):
    for name in FEATURES:
        scen = _scenario_with(name)
        text = (scen.folder / "scenario.toml").read_text()
        assert f"[{name}]" in text
        bad = text.replace(f"[{name}]", f"[{name}]\nno_such_key = 1", 1)
        path = tmp_path / name / "scenario.toml"
        path.parent.mkdir()
        path.write_text(bad)
        for file in scen.folder.iterdir():
            if file.name != "scenario.toml":
                (path.parent / file.name).symlink_to(file)
        from cosim.errors import ScenarioError
        from cosim.scenario import load_scenario_file

        with pytest.raises(ScenarioError) as exc:
            load_scenario_file(path)
        msg = str(exc.value)
        assert str(path) in msg and f"[{name}]" in msg and "'no_such_key'" in msg, msg


def _planner_run(name: str, processes=None):
    """(the egos running `name`, the result) of its contract run: in process, or with
    `processes` (a tmp folder) one planner process per ego over loopback Zenoh, as `cosim run`."""
    base = load_scenario(PLANNER_SCENARIO.get(name, "urban-vru"))
    mine = [e.id for e in base.egos if e.planner == name] or [base.egos[0].id]
    egos = tuple(
        e
        if e.id not in mine or e.planner == name
        else dataclasses.replace(e, planner=name, planner_options={})
        for e in base.egos
    )
    last = max(e.depart for e in egos if e.id in mine)
    scen = dataclasses.replace(base, egos=egos).with_overrides(duration=last + PLANNER_RUN)
    if processes is not None:
        from cosim.remote_planners import remote_planners

        run = f"contract-{name}"
        with remote_planners(scen, run, processes, deadline=600.0) as (factory, *_):
            return mine, CoSimulation(scen, link_factory=factory, run_id=run).run()
    res = CoSimulation(
        scen,
        link_factory=lambda spec: InProcessLink(make_planner(spec.planner, spec.planner_options)),
    ).run()
    return mine, res


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.zenoh
@pytest.mark.parametrize("name", planner_names())
def test_planner_contract(name, tmp_path, monkeypatch):
    """Every registered planner drives, and is deterministic across the process boundary: its
    run with planner processes (lockstep, every answer awaited) gives its in-process log bit for
    bit (`check_exact`; the wall-clock columns left out)."""
    from cosim.remote_planners import STARTUP_TIMEOUT_ENV

    monkeypatch.setenv(STARTUP_TIMEOUT_ENV, "900")  # a hang guard for a loaded machine
    mine, res = _planner_run(name)
    log = res.log
    for ego in mine:
        rows = log[log.ego == ego]
        assert len(rows) > 0, f"{name}: {ego} never drove"
        answered = rows[~rows.fallback]
        assert len(answered) > 0.8 * len(rows), f"{name}: fell back in most steps"
        assert all(math.isfinite(v) for v in answered.solve_time)
    _, again = _planner_run(name, processes=tmp_path)
    assert not [e for e in again.events if e.kind == "missed-answer"]
    cols = list(NONDETERMINISTIC_COLUMNS)
    pd.testing.assert_frame_equal(
        res.log.drop(columns=cols), again.log.drop(columns=cols), check_exact=True
    )
