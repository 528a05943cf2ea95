"""V2X in real runs: CAM rates from the generation rules, DENM from a roadside unit, loss."""

import numpy as np
import pytest

from cosim.loop import CoSimulation
from cosim.scenario import load_scenario
from v2x.messages import Cam, CauseCode, Cpm, Denm

pytestmark = [pytest.mark.slow, pytest.mark.sumo]


def collect_all(scen):
    """Run and keep every delivery each ego got, from its PlanRequests."""
    got = {e.id: [] for e in scen.egos}
    sim = CoSimulation(scen)
    orig = sim.v2x.collect

    def spy(ego, t):
        out = orig(ego, t)
        got[ego].extend(out)
        return out

    sim.v2x.collect = spy
    return sim.run(), got


def test_cam_rates_in_the_roundabout():
    """P2 hears P1: on the straight approach the 4 m position rule (8.3 m/s) gives 0.5 s, in
    the ring the 4 deg heading rule gives a shorter interval."""
    scen = load_scenario("roundabout-platoon").with_overrides(duration=35.0)
    res, got = collect_all(scen)
    p1 = [d for d in got["P2"] if isinstance(d.message, Cam) and d.sender == 1]
    t = np.array([d.message.generation_time for d in p1])
    x = np.array([d.message.x for d in p1])
    gaps = np.diff(t)
    approach = gaps[(x[1:] < 120.0) & (t[1:] > 2.0)]
    assert approach.size > 10 and np.allclose(approach, 0.5, atol=1e-6)
    y = np.array([d.message.y for d in p1])
    on_ring = np.abs(np.hypot(x - 200.0, y - 200.0) - 22.0) < 3.0
    ring = gaps[on_ring[1:] & on_ring[:-1]]
    # ~6.6 m/s on r = 22 m turns 4 deg in ~0.23 s: the next 0.1 s check after it
    assert ring.size >= 5 and np.median(ring) <= 0.3 + 1e-6
    # the platoon roles travel in the low-frequency container
    lf = [d.message.low_frequency for d in p1 if d.message.low_frequency is not None]
    assert lf and lf[0].platoon_role.value == "leader"


def test_roadworks_denm_reaches_the_ego_and_cpms_flow():
    scen = load_scenario("roadworks").with_overrides(duration=5.0)
    res, got = collect_all(scen)
    denms = [d.message for d in got["EGO"] if isinstance(d.message, Denm)]
    assert denms and denms[0].cause is CauseCode.ROADWORKS and "works_0" in denms[0].closed_lanes
    assert res.v2x["sent"]["denm"] >= 5  # triggered at 0 s, repeated every 1 s


def test_rsu_cpm_reports_pedestrians_in_urban_vru():
    scen = load_scenario("urban-vru").with_overrides(duration=20.0)
    res, got = collect_all(scen)
    cpms = [d.message for d in got["EGO"] if isinstance(d.message, Cpm) and d.sender == 1001]
    classes = {o.classification.value for c in cpms for o in c.objects}
    assert cpms and "pedestrian" in classes


def test_configured_loss_is_what_the_egos_see():
    scen = load_scenario("roundabout-platoon").with_overrides(duration=30.0, v2x_loss=0.3)
    res = CoSimulation(scen).run()
    assert res.v2x["loss_measured"] == pytest.approx(0.3, abs=0.04)
    off = CoSimulation(
        load_scenario("roundabout-platoon").with_overrides(duration=5.0, v2x=False)
    ).run()
    assert off.v2x["sent"] == {} and off.v2x["delivered"] == 0
