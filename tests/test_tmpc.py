"""T-MPC (planners.ca_mpc.tmpc, guidance): homotopy-distinct guidance, the guided local planners,
and the parallel pool choosing what the sequential one chooses. Synthetic requests, no SUMO."""

from __future__ import annotations

import numpy as np
import pytest
from exp1_helpers import arc_reference, closed_loop, cpm, ego_state, request

from planners.ca_mpc.guidance import classify
from planners.ca_mpc.settings import CaMpcSettings, TMpcSettings
from planners.ca_mpc.tmpc import TMpcPlanner
from v2x.plan import ObjectClass

pytestmark = [pytest.mark.slow]

STATIC = (5, ObjectClass.STATIC, 30.0, 0.0, 0.0, 0.0, 1.0, 1.0)
"""A 1 m x 1 m box on the centre of the ego's lane, 30 m ahead."""
CFG = CaMpcSettings(v_ref_from_target=True)
"""The local planners at the request's target speed (6 m/s), as urban-vru runs them: at Table
1's 2.5 m/s the 7 s guidance paths end before the box (all 'short')."""


def _static(t):
    return [STATIC]


def test_static_obstacle_is_passed_on_the_side_its_guidance_chooses():
    """One guided planner, no unguided one: the car passes the box on the side of the guidance
    class that was executed, and never touches it. The corridor has room on both sides."""
    planner = TMpcPlanner(CFG, tmpc=TMpcSettings(n_guided=1, unguided=False, workers=0))
    ref = arc_reference(None, b_left=4.8, b_right=4.8)
    _, trajs, egos = closed_loop(
        planner, ref, ego_state(0.0, 0.0, 0.0, 6.0), 6.0, 70, objects_at=_static
    )
    chosen = [lab for lab in planner.stats.chosen if lab != "free"]  # free: once it is behind
    assert chosen and all(("left" in c) or ("right" in c) for c in chosen), chosen
    sides = {("left" if "left" in c else "right") for c in chosen}
    assert len(sides) == 1  # one class throughout (the consistency of the slot)
    side = sides.pop()
    xs = np.array([e.x for e in egos])
    ys = np.array([e.y for e in egos])
    assert xs[-1] > 40.0  # it got past
    abeam = np.abs(xs - 30.0) < 2.5
    assert np.all(ys[abeam] > 1.0) if side == "left" else np.all(ys[abeam] < -1.0)
    # footprint (with the discs' half width) stays clear of the box
    assert np.all(np.abs(ys[abeam]) - 0.5 * 1.85 > 0.5)


def test_guidance_offers_both_sides_and_both_orders():
    """Around a box in a wide corridor there are a left and a right class; for a pedestrian
    crossing ahead, passing before and after it."""
    planner = TMpcPlanner(CFG, tmpc=TMpcSettings(workers=0))
    ref = arc_reference(None, b_left=4.8, b_right=4.8)
    planner.plan(request(0.0, ego_state(0.0, 0.0, 0.0, 6.0), ref, 6.0, [cpm(0.0, [STATIC])]))
    labels = {g.label.split(":")[-1] for g in planner.last_guidance}
    assert {"left", "right"} <= labels
    planner.reset()
    ped = (7, ObjectClass.PEDESTRIAN, 25.0, -8.0, 0.0, 1.3, 0.3, 0.6)
    planner.plan(request(0.0, ego_state(0.0, 0.0, 0.0, 10.0), ref, 10.0, [cpm(0.0, [ped])]))
    labels = {g.label.split(":")[-1] for g in planner.last_guidance}
    assert {"before", "after"} <= labels
    # every guidance path is in the class it claims
    cyc = planner.last_cycle
    for g in planner.last_guidance:
        assert classify(cyc, g.s, g.d, cyc.predictions) == g.signature


def _requests():
    """Requests along a fixed motion (independent of the plans): a box and a crossing pedestrian."""
    ref = arc_reference(None, b_left=4.8, b_right=1.6)
    out = []
    for k in range(12):
        t = 0.1 * k
        objs = [STATIC, (7, ObjectClass.PEDESTRIAN, 45.0, -3.0 + 1.3 * t, 0.0, 1.3, 0.3, 0.6)]
        out.append(request(t, ego_state(6.0 * t, 0.0, 0.0, 6.0), ref, 6.0, [cpm(t, objs)], seq=k))
    return out


def test_parallel_local_planners_choose_what_sequential_ones_choose():
    reqs = _requests()
    seq = TMpcPlanner(CFG, tmpc=TMpcSettings(workers=0))
    par = TMpcPlanner(CFG, tmpc=TMpcSettings(workers=2))
    try:
        for r in reqs:
            a, b = seq.plan(r), par.plan(r)
            assert seq.chosen_label == par.chosen_label
            assert [(c.slot, c.label) for c in seq.last_candidates] == [
                (c.slot, c.label) for c in par.last_candidates
            ]
            np.testing.assert_allclose(a.x, b.x, atol=1e-9)
            np.testing.assert_allclose(a.speed, b.speed, atol=1e-9)
        assert len(par.pool.procs) == 2 and all(p.is_alive() for p in par.pool.procs)
        assert len(seq.stats.chosen) >= 1
    finally:
        par.close()
    assert not any(p.is_alive() for p in par.pool.procs)
