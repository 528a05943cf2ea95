"""V2X messages over real Zenoh in each V2X codec: the codec announced in the encoding, the
subscriber telling them apart, undecodable payloads dropped and counted."""

import time

import pytest
from test_v2x_uper import KNOWN

from cosim.zenoh_link import V2xPublisher
from planners.lane_follow import LaneFollowPlanner
from planners.server import PlannerServer
from v2x import codec_uper
from v2x.codec import encode
from v2x.messages import CauseCode, Cpm, Denm, StationType
from v2x.transport import ENCODINGS, Keys, ZenohSettings, free_tcp_endpoint, open_session
from v2x.v2x_subscriber import V2xSubscriber

pytestmark = [pytest.mark.zenoh]

DENM = Denm(
    station_id=1001,
    station_type=StationType.ROAD_SIDE_UNIT,
    originating_station=1001,
    sequence_number=3,
    detection_time=1.0,
    reference_time=2.0,
    x=5.0,
    y=6.0,
    latitude=48.0,
    longitude=11.0,
    cause=CauseCode.ROADWORKS,
)
CPM = Cpm(
    station_id=1001,
    station_type=StationType.ROAD_SIDE_UNIT,
    generation_time=2.0,
    x=5.0,
    y=6.0,
    latitude=48.0,
    longitude=11.0,
)


@pytest.fixture(scope="module")
def pair():
    ep = free_tcp_endpoint()
    a = open_session(ZenohSettings(listen=(ep,)))
    b = open_session(ZenohSettings(connect=(ep,)))
    time.sleep(0.3)  # the link comes up
    yield a, b
    b.close()
    a.close()


def wait_for(cond, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.01)
    return cond()


@pytest.mark.parametrize("codec", ["etsi-uper", "msgpack", "json"])
def test_each_codec_is_announced_and_read_by_its_announcement(pair, codec):
    a, b = pair
    keys = Keys(f"codec-{codec}")
    sub = V2xSubscriber(b, keys, expected="msgpack")  # expects msgpack, reads the announcement
    pub = V2xPublisher(a, keys, codec)
    try:
        time.sleep(0.2)
        for kind, m in (("cam", KNOWN), ("denm", DENM), ("cpm", CPM)):
            pub(kind, m.station_id, m)
        assert wait_for(lambda: sum(sub.received.values()) == 3)
        assert sub.codecs == {codec: 3} and sub.stats.dropped_malformed == 0
        cam = sub.latest[("cam", KNOWN.station_id)]
        assert cam.speed == pytest.approx(KNOWN.speed, abs=0.005)
        assert sub.latest[("denm", 1001)].cause is CauseCode.ROADWORKS
        assert pub.published == 3 and pub.encode_errors == 0
    finally:
        pub.close()
        sub.close()


def test_only_messages_someone_subscribes_to_are_encoded_and_put(pair):
    a, b = pair
    keys = Keys("monitored")
    pub = V2xPublisher(a, keys, "msgpack")
    other = DENM  # station 1001
    try:
        assert not pub.listened
        pub("cam", KNOWN.station_id, KNOWN)
        assert (pub.published, pub.unheard) == (0, 1)
        # a monitor of one station's CAMs: its messages are put, the others' are not
        got = []
        one = b.declare_subscriber(keys.v2x("cam", KNOWN.station_id), got.append)
        assert wait_for(lambda: pub.listened)
        pub("cam", KNOWN.station_id, KNOWN)
        pub("denm", other.station_id, other)
        assert (pub.published, pub.unheard) == (1, 2)
        assert wait_for(lambda: len(got) == 1)
        one.undeclare()
        assert wait_for(lambda: not pub.listened)
        pub("cam", KNOWN.station_id, KNOWN)
        assert (pub.published, pub.unheard) == (1, 3)
    finally:
        pub.close()


def test_undecodable_payloads_are_dropped_and_counted(pair):
    a, b = pair
    keys = Keys("hostile")
    sub = V2xSubscriber(b, keys, expected="etsi-uper")
    try:
        time.sleep(0.2)
        uper = ENCODINGS["etsi-uper"]
        a.put(keys.v2x("cam", 7), b"\x02\x02\x00\x00", encoding=uper)  # truncated
        a.put(keys.v2x("cam", 7), codec_uper.encode(DENM), encoding=uper)  # a DENM on a CAM key
        a.put(keys.v2x("cam", 7), encode(KNOWN, "msgpack"), encoding=uper)  # wrong announcement
        a.put(keys.v2x("cam", 7), codec_uper.encode(KNOWN))  # no announcement: the expected one
        a.put(keys.v2x("cam", 7), encode(KNOWN, "json"), encoding=ENCODINGS["json"])
        assert wait_for(lambda: sub.stats.dropped_malformed + sum(sub.received.values()) == 5)
        assert sub.stats.dropped_malformed == 3
        assert sub.codecs == {"etsi-uper": 1, "json": 1}
    finally:
        sub.close()


def test_planner_server_counts_v2x_in_its_malformed_counter(pair):
    a, b = pair
    keys = Keys("server-v2x")
    server = PlannerServer(b, keys, "EGO", LaneFollowPlanner(), v2x_codec="etsi-uper")
    try:
        time.sleep(0.2)
        a.put(keys.v2x("cam", 1), codec_uper.encode(KNOWN), encoding=ENCODINGS["etsi-uper"])
        a.put(keys.v2x("denm", 1), b"garbage", encoding=ENCODINGS["etsi-uper"])
        assert wait_for(
            lambda: server.stats.dropped_malformed == 1 and sum(server.v2x.received.values()) == 1
        )
    finally:
        server.close()
    assert server.stats.v2x_received == 1


@pytest.mark.slow
@pytest.mark.sumo
def test_a_run_publishes_uper_that_its_planner_processes_hear(tmp_path):
    """`cosim run --v2x-codec etsi-uper --pcap FILE`, end to end: the planner process (started
    with --v2x-codec) hears every message the run sent, and the capture holds one frame each."""
    from cosim.runner import run_scenario
    from cosim.scenario import load_scenario

    scen = load_scenario("roadworks").with_overrides(duration=2.0)
    run_dir, result, metrics = run_scenario(
        scen, tmp_path, v2x_codec="etsi-uper", pcap=tmp_path / "run.pcap"
    )
    sent = result.v2x["sent"]
    assert metrics["run"]["v2x"]["pcap_frames"] == sum(sent.values()) > 0
    assert metrics["run"]["v2x"]["published"] == sum(sent.values())
    assert metrics["run"]["v2x"]["publish_encode_errors"] == 0
    log = (run_dir / "planner-EGO.log").read_text()
    heard = ", ".join(f"{n} {k.upper()}" for k, n in sorted(sent.items()))
    assert f"V2X (etsi-uper): received {heard}" in log
    assert "dropped 0 malformed" in log


def test_the_cli_offers_every_v2x_codec():
    from cosim.cli import V2X_CODEC_CHOICES, build_parser
    from v2x.v2x_codec import V2X_CODECS

    assert V2X_CODEC_CHOICES == V2X_CODECS
    args = build_parser().parse_args(
        ["run", "roadworks", "--v2x-codec", "etsi-uper", "--pcap", "x.pcap"]
    )
    assert (args.v2x_codec, args.pcap) == ("etsi-uper", "x.pcap")
    args = build_parser().parse_args(
        ["planner", "serve", "--planner", "p", "--ego", "E", "--run", "r", "--v2x-codec", "json"]
    )
    assert args.v2x_codec == "json"
