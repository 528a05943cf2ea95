"""EXP1 under stress (issue 21) with the commit-to-clear configuration, which is not the default
(see `CaMpcSettings.zebra_commit`): `zebra_commit`, `zebra_commit_sticky`, `vru_stale_speed`
0.5 m/s and `vru_move_over`. Three seeded variants of urban-vru's `[spaces.stress]` that the
default planner passes within the 0.5 m margin while moving (v13 0.31 m, v34 0.28 m, v46
0.37 m over the benchmark's 90 s: a walker at the west zebra's kerb end beside the car that
pulls away, and the step-out walker at the east zebra's kerb end passed at 8 m/s), run for
45 s in process with predictions from V2X only. Asserted from each run's log and metrics: no
collision, the clearance to every VRU while the car moves at least the margin, no emergency
braking while standing, the zebra passed within 30 s."""

from __future__ import annotations

import pytest

from cosim.features.vru.metrics import MOVING_SPEED
from cosim.links import InProcessLink
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import load_scenario
from planners.registry import make_planner

pytestmark = [pytest.mark.slow, pytest.mark.sumo]

VARIANTS = (13, 34, 46)
DRIVE_TIME = 45.0
TIME_TO_PASS = 30.0
OPTIONS = {
    "zebra_commit": True,
    "zebra_commit_sticky": True,
    "vru_stale_speed": 0.5,
    "vru_move_over": True,
}


class _SharedLink(InProcessLink):
    def close(self) -> None:  # the planner outlives each run
        pass


@pytest.fixture(scope="module")
def commit_runs(tmp_path_factory):
    from cosim.batch.apply import apply_variant

    base = load_scenario("urban-vru")
    space = base.space("stress").with_fixed(drive_time=DRIVE_TIME)
    work = tmp_path_factory.mktemp("stress-commit")
    planner = make_planner("ca-mpc", {**dict(base.egos[0].planner_options), **OPTIONS})
    out = []
    for i in VARIANTS:
        params = space.draw(0, i)
        scen = apply_variant(base, params, work / f"v{i}", space)
        planner.reset()
        res = CoSimulation(scen, link_factory=lambda spec: _SharedLink(planner)).run()
        out.append((i, res, run_metrics(res)))
    return planner, out


def test_the_commit_configuration_keeps_the_margin_where_the_default_does_not(commit_runs):
    planner, runs = commit_runs
    margin = planner.settings.vru_clearance
    assert margin == 0.5 and planner.settings.zebra_commit
    for i, res, m in runs:
        e = m["run"]["vru"]["EGO"]
        assert e["collisions"] == 0, i
        moving = res.log[res.log.speed > MOVING_SPEED]
        assert moving.d_vru.min() >= margin, i  # from the log itself
        assert e["emergency_standing"] == 0, i
        assert e["time_to_pass"] is not None and e["time_to_pass"] <= TIME_TO_PASS, i
