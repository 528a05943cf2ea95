"""The V2X capture: GeoNetworking / BTP-B / pcap bytes checked field by field, and tshark reading
a short run's capture back to the values the run sent."""

import math
import shutil
import struct
import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.loop import CoSimulation
from cosim.scenario import load_scenario
from cosim.v2x_capture import CaptureError, V2xCapture
from v2x import codec_etsi as etsi
from v2x import geonet
from v2x.messages import Cam, Denm, StationType
from v2x.pcap import PcapWriter

TSHARK = shutil.which("tshark")
needs_tshark = pytest.mark.skipif(
    TSHARK is None, reason="tshark is not installed (Debian package `tshark`; .ci/run installs it)"
)


# -- bytes --------------------------------------------------------------------------------------


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(
    sid=st.integers(0, 2**32 - 1),
    st_type=st.sampled_from(StationType),
    t=st.floats(0.0, 1e6),
    lat=st.floats(-90.0, 90.0),
    lon=st.floats(-180.0, 180.0),
    speed=st.floats(0.0, 163.83),
    heading=st.floats(-math.pi, math.pi),
    payload=st.binary(max_size=300),
)
def test_shb_packet_fields(sid, st_type, t, lat, lon, speed, heading, payload):
    pv = geonet.PositionVector(sid, st_type, t, lat, lon, speed, heading)
    frame = geonet.ethernet_frame(sid, geonet.shb_packet("cam", payload, pv))
    dst, src, ethertype = frame[:6], frame[6:12], struct.unpack(">H", frame[12:14])[0]
    assert dst == b"\xff" * 6 and src == b"\x02\x00" + sid.to_bytes(4, "big")
    assert ethertype == 0x8947
    gn = frame[14:]
    version_nh, _, lifetime, rhl = gn[:4]
    assert version_nh == 0x11 and rhl == 1  # version 1, next header common header; one hop
    nh, ht, tc, flags, pl, mhl, _ = struct.unpack(">BBBBHBB", gn[4:12])
    assert nh >> 4 == 2 and ht == 0x50 and flags == 0x80 and mhl == 1  # BTP-B; TSB single hop
    assert pl == 4 + len(payload)
    addr, tst, la, lo, pai_speed, hd = struct.unpack(">8sIiiHH", gn[12:36])
    assert addr[0] >> 2 == int(st_type) & 0x1F and addr[2:] == src
    assert tst == round(t * 1000) % 2**32
    assert (la, lo) == (etsi.LATITUDE.encode(lat), etsi.LONGITUDE.encode(lon))
    assert pai_speed >> 15 == 1 and pai_speed & 0x7FFF == min(round(speed * 100), 16_383)
    assert hd == etsi.HEADING.encode(heading)
    btp = gn[40:]
    assert struct.unpack(">HH", btp[:4]) == (2001, 0) and btp[4:] == payload


def test_gbc_packet_has_the_destination_circle():
    pv = geonet.PositionVector(1001, StationType.ROAD_SIDE_UNIT, 5.0, 48.1, 11.5, mobile=False)
    gn = geonet.gbc_packet("denm", b"xyz", pv, 7, 48.2, 11.6, 480.4)
    assert gn[3] == 10 and gn[5] == 0x40  # hop limit 10; GBC, circle
    assert struct.unpack(">H", gn[12:14])[0] == 7
    la, lo, a, b, angle = struct.unpack(">iiHHH", gn[40:54])
    assert (la, lo, a, b, angle) == (482_000_000, 116_000_000, 480, 0, 0)
    assert struct.unpack(">HH", gn[56:60]) == (2002, 0) and gn[60:] == b"xyz"
    assert geonet.lifetime_code(60.0) == 60 << 2 | 1 and geonet.lifetime_code(1.0) == 20 << 2


def test_pcap_file_layout(tmp_path):
    path = tmp_path / "x.pcap"
    with PcapWriter(path) as w:
        w.write(1.25, b"\x01" * 60)
        w.write(3600.000001, b"\x02" * 70)
    data = path.read_bytes()
    magic, major, minor, _, _, snap, link = struct.unpack("<IHHiIII", data[:24])
    assert (magic, major, minor, snap, link) == (0xA1B2C3D4, 2, 4, 65_535, 1)
    assert struct.unpack("<IIII", data[24:40]) == (1, 250_000, 60, 60)
    assert struct.unpack("<IIII", data[100:116]) == (3600, 1, 70, 70)
    assert len(data) == 24 + 16 + 60 + 16 + 70


@pytest.mark.slow
def test_capture_is_renamed_only_when_the_run_ends(tmp_path):
    path = tmp_path / "run.pcap"
    with pytest.raises(RuntimeError):
        with V2xCapture(path):
            raise RuntimeError("the run failed")
    assert not path.exists() and not (tmp_path / "run.pcap.part").exists()
    with pytest.raises(CaptureError, match="cannot write"):
        V2xCapture(tmp_path / "missing" / "run.pcap")


# -- a run, read back by tshark ----------------------------------------------------------------


class Recorder:
    """The capture, and the list of what it was handed."""

    def __init__(self, capture):
        self.capture, self.sent = capture, []

    def __call__(self, t, kind, station, msg, lat, lon):
        self.sent.append((t, kind, station, msg))
        self.capture(t, kind, station, msg, lat, lon)


@pytest.fixture(
    scope="module", params=[("roadworks", 4.0), ("roundabout-platoon", 4.0)], ids=lambda p: p[0]
)
def captured_run(request, tmp_path_factory):
    name, duration = request.param
    path = tmp_path_factory.mktemp("pcap") / f"{name}.pcap"
    scen = load_scenario(name).with_overrides(duration=duration)
    with V2xCapture(path) as capture:
        rec = Recorder(capture)
        sim = CoSimulation(scen, v2x_tap=rec)
        capture.lane_count = lambda edge: len(sim.network.edge_lanes(edge))
        result = sim.run()
    return path, rec.sent, result, capture


def tshark_fields(path, *fields):
    out = subprocess.run(
        [
            TSHARK,
            "-r",
            str(path),
            "-T",
            "fields",
            "-E",
            "separator=|",
            "-E",
            "occurrence=f",
            *sum((["-e", f] for f in fields), []),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return [line.split("|") for line in out.stdout.splitlines()]


@pytest.mark.slow
@pytest.mark.sumo
def test_capture_has_a_frame_per_message(captured_run):
    path, sent, result, capture = captured_run
    assert capture.frames == len(sent) == sum(result.v2x["sent"].values()) > 0
    assert capture.encode_errors == 0


@pytest.mark.slow
@pytest.mark.sumo
@needs_tshark
def test_tshark_decodes_the_cams_and_denms_the_run_sent(captured_run):
    path, sent, result, _ = captured_run
    rows = tshark_fields(
        path,
        "frame.time_epoch",
        "btpb.dstport",
        "its.messageID",
        "its.stationID",
        "its.speedValue",
        "its.headingValue",
        "its.causeCode",
        "its.subCauseCode",
    )
    assert len(rows) == len(sent)
    cams = denms = 0
    for (t, kind, station, msg), (epoch, port, msg_id, sid, speed, heading, cause, sub) in zip(
        sent, rows
    ):
        assert float(epoch) == pytest.approx(t, abs=1e-6)
        assert int(port) == geonet.BTP_PORTS[kind]
        assert int(msg_id) == {"cam": 2, "denm": 1, "cpm": 14}[kind]
        assert int(sid) == station == msg.station_id
        if isinstance(msg, Cam):
            cams += 1
            assert int(speed) == etsi.SPEED_VALUE.encode(msg.speed)
            assert int(heading) == etsi.HEADING.encode(msg.heading)
            # and what Wireshark shows is the value the run had, within the resolution
            assert int(speed) / 100.0 == pytest.approx(msg.speed, abs=0.005 + 1e-9)
        elif isinstance(msg, Denm):
            denms += 1
            assert (int(cause), int(sub)) == (int(msg.cause), msg.sub_cause)
    cam_stations = {station for _, kind, station, _ in sent if kind == "cam"}
    assert cams > 0 and cam_stations == {int(r[3]) for r in rows if r[2] == "2"}
    if path.stem == "roadworks":
        assert denms == result.v2x["sent"]["denm"] > 0
        assert all(int(r[6]) == 3 for r in rows if r[2] == "1")  # roadworks
        # works_0, the right lane of two, is the second counted from the inside: bits "01"
        lanes = tshark_fields(path, "its.messageID", "its.drivingLaneStatus")
        assert {r[1] for r in lanes if r[0] == "1"} == {"40"}
    else:
        assert len(cam_stations) >= 3  # the platoon's egos and the connected cars


@pytest.mark.slow
@pytest.mark.sumo
@needs_tshark
def test_tshark_sees_no_malformed_frame(captured_run):
    path, *_ = captured_run
    out = subprocess.run(
        [TSHARK, "-r", str(path), "-Y", "_ws.malformed || _ws.expert.severity >= error"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert out.stdout.strip() == ""
