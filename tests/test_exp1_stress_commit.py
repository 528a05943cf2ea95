"""EXP1 under stress (issue 21) with configurations that are not the default (see
`CaMpcSettings.zebra_commit` and `road_corners`), on seeded variants of urban-vru's
`[spaces.stress]` run for 45 s in process with predictions from V2X only. Asserted from each
run's log and metrics: no collision, the clearance to every VRU while the car moves at least the
margin, no emergency braking while standing, the zebra passed within 30 s.

- The commit-to-clear configuration (`zebra_commit`, `zebra_commit_sticky`, `vru_stale_speed`
  0.5 m/s, `vru_move_over`) on three variants that the default planner passes within the 0.5 m
  margin while moving (v13 0.31 m, v34 0.28 m, v46 0.37 m over the benchmark's 90 s: a walker at
  the west zebra's kerb end beside the car that pulls away, and the step-out walker at the east
  zebra's kerb end passed at 8 m/s).
- The same plus the road rows on the footprint's corners (`road_corners`) on variants 12 and 49,
  where the commit configuration without them collides with a walker (v12: the car weaves while
  braking for the west zebra and stands yawed 0.27 rad, its front corner over the kerb line a
  walker walks along; v49: pulling away from the west zebra it yaws 0.16-0.19 rad, and SUMO,
  which draws the vehicle along its lane at the front's lateral offset, puts its rear over the
  kerb end where a walker waits)."""

from __future__ import annotations

import pytest

from cosim.features.vru.metrics import MOVING_SPEED
from cosim.links import InProcessLink
from cosim.loop import CoSimulation
from cosim.metrics import run_metrics
from cosim.scenario import load_scenario
from planners.registry import make_planner

pytestmark = [pytest.mark.slow, pytest.mark.sumo]

DRIVE_TIME = 45.0
TIME_TO_PASS = 30.0
COMMIT = {
    "zebra_commit": True,
    "zebra_commit_sticky": True,
    "vru_stale_speed": 0.5,
    "vru_move_over": True,
}
CORNERS = {**COMMIT, "road_corners": True}


class _SharedLink(InProcessLink):
    def close(self) -> None:  # the planner outlives each run
        pass


def _runs(work, variants, options):
    from cosim.batch.apply import apply_variant

    base = load_scenario("urban-vru")
    space = base.space("stress").with_fixed(drive_time=DRIVE_TIME)
    planner = make_planner("ca-mpc", {**dict(base.egos[0].planner_options), **options})
    out = []
    for i in variants:
        scen = apply_variant(base, space.draw(0, i), work / f"v{i}", space)
        planner.reset()
        res = CoSimulation(scen, link_factory=lambda spec: _SharedLink(planner)).run()
        out.append((i, res, run_metrics(res)))
    return planner, out


def _assert_within_the_margin(planner, runs):
    margin = planner.settings.vru_clearance
    assert margin == 0.5
    for i, res, m in runs:
        e = m["run"]["vru"]["EGO"]
        assert e["collisions"] == 0, i
        moving = res.log[res.log.speed > MOVING_SPEED]
        assert moving.d_vru.min() >= margin, i  # from the log itself
        assert e["emergency_standing"] == 0, i
        assert e["time_to_pass"] is not None and e["time_to_pass"] <= TIME_TO_PASS, i


def test_the_commit_configuration_keeps_the_margin_where_the_default_does_not(tmp_path):
    planner, runs = _runs(tmp_path, (13, 34, 46), COMMIT)
    assert planner.settings.zebra_commit
    _assert_within_the_margin(planner, runs)


def test_the_corner_rows_avoid_the_yawed_car_collisions(tmp_path):
    planner, runs = _runs(tmp_path, (12, 49), CORNERS)
    assert planner.settings.road_corners
    _assert_within_the_margin(planner, runs)
