"""cosim search: bad input, the Optuna space, the search loop (on a fake executor), and the
worst variants' folders reproducing their runs."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pandas as pd
import pytest

from cosim.batch.errors import VariantSpaceError
from cosim.batch.task import VariantTask, prepare_scenario
from cosim.loop import CoSimulation
from cosim.recorder import NONDETERMINISTIC_COLUMNS
from cosim.runner import run_scenario
from cosim.scenario import load_scenario
from cosim.search import (
    SearchConfig,
    SearchError,
    best_so_far,
    check_search,
    optuna_distributions,
    run_search,
    write_variant_folder,
)


def test_bad_input_lists_the_objectives_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(SearchError, match="unknown objective 'nope'; valid objectives.*ttc_min"):
        check_search(SearchConfig("urban-vru", "nope", 5, out))
    with pytest.raises(SearchError, match="--budget must be >= 1.*valid objectives"):
        run_search(SearchConfig("urban-vru", "ttc_min", 0, out), executor=None)
    assert not out.exists()


def test_a_scenario_without_a_space_says_so(tmp_path):
    folder = tmp_path / "plain"
    shutil.copytree(load_scenario("wet-evasion").folder, folder)
    toml = (folder / "scenario.toml").read_text()
    (folder / "scenario.toml").write_text(toml.split("[variants]")[0])
    with pytest.raises(VariantSpaceError, match=r"no \[variants\] table"):
        check_search(SearchConfig(str(folder), "collisions", 3, tmp_path / "out"))


def test_sides_and_distributions():
    scen, space, minimise = check_search(SearchConfig("urban-vru", "ttc_min", 1, Path("x")))
    assert minimise
    assert not check_search(SearchConfig("urban-vru", "collisions", 1, Path("x")))[2]
    dists, fixed = optuna_distributions(scen.space("zebra"))
    assert fixed == {"drive_time": 7.0}
    assert (dists["ego_depart"].low, dists["ego_depart"].high) == (11.0, 17.0)
    assert dists["sumo_seed"].low == 1
    assert best_so_far([3.0, math.nan, 1.0, 2.0], minimise=True)[1:] == [3.0, 1.0, 1.0]


class FakeExecutor:
    """Rows without simulations: the objective is a known function of the variant."""

    description = "fake"

    def __init__(self):
        self.tasks = []

    def run(self, tasks, on_done):
        for t in tasks:
            self.tasks.append(t)
            d = t.params["ego_depart"] - 14.0
            on_done(t, {"status": "ok", "metrics": {"ttc_min": abs(d) + 0.1}})

    def close(self):
        pass


def test_search_finds_the_minimum_and_writes_its_outputs(tmp_path):
    ex = FakeExecutor()
    cfg = SearchConfig("urban-vru", "ttc_min", 25, tmp_path / "s", space="zebra", jobs=2, top=2)
    res = run_search(cfg, ex)
    assert len(ex.tasks) == 50
    search, rand = res.best_so_far("search"), res.best_so_far("random")
    assert len(search) == len(rand) == 25 and search[-1] < 0.3
    assert search == sorted(search, reverse=True)  # best so far only improves
    for name in ("search.csv", "random.csv", "search.png", "report.md"):
        assert (tmp_path / "s" / name).is_file()
    table = pd.read_csv(tmp_path / "s" / "search.csv")
    assert list(table["best_so_far"]) == pytest.approx(search)
    assert len(res.worst) == 2 and all((d / "scenario.toml").is_file() for d in res.worst)
    again = run_search(cfg, FakeExecutor())  # seeded: the same trials
    assert [t.params for t in again.trials] == [t.params for t in res.trials]


class FaultyPlannerExecutor(FakeExecutor):
    """As FakeExecutor, but in the variants that depart before 13 s the planner raised every
    cycle: the car stood under the fallback stop, so no TTC was ever low (inf)."""

    def run(self, tasks, on_done):
        for t in tasks:
            self.tasks.append(t)
            if t.params["ego_depart"] < 13.0:
                m = {"ttc_min": math.inf, "no_trajectories": 70.0, "fallback_stops": 1.0}
            else:
                m = {"ttc_min": abs(t.params["ego_depart"] - 14.0) + 0.1, "no_trajectories": 0.0}
            on_done(t, {"status": "ok", "metrics": m})


def test_a_run_whose_planner_raised_is_a_failed_trial(tmp_path):
    cfg = SearchConfig("urban-vru", "ttc_min", 12, tmp_path / "s", space="zebra", jobs=2)
    res = run_search(cfg, FaultyPlannerExecutor())
    faulty = [t for t in res.trials if t.params["ego_depart"] < 13.0]
    assert faulty, "the seeded draws include early departures"
    assert all(t.status == "planner-fault" and math.isnan(t.value) for t in faulty)
    assert all("no_trajectories" in t.error for t in faulty)
    clean = [t for t in res.trials if t.params["ego_depart"] >= 13.0]
    assert all(t.status == "ok" and math.isfinite(t.value) for t in clean)
    report = (tmp_path / "s" / "report.md").read_text(encoding="utf-8")
    for method in ("search", "random"):
        n = sum(t.status != "ok" for t in res.trials if t.method == method)
        assert f"| {method} | 12 | {n} |" in report
    # searching for the faults themselves: they are what it finds
    cfg = SearchConfig("urban-vru", "no_trajectories", 12, tmp_path / "f", space="zebra", jobs=2)
    found = run_search(cfg, FaultyPlannerExecutor())
    assert all(t.status == "ok" for t in found.trials)
    assert max(t.value for t in found.trials) == 70.0


@pytest.mark.sumo
@pytest.mark.slow
@pytest.mark.parametrize("name,space", [("wet-evasion", None), ("urban-vru", "zebra")])
@pytest.mark.zenoh
def test_a_variant_folder_runs_as_the_variant(tmp_path, name, space):
    scen = load_scenario(name)
    params = scen.space(space).draw(7, 3)
    task = VariantTask(scenario=name, index=3, params=params, duration=3.0, space=space)
    folder = write_variant_folder(scen, task, tmp_path / "v")
    variant = prepare_scenario(scen, task, tmp_path / "files")
    a = CoSimulation(variant).run().log.drop(columns=list(NONDETERMINISTIC_COLUMNS))
    b = CoSimulation(load_scenario(str(folder))).run().log
    pd.testing.assert_frame_equal(
        a, b.drop(columns=list(NONDETERMINISTIC_COLUMNS)), check_exact=True
    )
    # as `cosim run FOLDER` runs it: planner processes over Zenoh, lockstep awaits every answer
    _, res, metrics = run_scenario(load_scenario(str(folder)), tmp_path / "runs")
    c = res.log.drop(columns=list(NONDETERMINISTIC_COLUMNS))
    assert metrics["run"]["missed_answers"] == 0
    pd.testing.assert_frame_equal(a, c, check_exact=True)
