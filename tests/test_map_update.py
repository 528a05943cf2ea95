"""Versioned HD-map updates: codecs, corridor tightening along a reference, DENM closures, the
prior map, and publication on Zenoh (real peer sessions on 127.0.0.1)."""

import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.features.roadworks.map_publisher import MapUpdatePublisher
from cosim.features.roadworks.stack import denm_boundary
from hdmap.map_update import (
    LaneBoundary,
    MapState,
    MapUpdate,
    MapUpdateError,
    boundary_offsets,
    closure_profile,
)
from hdmap.network import RoadNetwork
from hdmap.prior_map import lane_keeping_path
from sumo_nets import scenario_dir
from v2x.messages import CauseCode, Denm, StationType
from v2x.transport import Keys, ZenohSettings, free_tcp_endpoint, open_session

finite = st.floats(-1e4, 1e4, allow_nan=False)


@st.composite
def updates(draw):
    n = draw(st.integers(2, 30))
    bounds = tuple(
        LaneBoundary(
            draw(st.sampled_from(("left", "right"))),
            draw(st.lists(finite, min_size=n, max_size=n)),
            draw(st.lists(finite, min_size=n, max_size=n)),
        )
        for _ in range(draw(st.integers(0, 2)))
    )
    return MapUpdate(
        version=draw(st.integers(1, 10**6)),
        source=draw(st.sampled_from(("camera", "denm"))),
        t=draw(st.floats(0, 1e4)),
        boundaries=bounds,
        closed_lanes=tuple(draw(st.lists(st.text(max_size=8), max_size=3))),
        t_first_sight=draw(st.none() | st.floats(0, 1e4)),
    )


@pytest.mark.slow
@settings(max_examples=50, deadline=None)
@given(u=updates(), codec=st.sampled_from(("msgpack", "json")))
def test_map_update_round_trips(u, codec):
    back = MapUpdate.decode(u.encode(codec), codec)
    assert back.to_dict() == u.to_dict()


def test_malformed_updates_are_refused():
    with pytest.raises(MapUpdateError, match="side"):
        LaneBoundary("middle", [0, 1], [0, 0])
    with pytest.raises(MapUpdateError, match="equal length"):
        LaneBoundary("right", [0, 1, 2], [0, 0])
    with pytest.raises(MapUpdateError, match="does not decode"):
        MapUpdate.decode(b"\xff\x00", "json")
    d = MapUpdate(1, "camera", 0.0, ()).to_dict()
    d["version"] = 99
    with pytest.raises(MapUpdateError, match="wire version 99"):
        MapUpdate.from_dict(d)
    state = MapState()
    state.apply(MapUpdate(2, "denm", 0.0, ()))
    with pytest.raises(MapUpdateError, match="not newer"):
        state.apply(MapUpdate(2, "camera", 0.1, ()))


@settings(max_examples=40, deadline=None)
@given(
    theta=st.floats(-3.1, 3.1), off=st.floats(-3, 3), s0=st.floats(5, 40), length=st.floats(5, 40)
)
def test_boundary_offsets_on_a_straight_reference_are_exact(theta, off, s0, length):
    # reference: a straight line at angle theta; boundary parallel at lateral `off` over [s0, s0+L]
    ss = np.arange(0.0, 101.0, 1.0)
    c, s = np.cos(theta), np.sin(theta)
    xs, ys = ss * c, ss * s
    sb = np.linspace(s0, s0 + length, 7)
    b = LaneBoundary("right", sb * c - off * s, sb * s + off * c)
    d = boundary_offsets(xs, ys, ss, b)
    inside = (ss >= s0 + 1e-6) & (ss <= s0 + length - 1e-6)
    assert np.allclose(d[inside], off, atol=1e-6)
    assert np.all(np.isnan(d[(ss < s0 - 1e-6) | (ss > s0 + length + 1e-6)]))


def test_map_state_only_ever_narrows_the_corridor():
    ss = np.arange(0.0, 50.0, 1.0)
    xs, ys = ss.copy(), np.zeros_like(ss)
    bl, br = np.full(ss.size, 5.25), np.full(ss.size, 1.75)
    state = MapState()
    s, d = closure_profile(np.array([20.0, 30.0]), np.array([1.0, 1.0]), -1.75, -1.75, 5.0, 5.0)
    state.apply(MapUpdate(1, "camera", 0.0, (LaneBoundary("right", s, d),)))
    wide = LaneBoundary("right", np.array([0.0, 49.0]), np.array([-1.0, -1.0]))  # looser
    state.apply(MapUpdate(2, "denm", 0.1, (wide,)))
    l2, r2 = state.corridor(xs, ys, ss, bl, br)
    assert np.all(r2 <= br) and np.all(l2 == bl)
    assert np.allclose(r2[(ss >= 20) & (ss <= 30)], -1.0)  # the camera's, negative: closed
    assert np.allclose(r2[ss <= 14], 1.0)  # the DENM's elsewhere
    assert state.version == 2 and [u.source for u in state.history] == ["camera", "denm"]


def test_closure_profile_shape():
    s, d = closure_profile(
        np.array([10.0, 20.0, 30.0]), np.array([0.0, 0.5, 0.5]), -2.0, -3.0, 4.0, 6.0, ds=1.0
    )
    assert s[0] == 6.0 and d[0] == -2.0 and s[-1] == 36.0 and d[-1] == -3.0
    assert np.all(np.diff(s) > 0) and np.all(np.diff(s) <= 1.0 + 1e-9)
    assert np.interp(25.0, s, d) == pytest.approx(0.5)


@pytest.fixture(scope="module")
def roadworks_net():
    return RoadNetwork.from_file(scenario_dir("roadworks") / "roadworks.net.xml")


def test_prior_map_keeps_the_closed_lane_and_the_whole_carriageway(roadworks_net):
    ref = lane_keeping_path(roadworks_net, ["approach", "works", "exit"], 0)
    s = np.array([10.0, 250.0, 500.0])
    x, y = ref.position(s)
    bl, br = ref.bounds(s)
    assert ref.length == pytest.approx(600.0, abs=0.01)
    assert np.allclose(y, -1.75, atol=1e-6) and np.allclose(bl, 5.25) and np.allclose(br, 1.75)
    # SUMO's own path leaves lane 0 before the works (it knows the closure): the prior map does not
    net_path = roadworks_net.reference_path(["approach", "works", "exit"])
    assert net_path.position(np.array([250.0]))[1][0] == pytest.approx(1.75, abs=1e-3)


def test_denm_closure_closes_the_lane_over_the_event_zone(roadworks_net):
    ref = lane_keeping_path(roadworks_net, ["approach", "works", "exit"], 0)
    denm = Denm(
        station_id=1001,
        station_type=StationType.ROAD_SIDE_UNIT,
        originating_station=1001,
        sequence_number=0,
        detection_time=0.0,
        reference_time=0.0,
        x=200.0,
        y=-1.75,
        latitude=0.0,
        longitude=0.0,
        cause=CauseCode.ROADWORKS,
        closed_lanes=("works_0",),
        event_extent=160.0,
    )
    b = denm_boundary(ref, roadworks_net, denm, taper=30.0)
    assert b.side == "right"
    ss = np.arange(0.0, 600.0, 1.0)
    x, y = ref.position(ss)
    d = boundary_offsets(x, y, ss, b)
    assert np.allclose(d[(ss >= 200) & (ss <= 360)], 1.75, atol=1e-6)  # the lane marking y = 0
    assert np.isclose(d[170], -1.75, atol=1e-6) and np.isclose(d[390], -1.75, atol=1e-6)
    assert np.all(np.isnan(d[ss < 169])) and np.all(np.isnan(d[ss > 391]))


@pytest.mark.zenoh
def test_map_updates_are_published_on_zenoh_in_order():
    ep = free_tcp_endpoint()
    keys = Keys("rw-test")
    got, done = [], threading.Event()
    with (
        open_session(ZenohSettings(listen=(ep,))) as pub_s,
        open_session(ZenohSettings(connect=(ep,))) as sub_s,
    ):

        def on(sample):
            got.append((str(sample.key_expr), bytes(sample.payload.to_bytes())))
            if len(got) == 3:
                done.set()

        sub = sub_s.declare_subscriber(keys.map_update(), on)
        publisher = MapUpdatePublisher(pub_s, keys, "json")
        import time

        time.sleep(0.3)  # let the subscription reach the publisher's session
        sent = [
            MapUpdate(v, "camera", 0.1 * v, (LaneBoundary("right", [0, 1], [v, v]),))
            for v in (1, 2, 3)
        ]
        for u in sent:
            publisher(u)
        assert done.wait(5.0)
        publisher.close()
        sub.undeclare()
    assert publisher.published == 3 and len(got) == 3
    assert all(k == "events/rw-test/map/update" for k, _ in got)
    assert [MapUpdate.decode(p, "json").version for _, p in got] == [1, 2, 3]
    assert MapUpdate.decode(got[2][1], "json").to_dict() == sent[2].to_dict()
