"""A new experiment is one Feature class plus one registry entry: a toy feature, registered for
the test only, is loaded from its table, takes part in a real run through its hooks (its own
seeded generator, an event, a reshaped request), and its metrics, units, batch columns and
artefact come out, with no change to the core."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass

import pytest

import cosim.features as features
from cosim.batch.table import flatten_metrics, metric_columns
from cosim.errors import ScenarioError
from cosim.features.base import Feature
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import load_scenario_file
from sumo_nets import scenario_dir

pytestmark = [pytest.mark.slow, pytest.mark.sumo]


@dataclass(frozen=True)
class HeadwaySettings:
    min_speed: float = 1.0
    """Steps below this ego speed are not counted [m/s]."""


class HeadwayFeature(Feature):
    name = "headway"
    title = "toy: time the egos spent above a speed, and requests seen"
    Settings = HeadwaySettings
    metric_units = {"moving_time": "s", "requests": "-", "draw": "-"}
    batch_columns = {"moving_time": "time above min_speed [s]"}

    def __init__(self, settings, ctx) -> None:
        super().__init__(settings, ctx)
        self.moving = {}
        self.requests = 0
        self.draw = float(ctx.generator(99).uniform())

    def start(self) -> None:
        self.ctx.emit(0.0, "", "headway-start", f"{len(self.ctx.statics)} statics")

    def step(self, t, snap) -> None:
        dt = self.ctx.scenario.sim.step_length
        for eid, ego in self.ctx.egos().items():
            if ego.status == "active" and ego.speed > self.settings.min_speed:
                self.moving[eid] = self.moving.get(eid, 0.0) + dt

    def shape_request(self, ego, t, request):
        self.requests += 1
        return dataclasses.replace(request, target_speed=min(request.target_speed, 5.0))

    def metrics(self, result, egos) -> dict:
        return {
            eid: {
                "moving_time": self.moving.get(eid, 0.0),
                "requests": self.requests,
                "draw": self.draw,
            }
            for eid in egos
        }

    def artefacts(self, result, metrics, directory):
        (directory / "headway.json").write_text(json.dumps(metrics))
        return ["headway.json"]


@pytest.fixture
def registered(monkeypatch):
    monkeypatch.setitem(features.FEATURES, "headway", HeadwayFeature)
    yield HeadwayFeature


def _scenario(tmp_path, table: str):
    src = scenario_dir("roadworks")
    for f in src.iterdir():
        if f.name != "scenario.toml":
            (tmp_path / f.name).symlink_to(f)
    text = (src / "scenario.toml").read_text() + table
    (tmp_path / "scenario.toml").write_text(text)
    return load_scenario_file(tmp_path / "scenario.toml")


def test_unregistered_table_is_an_error(tmp_path):
    with pytest.raises(ScenarioError, match=r"unknown table \[headway\]"):
        _scenario(tmp_path, "\n[headway]\nmin_speed = 2.0\n")


def test_a_registered_feature_takes_part_in_a_run(registered, tmp_path):
    scen = _scenario(tmp_path, "\n[headway]\nmin_speed = 2.0\n").with_overrides(duration=3.0)
    assert scen.feature("headway") == HeadwaySettings(min_speed=2.0)
    res = CoSimulation(scen).run()
    m = run_metrics(res)
    sec = m["run"]["headway"]["EGO"]
    assert sec["requests"] == 30  # one per planner period: the hook saw every request
    assert math.isclose(
        sec["moving_time"], 3.0, abs_tol=0.1
    )  # the roadworks ego drives at 13.9 m/s
    assert m["units"]["headway"]["moving_time"] == "s"
    assert 0.0 <= sec["draw"] < 1.0
    assert any(e.kind == "headway-start" for e in res.events)
    # the reshaped requests capped the target speed at 5 m/s: the ego slowed down
    assert res.log.speed.iloc[-1] < 10.0
    row = flatten_metrics(m)
    assert "headway_moving_time" in row and "headway_moving_time" in metric_columns(["headway"])
    assert res.features["headway"].artefacts(res, m, tmp_path) == ["headway.json"]
