"""The reachable-set guard of ca-mpc (issue 21, `vru_reach_speed`, off by default): a VRU of an
old report counts as anywhere between her reported point and her prediction, widened by the
reach speed times the report's age with no delay and no cap, and she is behind the car only
when that whole set is behind the rear bumper by more than the margin. Closed-form cases on
synthetic requests (no SUMO)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from exp1_helpers import arc_reference, closed_loop, ego_state, request, walker_prediction

from planners.ca_mpc.keepout import Stale, behind, clearances, conflicts
from planners.ca_mpc.planner import CaMpcPlanner
from planners.ca_mpc.settings import CaMpcSettings
from v2x.plan import ObjectClass

EGO = ego_state(0.0, 0.0, 0.0, 0.0)
FRONT, REAR, HALF_W = 1.95, 1.95 - 4.69, 0.5 * 1.85
"""The helpers' car: front and rear bumper from the reference point, half width [m]."""
R = 0.5 * math.hypot(0.3, 0.6)
"""The walker's disc (0.3 x 0.6 m) [m]."""
ZEROS = (np.zeros(1),) * 3
"""The car standing where it is: stage 0 only."""


def _pred(x, y, vx=0.0, vy=0.0, age=0.0):
    return walker_prediction(x, y, vx, vy, age=age)


def test_the_reach_grows_with_the_age_from_zero_without_a_cap():
    reach = Stale(0.0, 1.5, math.inf, strict=True)
    assert reach.reach(0.2) == pytest.approx(0.3)
    assert reach.reach(4.0) == pytest.approx(6.0)
    assert reach.stale(0.01) and not reach.stale(0.0)


@pytest.mark.parametrize("age", [0.2, 1.0, 2.0])
def test_a_standing_walker_beside_the_car_counts_by_her_reach(age):
    """A walker reported standing 1.5 m beside the car's side (her disc's edge), at the middle
    of its length: her set is a disc of R + 0.5 age around the reported point, so its
    clearance to the standing footprint is 1.5 - 0.5 age (hand-computed: 1.4, 1.0, 0.5 m)."""
    pr = _pred(0.5 * (FRONT + REAR), -(HALF_W + R + 1.5), age=age)
    req = request(age, EGO, arc_reference(None), 8.3)
    reach = Stale(0.0, 0.5, math.inf, strict=True)
    assert clearances(req, *ZEROS, pr)[0] == pytest.approx(1.5, abs=1e-9)
    assert clearances(req, *ZEROS, pr, reach)[0] == pytest.approx(1.5 - 0.5 * age, abs=1e-9)
    assert bool(conflicts(req, [pr], *ZEROS, 0.5, None, reach)) == (1.5 - 0.5 * age < 0.5)


@pytest.mark.parametrize(
    "gap, vx, age, strict_counts",
    [
        (0.3, 0.0, 0.0, True),  # 0.3 m behind the rear bumper, fresh: within the margin
        (0.8, 0.0, 0.0, False),  # 0.8 m behind: beyond the margin, the car drives away
        (0.8, 0.0, 1.0, True),  # ... but a 1 s old report reaches 0.5 m further: 0.3 m
        (0.3, -2.0, 1.0, True),  # walked on to 2.3 m behind, but her report was 0.3 m behind
    ],
)
def test_behind_the_rear_counts_only_beyond_the_margin_and_the_reach(gap, vx, age, strict_counts):
    """A walker `gap` behind the rear bumper (her disc's edge), in line with the car's right
    side. The guard (strict) drops her only when her whole set -- her reported point and her
    prediction now, widened by the reach -- is behind the rear bumper by more than the margin
    (0.5 m); the plain check drops any walker whose mean is behind the bumper."""
    x0 = REAR - gap - R
    pr = _pred(x0, -HALF_W, vx=vx, age=age)
    req = request(age, EGO, arc_reference(None), 8.3)
    reach = Stale(0.0, 0.5, math.inf, strict=True)
    assert behind(req, pr)  # her mean is behind the bumper
    assert behind(req, pr, 0.5, reach) == (not strict_counts)
    assert bool(conflicts(req, [pr], *ZEROS, 0.5, None, reach)) == strict_counts
    assert conflicts(req, [pr], *ZEROS, 0.5) == ()  # the plain check never counts her


@pytest.mark.parametrize("reach, holds", [(0.0, 3), (0.5, 4)])
def test_a_standing_car_holds_for_a_lost_walker_with_the_reach_guard(reach, holds):
    """A walker standing 0.3 m beside the standing car's front corner is reported once, at
    t = 0; the car plans at 0, 1, 2 and 3 s. At 3 s her report is older than
    `vru_track_timeout` (2.5 s): the problem forgets her and the car pulls away, unless the
    reachable-set guard keeps every walker the tracker holds (its memory is 6 s)."""
    planner = CaMpcPlanner(CaMpcSettings(v_ref_from_target=True, vru_reach_speed=reach))
    y0 = -(HALF_W + R + 0.3)
    walker = [(7, ObjectClass.PEDESTRIAN, FRONT - 0.5, y0, 0.0, 0.0, 0.3, 0.6)]
    at = lambda t: walker if t < 0.05 else []  # noqa: E731
    closed_loop(planner, arc_reference(None), EGO, 8.3, 4, objects_at=at, period=1.0)
    assert planner.stats.statuses["vru-hold"] == holds
    assert bool(planner.lost_predictions) == (reach > 0.0)


def test_the_reach_speed_is_checked():
    with pytest.raises(ValueError, match="vru_reach_speed"):
        CaMpcSettings(vru_reach_speed=-1.0)


@pytest.mark.parametrize("reach, outcome", [(0.0, "vru-hold"), (0.5, "emergency-braking")])
def test_a_rolling_car_holding_for_a_walker_within_the_margin_brakes_at_once(reach, outcome):
    """The car rolls at 0.5 m/s (below `hold_speed`) with a walker reported standing 0.3 m
    beside its front corner, within the margin now. Its hold is a gentle stop (2 m/s^2 and the
    jerk limit: 0.1 s and a few cm more of rolling beside her); with the reachable-set guard
    the stop must keep the margin itself while it moves, which no stop does here, so the car
    brakes as an emergency at `emergency_decel` (5 m/s^2) at once."""
    planner = CaMpcPlanner(CaMpcSettings(v_ref_from_target=True, vru_reach_speed=reach))
    y0 = -(HALF_W + R + 0.3)
    walker = [(7, ObjectClass.PEDESTRIAN, FRONT - 0.5, y0, 0.0, 0.0, 0.3, 0.6)]
    ego = ego_state(0.0, 0.0, 0.0, 0.5)
    _, trajs, _ = closed_loop(
        planner, arc_reference(None), ego, 8.3, 1, objects_at=lambda t: walker
    )
    assert planner.stats.statuses[outcome] == 1
    if reach > 0.0:
        assert trajs[0].accel[0] == pytest.approx(-5.0)
    else:
        assert trajs[0].accel[0] > -2.0 - 1e-9  # the gentle stop starts from the current accel
