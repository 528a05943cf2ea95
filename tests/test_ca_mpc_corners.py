"""`road_corners` (issue 21): the road rows on the footprint's four corners. A car standing
yawed towards the kerb, its cog well inside the lane, violates the front corner's row by the
corner's distance beyond the edge, in closed form; without the option (the default) only the
cog's rows count and it violates nothing; aligned with the lane it violates nothing either."""

from __future__ import annotations

import math

import numpy as np
import pytest
from exp1_helpers import arc_reference, ego_state, request

from planners.ca_mpc.cycle import prepare
from planners.ca_mpc.problem import LocalSolver
from planners.ca_mpc.settings import CaMpcSettings, CaMpcWeights

HALF_LANE = 1.6
"""arc_reference's b_left = b_right [m]."""


@pytest.fixture(scope="module")
def solvers():
    return {on: LocalSolver(CaMpcSettings(road_corners=on, codegen=False)) for on in (False, True)}


def _standing_violation(solver: LocalSolver, d: float, heading: float) -> float:
    """Row violation of a plan that stands at lateral offset d [m], yawed `heading` [rad]."""
    ego = ego_state(20.0, d, heading, 0.0)
    req = request(0.0, ego, arc_reference(None), 8.0)
    cyc = prepare(req, solver.cfg, CaMpcWeights(), solver.layout, [], None)
    n = solver.cfg.horizon_steps
    xs = np.tile(cyc.x_init, (n + 1, 1))
    us = np.zeros((n, 3))
    return solver.row_violation(solver.layout.join(xs, us), cyc.params)


@pytest.mark.parametrize("heading", [-0.27, 0.27])
def test_a_yawed_stand_violates_the_front_corners_row_only_with_road_corners(solvers, heading):
    d, sign = -0.3 if heading < 0 else 0.3, math.copysign(1.0, heading)
    cfg = solvers[True].cfg
    half_w = 0.5 * 1.85 + cfg.road_margin
    # the front corner on the kerb side: cog offset + bumper along the heading + half width
    corner = abs(d + 1.95 * math.sin(heading)) + half_w * math.cos(heading)
    assert abs(d) + half_w < HALF_LANE < corner  # the cog's rows hold, the corner is beyond
    got = _standing_violation(solvers[True], d, heading)
    assert got == pytest.approx(corner - HALF_LANE, abs=2e-3), sign
    assert _standing_violation(solvers[False], d, heading) == 0.0


def test_an_aligned_stand_inside_the_lane_violates_no_corner_row(solvers):
    assert _standing_violation(solvers[True], -0.3, 0.0) == 0.0
    assert _standing_violation(solvers[True], 0.5, 0.0) == 0.0
