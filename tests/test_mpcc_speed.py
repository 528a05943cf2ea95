"""Issue #22's overhead work on the MPCC's cycle outside the solver (planners/mpcc.py,
planners/lane_follow.py): the new path and the kept `legacy=True` one give the same plans bit
for bit, on the requests of a real closed-loop wet-evasion run (SUMO, the dynamic plant) and on
lane-follow's own scenarios' kind of requests. No timing here (bench_mpcc.py measures it)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from cosim.links import InProcessLink
from cosim.loop import CoSimulation
from cosim.scenario import load_scenario
from planners.lane_follow import LaneFollowPlanner, LaneFollowSettings, ReferenceProjector, _median
from planners.models import VehicleParams
from planners.mpcc import MpccPlanner, _drag
from planners.vehicle import SingleTrackParams
from planners.vehicle.single_track import drag_force
from v2x.plan import EgoState, ObjectClass, ObjectState, PlanRequest, ReferenceWindow

FIELDS = ("t", "x", "y", "heading", "speed", "accel", "curvature", "status")


class Recording:
    """Plans with `inner` and keeps every request (None where the run was reset)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.requests: list = []

    def plan(self, request):
        self.requests.append(request)
        return self.inner.plan(request)

    def reset(self) -> None:
        self.requests.append(None)
        self.inner.reset()


def _same(a, b) -> list[str]:
    """The fields in which two trajectories differ (bit for bit)."""
    bad = []
    for f in FIELDS:
        u, v = getattr(a, f), getattr(b, f)
        if not (np.array_equal(u, v) if isinstance(u, np.ndarray) else u == v):
            bad.append(f)
    if a.controls.keys() != b.controls.keys():
        bad.append("controls")
    else:
        bad += [
            f"controls[{k}]" for k in a.controls if not np.array_equal(a.controls[k], b.controls[k])
        ]
    return bad


@pytest.fixture(scope="module")
def wet_evasion_requests():
    """The requests of one closed-loop wet-evasion run with the (new-path) MPCC."""
    rec = Recording(MpccPlanner())
    rec.reset()
    CoSimulation(load_scenario("wet-evasion"), link_factory=lambda spec: InProcessLink(rec)).run()
    assert sum(r is not None for r in rec.requests) > 50
    return rec.requests


def curved_requests():
    """Synthetic requests on an S-curve (curvature from 0 to 1/40 m and back, 0.7 m or 1 m
    sampling, a short window), ego speeds 0-20 m/s, off the path or on it, with no object, a
    stopped car ahead, or a pedestrian crossing."""
    p = VehicleParams()
    for ds, length in ((1.0, 200.0), (0.7, 120.0), (1.0, 30.0)):
        s = np.arange(0.0, length + 0.5 * ds, ds)
        kappa = np.where((s > 40) & (s < 90), 1.0 / 40.0, 0.0) - np.where(s > 130, 1.0 / 60.0, 0.0)
        heading = np.concatenate([[0.0], np.cumsum(kappa[:-1] * np.diff(s))])
        x = np.concatenate([[0.0], np.cumsum(np.cos(heading[:-1]) * np.diff(s))])
        y = np.concatenate([[0.0], np.cumsum(np.sin(heading[:-1]) * np.diff(s))])
        n = s.size
        ref = ReferenceWindow(
            s=s + 100.0,
            x=x,
            y=y,
            heading=heading,
            curvature=kappa,
            b_left=np.full(n, 1.6),
            b_right=np.full(n, 1.6),
            speed_limit=np.where(s > 100, 8.0, 13.9),
        )
        i = n // 3
        objects = (
            (),
            (ObjectState("car", ObjectClass.VEHICLE, x[i], y[i], heading[i], 0.0, 0.0, 4.5, 1.8),),
            (
                ObjectState(
                    "ped",
                    ObjectClass.PEDESTRIAN,
                    x[i],
                    y[i] - 4.0,
                    heading[i] + 1.57,
                    1.4,
                    0.0,
                    0.5,
                    0.5,
                ),
                ObjectState(
                    "lead",
                    ObjectClass.VEHICLE,
                    x[i + 5],
                    y[i + 5],
                    heading[i + 5],
                    3.0,
                    0.0,
                    4.5,
                    1.8,
                ),
            ),
        )
        for v in (0.0, 3.0, 11.0, 20.0):
            for off in (0.0, 0.8):
                for objs in objects:
                    yield PlanRequest(
                        run="t",
                        ego_id="EGO",
                        seq=0,
                        t=10.0,
                        ego=EgoState(
                            x=0.0,
                            y=off,
                            heading=0.0,
                            speed=v,
                            accel=0.0,
                            steer=0.0,
                            length=p.length,
                            width=p.width,
                            wheelbase=p.wheelbase,
                            rear_to_cog=p.l_r,
                            cog_to_front=p.cog_to_front,
                        ),
                        target_speed=v + 2.0,
                        reference=ref,
                        objects=objs,
                    )


def _replay(planners, requests):
    """Each planner's trajectories for the same request sequence."""
    out = [[] for _ in planners]
    for req in requests:
        for pl, got in zip(planners, out):
            if req is None:
                pl.reset()
            else:
                got.append(pl.plan(req))
    return out


@pytest.mark.slow
@pytest.mark.sumo
def test_mpcc_new_and_legacy_paths_plan_the_same_bit_for_bit(wet_evasion_requests):
    new, old = MpccPlanner(), MpccPlanner(legacy=True)
    a, b = _replay([new, old], wet_evasion_requests)
    diffs = {i: d for i, (x, y) in enumerate(zip(a, b)) if (d := _same(x, y))}
    assert not diffs
    assert new.stats == old.stats
    assert new.stats["replans"] > 0  # the run evades: both modes were exercised
    st, so = new.solver_stats(), old.solver_stats()
    assert st["iter_count"] == so["iter_count"] and st["n_call_QP"] == so["n_call_QP"]


@pytest.mark.slow
@pytest.mark.sumo
def test_lane_follow_new_and_legacy_paths_are_the_same_bit_for_bit(wet_evasion_requests):
    for cfg in (LaneFollowSettings(), LaneFollowSettings(horizon=3.0, curve_preview=0.1)):
        a, b = _replay(
            [LaneFollowPlanner(cfg), LaneFollowPlanner(cfg, legacy=True)], wet_evasion_requests
        )
        assert not {i: d for i, (x, y) in enumerate(zip(a, b)) if (d := _same(x, y))}


def test_lane_follow_paths_agree_on_curves_and_leaders():
    """A curved reference with a stopped car and a crossing pedestrian, many speeds: the
    preview maximum, the IDM loop and the leaders' projection give the same numbers."""
    count = 0
    for req in curved_requests():
        count += 1
        a = LaneFollowPlanner().plan(req)
        b = LaneFollowPlanner(legacy=True).plan(req)
        assert not _same(a, b)
    assert count == 72


def test_reference_projector_equals_project_on_polyline():
    from hdmap.polyline import project_on_polyline

    rng = np.random.default_rng(3)
    for req in curved_requests():
        ref = req.reference
        px = rng.uniform(ref.x.min() - 5, ref.x.max() + 5, 40)
        py = rng.uniform(ref.y.min() - 5, ref.y.max() + 5, 40)
        s, d = ReferenceProjector(ref).project(px, py)
        s0, d0 = project_on_polyline(ref.x, ref.y, ref.s, px, py)
        assert np.array_equal(s, s0) and np.array_equal(d, d0)
        assert ReferenceProjector.of(ref) is ReferenceProjector.of(ref)
        assert ReferenceProjector(ref).point(px[0], py[0]) == (float(s0[0]), float(d0[0]))


def test_median_and_drag_helpers_equal_numpy_and_casadi():
    rng = np.random.default_rng(5)
    for n in (1, 2, 7, 140, 141):
        a = rng.uniform(0.5, 1.5, n)
        assert _median(a) == float(np.median(a))
    assert math.isnan(_median(np.array([1.0, np.nan, 2.0])))
    p = SingleTrackParams()
    for v in np.concatenate([rng.uniform(0.0, 60.0, 3000), rng.uniform(0.0, 1.0, 3000), [0.0]]):
        assert _drag(float(v), p) == float(drag_force(v, p))


def test_mpcc_paths_agree_on_synthetic_requests():
    """The MPCC, new and legacy paths, over a run of synthetic requests (time advancing, so
    the warm start shifts) with a car standing on the path ahead: the same plans."""
    reqs = [r for r in curved_requests() if r.reference.s.size > 150 and r.ego.speed == 11.0]
    new, old = MpccPlanner(), MpccPlanner(legacy=True)
    seq = [replace(r, t=10.0 + 0.1 * k, seq=k) for k, r in enumerate(reqs)]
    a, b = _replay([new, old], seq)
    assert len(a) == 12 and not {i: d for i, (x, y) in enumerate(zip(a, b)) if (d := _same(x, y))}
    assert new.stats == old.stats


def test_a_subclass_accel_is_still_called():
    """A subclass's own `_accel` (as the platoon follower's) is used by the new loop too."""

    class Capped(LaneFollowPlanner):
        def _accel(self, v0, s, v, tau, leaders):
            return min(super()._accel(v0, s, v, tau, leaders), 0.3 - 0.1 * tau)

    for req in curved_requests():
        a, b = Capped().plan(req), Capped(legacy=True).plan(req)
        assert not _same(a, b) and np.all(a.accel <= 0.3)
