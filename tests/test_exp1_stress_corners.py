"""EXP1 under stress (issue 21): the commit configuration of test_exp1_stress_commit.py plus the
road rows on the footprint's corners (`road_corners`, off by default), in stress variants 12
and 49, where the commit configuration without them collides with a walker (v12: the car weaves
while braking for the west zebra and stands yawed 0.27 rad, its front corner over the kerb line
a walker walks along; v49: pulling away from the west zebra it yaws 0.16-0.19 rad, and SUMO,
which draws the vehicle along its lane at the front's lateral offset, puts its rear over the
kerb end where a walker waits). Run for 45 s in process as there; asserted from each run's log
and metrics: no collision, the clearance to every VRU while the car moves at least the margin,
no emergency braking while standing, the zebra passed within 30 s."""

from __future__ import annotations

import pytest

from cosim.features.vru.metrics import MOVING_SPEED
from cosim.links import InProcessLink
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import load_scenario
from planners.registry import make_planner

pytestmark = [pytest.mark.slow, pytest.mark.sumo]

VARIANTS = (12, 49)
DRIVE_TIME = 45.0
TIME_TO_PASS = 30.0
OPTIONS = {
    "zebra_commit": True,
    "zebra_commit_sticky": True,
    "vru_stale_speed": 0.5,
    "vru_move_over": True,
    "road_corners": True,
}


class _SharedLink(InProcessLink):
    def close(self) -> None:  # the planner outlives each run
        pass


@pytest.fixture(scope="module")
def corner_runs(tmp_path_factory):
    from cosim.batch.apply import apply_variant

    base = load_scenario("urban-vru")
    space = base.space("stress").with_fixed(drive_time=DRIVE_TIME)
    work = tmp_path_factory.mktemp("stress-corners")
    planner = make_planner("ca-mpc", {**dict(base.egos[0].planner_options), **OPTIONS})
    out = []
    for i in VARIANTS:
        params = space.draw(0, i)
        scen = apply_variant(base, params, work / f"v{i}", space)
        planner.reset()
        res = CoSimulation(scen, link_factory=lambda spec: _SharedLink(planner)).run()
        out.append((i, res, run_metrics(res)))
    return planner, out


def test_the_corner_rows_avoid_the_yawed_car_collisions(corner_runs):
    planner, runs = corner_runs
    margin = planner.settings.vru_clearance
    assert margin == 0.5 and planner.settings.road_corners
    for i, res, m in runs:
        e = m["run"]["vru"]["EGO"]
        assert e["collisions"] == 0, i
        moving = res.log[res.log.speed > MOVING_SPEED]
        assert moving.d_vru.min() >= margin, i  # from the log itself
        assert e["emergency_standing"] == 0, i
        assert e["time_to_pass"] is not None and e["time_to_pass"] <= TIME_TO_PASS, i
