"""The etsi-uper codec: round trips, the ETSI integers of a known CAM, out-of-range values, hostile
payloads, and bits checked by hand against X.691."""

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_v2x_codec import cams, cpms, denms, slow, wild_cams

from v2x import codec_uper as uper
from v2x.codec import CodecError, quantize
from v2x.messages import (
    Cam,
    CamLowFrequency,
    CauseCode,
    Cpm,
    Denm,
    PathPoint,
    PerceivedObject,
    SensorInfo,
    SensorType,
    StationType,
    Termination,
)
from v2x.plan import ObjectClass
from v2x.v2x_codec import V2X_CODECS, codec_of_encoding, decode_message, encode_message

DEG = math.pi / 180.0

uper_cams = st.builds(dataclasses.replace, cams(), curvature=st.floats(-0.1021, 0.1021))
"""CAMs over the regular ranges (the curvature of TS 102 894-2 V1.3.1 ends at 0.1022 1/m)."""


def _angle_diff(a, b):
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def _same_or_nan(a, b):
    return (a != a and b != b) or a == b


# -- round trips --------------------------------------------------------------------------------


@pytest.mark.slow
@slow
@given(uper_cams)
def test_cam_round_trip(m):
    data = uper.encode(m)
    back = uper.decode(data, Cam, to_xy=lambda lat, lon: (m.x, m.y), t_ref=m.generation_time)
    q = quantize(m)  # the msgpack codec's quantisation: the same ETSI elements
    for name in (
        "station_id",
        "station_type",
        "latitude",
        "longitude",
        "pos_confidence",
        "heading",
        "heading_confidence",
        "speed",
        "speed_confidence",
        "drive_direction",
        "length",
        "width",
        "longitudinal_acceleration",
        "yaw_rate",
    ):
        assert _same_or_nan(getattr(back, name), getattr(q, name)), name
    assert (back.x, back.y) == (m.x, m.y)
    assert back.generation_time == pytest.approx(m.generation_time, abs=0.0005 + 1e-9)
    assert back.curvature == pytest.approx(m.curvature, abs=0.5e-4 + 1e-12)
    if m.low_frequency is None:
        assert back.low_frequency is None
    else:
        lf, qlf = back.low_frequency, q.low_frequency
        assert (lf.vehicle_role, lf.exterior_lights) == (qlf.vehicle_role, qlf.exterior_lights)
        assert lf.path_history == qlf.path_history
    assert uper.encode(back) == data
    assert vars(dataclasses.replace(back)) == vars(back)  # the fast constructor builds a Cam


@pytest.mark.slow
@slow
@given(denms())
def test_denm_round_trip(m):
    data = uper.encode(m)
    back = uper.decode(data, Denm)
    q = quantize(m)
    for name in (
        "station_id",
        "station_type",
        "originating_station",
        "sequence_number",
        "detection_time",
        "reference_time",
        "latitude",
        "longitude",
        "cause",
        "sub_cause",
        "validity_duration",
        "termination",
    ):
        assert getattr(back, name) == getattr(q, name), name
    # RelevanceDistance is a class: its bound covers the radius, the class below does not
    assert back.relevance_distance >= m.relevance_distance
    bounds = [0.0] + [b for b, _ in uper._RELEVANCE_CLASSES] + [math.inf]
    assert bounds[bounds.index(back.relevance_distance) - 1] <= m.relevance_distance
    assert math.isnan(back.x) and back.closed_lanes == () and back.event_extent == 0.0
    assert uper.encode(back) == data
    assert vars(dataclasses.replace(back)) == vars(back)


@pytest.mark.slow
@slow
@given(cpms(max_objects=6))
def test_cpm_round_trip(m):
    data = uper.encode(m)
    q = quantize(m)
    back = uper.decode(data, Cpm, to_xy=lambda lat, lon: (q.x, q.y))
    assert (back.station_id, back.generation_time) == (q.station_id, q.generation_time)
    assert (back.latitude, back.longitude) == (q.latitude, q.longitude)
    rsu = m.station_type == StationType.ROAD_SIDE_UNIT
    assert back.station_type == (StationType.ROAD_SIDE_UNIT if rsu else StationType.UNKNOWN)
    if not rsu:
        assert _angle_diff(back.heading, q.heading) < 1e-9
    assert len(back.sensors) == len(m.sensors) and len(back.objects) == len(m.objects)
    for s, qs, ms in zip(back.sensors, q.sensors, m.sensors):
        assert (s.sensor_id, s.sensor_type) == (qs.sensor_id, qs.sensor_type)
        assert s.x == pytest.approx(qs.x, abs=1e-6) or abs(s.x - q.x) >= 327.66
        assert s.range == pytest.approx(min(ms.range, 409.5), abs=0.05 + 1e-9)
        if ms.fov < 2 * math.pi - 1e-9:
            assert s.fov == pytest.approx(
                ms.fov % (2 * math.pi), abs=0.11 * DEG
            ) or s.fov == pytest.approx(2 * math.pi, abs=0.11 * DEG)
            assert (
                _angle_diff(s.heading, ms.heading) < 0.11 * DEG or ms.fov > 2 * math.pi - 0.2 * DEG
            )
    for o, qo in zip(back.objects, q.objects):
        assert (o.object_id, o.classification) == (qo.object_id, qo.classification)
        assert o.measurement_delta_time == qo.measurement_delta_time
        assert (o.x, o.y) == pytest.approx((qo.x, qo.y), abs=1e-6)
        assert (o.vx, o.vy, o.ax, o.ay) == (qo.vx, qo.vy, qo.ax, qo.ay)
        assert _angle_diff(o.heading, qo.heading) <= 0.05 * DEG + 1e-9
        for got, want in ((o.length, qo.length), (o.width, qo.width)):
            if want == 0.0:
                assert got == 0.0
            else:
                assert got == pytest.approx(min(max(want, 0.1), 25.5), abs=0.05 + 1e-9)
        for var, want in zip(o.pos_cov[:2], qo.pos_cov[:2]):
            sigma = math.sqrt(want)
            if 0.01 < 1.96 * sigma < 40.9:  # the confidence's regular range
                assert math.sqrt(var) == pytest.approx(sigma, abs=0.006)
    assert uper.encode(back) == data


def _sensor_cpm(heading: float, fov: float) -> Cpm:
    sensor = SensorInfo(0, SensorType.UNDEFINED, 0.0, 0.0, 100.0, heading, fov)
    return Cpm(0, StationType.UNKNOWN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, (sensor,), ())


@pytest.mark.parametrize("heading", [-3.1, -2.0, 0.0, 2.0, 3.14159])
@pytest.mark.parametrize(
    "fov", [0.0, 1e-3, 1.0, math.pi, 6.28, 6.28125, 6.282389011963573, 6.2831, 2 * math.pi]
)
def test_a_sensor_s_opening_angle_keeps_its_span(heading, fov):
    """The span is the fov in 0.1 deg, the full circle from 359.9 deg on, and the decoded
    sensor encodes to the same bytes. (Hypothesis found a fov of 359.96 deg that decoded as 0
    and one of 359.89 deg that did not encode back the same.)"""
    data = uper.encode(_sensor_cpm(heading, fov))
    (s,) = uper.decode(data, Cpm, to_xy=lambda lat, lon: (0.0, 0.0)).sensors
    if round(math.degrees(fov) * 10.0) >= 3599:
        assert s.fov == 2 * math.pi
    else:
        assert s.fov == pytest.approx(fov, abs=0.05 * DEG + 1e-12)
        assert fov < 0.1 * DEG or _angle_diff(s.heading, heading) < 0.1 * DEG
    assert uper.encode(_sensor_cpm(s.heading, s.fov)) == data


@pytest.mark.slow
@slow
@given(wild_cams)
def test_any_float_encodes_and_reencodes_identically(m):
    """Beyond every range (infinities, huge values) a CAM still encodes, without raising."""
    m = dataclasses.replace(m, curvature=m.curvature if m.curvature == m.curvature else 0.0)
    data = uper.encode(m)
    back = uper.decode(data, Cam)
    assert uper.encode(back) == data


# -- a known CAM --------------------------------------------------------------------------------

KNOWN = Cam(
    station_id=4242,
    station_type=StationType.PASSENGER_CAR,
    generation_time=100.25,
    x=10.0,
    y=20.0,
    latitude=52.520008,
    longitude=13.404954,
    pos_confidence=0.42,
    heading=math.radians(30.0),
    heading_confidence=math.radians(0.5),
    speed=13.89,
    speed_confidence=0.05,
    length=4.61,
    width=1.84,
    longitudinal_acceleration=-2.34,
    curvature=0.0123,
    yaw_rate=math.radians(-4.56),
    low_frequency=CamLowFrequency(
        exterior_lights=0b101, path_history=(PathPoint(dx=-5.0, dy=-8.0, dt=0.7),)
    ),
)
"""A vehicle 30 deg left of east (heading 60 deg from north), braking in a left bend."""


def test_known_cam_has_the_etsi_integers():
    data = uper.encode(KNOWN)
    # ItsPduHeader by hand: protocolVersion 2 and messageID 2 (8 bits each, INTEGER (0..255)),
    # stationID in 32 bits (INTEGER (0..4294967295)), then generationDeltaTime in 16 bits
    assert data[:8] == bytes([2, 2]) + (4242).to_bytes(4, "big") + (100_250).to_bytes(4, "big")[2:]
    v = uper.spec().decode("CAM", data)
    params = v["cam"]["camParameters"]
    assert v["cam"]["generationDeltaTime"] == 100_250 % 65_536
    pos = params["basicContainer"]["referencePosition"]
    assert (pos["latitude"], pos["longitude"]) == (525_200_080, 134_049_540)
    assert pos["positionConfidenceEllipse"]["semiMajorConfidence"] == 42
    assert pos["altitude"] == {"altitudeValue": 800_001, "altitudeConfidence": "unavailable"}
    kind, hf = params["highFrequencyContainer"]
    assert kind == "basicVehicleContainerHighFrequency"
    assert hf["heading"] == {"headingValue": 600, "headingConfidence": 5}
    assert hf["speed"] == {"speedValue": 1389, "speedConfidence": 5}
    assert hf["vehicleLength"]["vehicleLengthValue"] == 46
    assert hf["vehicleWidth"] == 18
    assert hf["longitudinalAcceleration"]["longitudinalAccelerationValue"] == -23
    assert hf["curvature"]["curvatureValue"] == 123
    assert hf["yawRate"]["yawRateValue"] == -456
    _, lf = params["lowFrequencyContainer"]
    assert lf["exteriorLights"] == (bytes([0b1010_0000]), 8)  # lowBeam (bit 0), leftTurn (bit 2)
    assert lf["pathHistory"][0]["pathDeltaTime"] == 70


def test_known_cam_decodes_within_each_fields_resolution():
    back = uper.decode(uper.encode(KNOWN), Cam, t_ref=101.0)
    assert back.generation_time == 100.25
    assert back.latitude == pytest.approx(KNOWN.latitude, abs=0.5e-7)
    assert back.longitude == pytest.approx(KNOWN.longitude, abs=0.5e-7)
    assert back.pos_confidence == pytest.approx(KNOWN.pos_confidence, abs=0.005)
    assert _angle_diff(back.heading, KNOWN.heading) <= 0.05 * DEG
    assert back.speed == pytest.approx(KNOWN.speed, abs=0.005)
    assert back.length == pytest.approx(KNOWN.length, abs=0.05)
    assert back.width == pytest.approx(KNOWN.width, abs=0.05)
    assert back.longitudinal_acceleration == pytest.approx(-2.34, abs=0.05)
    assert back.curvature == pytest.approx(0.0123, abs=0.5e-4)
    assert back.yaw_rate == pytest.approx(KNOWN.yaw_rate, abs=0.005 * DEG)
    (p,) = back.low_frequency.path_history
    assert (p.dx, p.dy, p.dt) == pytest.approx((-5.0, -8.0, 0.7), abs=0.012)
    assert back.low_frequency.exterior_lights == 0b101


def test_generation_time_is_the_one_nearest_the_reference_time():
    m = dataclasses.replace(KNOWN, generation_time=200.0)  # 200000 ms = 3 * 65536 + 3392
    data = uper.encode(m)
    assert uper.decode(data, t_ref=199.0).generation_time == 200.0
    assert uper.decode(data, t_ref=230.0).generation_time == 200.0
    assert uper.decode(data, t_ref=240.0).generation_time == pytest.approx(265.536)
    assert uper.decode(data).generation_time == pytest.approx(3.392)


# -- out of range and unavailable ----------------------------------------------------------------


@pytest.mark.parametrize(
    "field, value, path, code",
    [
        ("speed", math.nan, ("speed", "speedValue"), 16_383),
        ("speed", 1e9, ("speed", "speedValue"), 16_382),
        ("heading", math.nan, ("heading", "headingValue"), 3601),
        ("length", 1e6, ("vehicleLength", "vehicleLengthValue"), 1022),
        ("width", math.inf, ("vehicleWidth",), 61),
        ("curvature", 1.0, ("curvature", "curvatureValue"), 1022),
        ("curvature", -1.0, ("curvature", "curvatureValue"), -1023),
        ("curvature", math.nan, ("curvature", "curvatureValue"), 1023),
        (
            "longitudinal_acceleration",
            -99.0,
            ("longitudinalAcceleration", "longitudinalAccelerationValue"),
            -160,
        ),
        ("yaw_rate", math.nan, ("yawRate", "yawRateValue"), 32_767),
    ],
)
def test_values_beyond_range_take_the_standards_codes(field, value, path, code):
    data = uper.encode(dataclasses.replace(KNOWN, **{field: value}))
    hf = uper.spec().decode("CAM", data)["cam"]["camParameters"]["highFrequencyContainer"][1]
    for key in path:
        hf = hf[key]
    assert hf == code
    back = uper.decode(data)
    if code in (16_383, 3601, 1023, 32_767):
        assert math.isnan(getattr(back, field))


def test_identifiers_out_of_range_are_refused_with_the_field_named():
    with pytest.raises(CodecError, match="station_id"):
        uper.encode(dataclasses.replace(KNOWN, station_id=2**32))
    with pytest.raises(TypeError):
        uper.encode("not a message")


# -- hostile payloads ---------------------------------------------------------------------------


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_raise_only_codec_error(data):
    try:
        uper.decode(data)
    except CodecError:
        pass


def test_every_truncation_of_a_cam_is_refused():
    data = uper.encode(KNOWN)
    for n in range(len(data)):
        with pytest.raises(CodecError):
            uper.decode(data[:n])


def test_header_checks():
    data = bytearray(uper.encode(KNOWN))
    with pytest.raises(CodecError, match="expected a Denm"):
        uper.decode(bytes(data), Denm)
    data[0] = 1  # protocolVersion 1: a CAM of EN 302 637-2 V1.3.2
    with pytest.raises(CodecError, match="protocolVersion 1"):
        uper.decode(bytes(data))
    data[0], data[1] = 2, 4  # a SPATEM
    with pytest.raises(CodecError, match="messageID 4"):
        uper.decode(bytes(data))
    with pytest.raises(CodecError, match="bytes"):
        uper.decode("text")


# -- CPM details --------------------------------------------------------------------------------


def test_object_class_vehicle_subclass_is_encoded_in_four_bits():
    """ObjectClass.vehicleSubClass: TrafficParticipantType (unknown|passengerCar..tram|
    agricultural) is PER-encoded in 0..14: extension bit 0, choice index 00, value in 4 bits."""
    s = uper.spec()
    assert s.encode("ObjectClass", ("vehicleSubClass", 5)) == bytes([0b0000_1010])
    assert s.encode("ObjectClass", ("vehicleSubClass", 14)) == bytes([0b0001_1100])
    assert s.encode("ObjectClass", ("otherSubClass", 1)) == bytes([0b0110_0000, 0b0010_0000])


def test_cpm_wraps_its_containers_as_open_types():
    """WrappedCpmContainer: containerId in 4 bits (1..16), containerData an open type (a length
    octet, then the container's own complete encoding)."""
    m = Cpm(
        station_id=7,
        station_type=StationType.ROAD_SIDE_UNIT,
        generation_time=1.0,
        x=0.0,
        y=0.0,
        latitude=48.0,
        longitude=11.0,
        sensors=(SensorInfo(1, SensorType.LIDAR, 0.0, 0.0, 50.0, 0.0, 2 * math.pi),),
        objects=(
            PerceivedObject(3, 0.0, 5.0, 0.0, 1.0, 0.0, classification=ObjectClass.PEDESTRIAN),
        ),
    )
    v = uper.spec().decode("CollectivePerceptionMessage", uper.encode(m))
    ids = [c["containerId"] for c in v["payload"]["cpmContainers"]]
    assert ids == [2, 3, 5]
    poc = uper.spec().decode(
        "PerceivedObjectContainer", v["payload"]["cpmContainers"][2]["containerData"]
    )
    (obj,) = poc["perceivedObjects"]
    assert obj["position"]["xCoordinate"]["value"] == 500
    assert obj["classification"][0]["objectClass"] == ("vruSubClass", ("pedestrian", 1))


# -- the V2X codec switch -----------------------------------------------------------------------


@pytest.mark.parametrize("codec", V2X_CODECS)
def test_every_v2x_codec_carries_every_message(codec):
    denm = Denm(
        station_id=9,
        station_type=StationType.ROAD_SIDE_UNIT,
        originating_station=9,
        sequence_number=1,
        detection_time=2.0,
        reference_time=2.0,
        x=0.0,
        y=0.0,
        latitude=48.0,
        longitude=11.0,
        cause=CauseCode.ROADWORKS,
        termination=Termination.IS_CANCELLATION,
    )
    for m in (KNOWN, denm):
        back = decode_message(encode_message(m, codec), codec, type(m))
        assert back.station_id == m.station_id
    from v2x.transport import ENCODINGS

    assert codec_of_encoding(ENCODINGS[codec]) == codec
    with pytest.raises(ValueError, match="etsi-uper"):
        encode_message(KNOWN, "asn1")


# -- messages of other stacks: optional parts this codec does not write --------------------------


def test_a_cam_with_optional_containers_of_another_stack_decodes():
    s = uper.spec()
    v = s.decode("CAM", uper.encode(KNOWN))
    params = v["cam"]["camParameters"]
    hf = params["highFrequencyContainer"][1]
    hf["accelerationControl"] = (bytes([0b1000_0000]), 7)  # brake pedal
    hf["lateralAcceleration"] = {
        "lateralAccelerationValue": -3,
        "lateralAccelerationConfidence": 102,
    }
    hf["steeringWheelAngle"] = {"steeringWheelAngleValue": 12, "steeringWheelAngleConfidence": 127}
    params["specialVehicleContainer"] = (
        "emergencyContainer",
        {
            "lightBarSirenInUse": (bytes([0b1100_0000]), 2),
            "incidentIndication": {"causeCode": 2, "subCauseCode": 0},
        },
    )
    back = uper.decode(s.encode("CAM", v), Cam)
    assert back.speed == pytest.approx(KNOWN.speed, abs=0.005)
    assert back.station_id == KNOWN.station_id
    # a roadside unit's CAM has no vehicle high-frequency container: refused, by name
    params["highFrequencyContainer"] = ("rsuContainerHighFrequency", {})
    with pytest.raises(CodecError, match="rsuContainerHighFrequency"):
        uper.decode(s.encode("CAM", v))


def test_a_cpm_with_a_container_this_codec_does_not_read_skips_it():
    s = uper.spec()
    m = Cpm(
        station_id=7,
        station_type=StationType.PASSENGER_CAR,
        generation_time=1.0,
        x=0.0,
        y=0.0,
        latitude=48.0,
        longitude=11.0,
        objects=(PerceivedObject(3, 0.0, 5.0, 0.0, 1.0, 0.0),),
    )
    v = s.decode("CollectivePerceptionMessage", uper.encode(m))
    # a perception region container (id 4) is an open type: skipped whole by its length
    v["payload"]["cpmContainers"].insert(1, {"containerId": 4, "containerData": b"\x5a" * 9})
    back = uper.decode(
        s.encode("CollectivePerceptionMessage", v), Cpm, to_xy=lambda lat, lon: (0.0, 0.0)
    )
    assert [o.object_id for o in back.objects] == [3]
    assert back.objects[0].x == pytest.approx(5.0)


def test_closed_lanes_are_counted_from_the_inside_border():
    """SUMO's lane 0 is the outermost; DrivingLaneStatus' bit 0 the innermost lane."""
    counts = {"works": 2, "wide": 4}.get
    assert uper.driving_lane_status(("works_0",), counts) == (bytes([0b0100_0000]), 2)
    assert uper.driving_lane_status(("works_1",), counts) == (bytes([0b1000_0000]), 2)
    assert uper.driving_lane_status(("wide_0", "wide_3"), counts) == (bytes([0b1001_0000]), 4)
    # without the lane count, or for a lane that is not there, nothing rather than a wrong lane
    assert uper.driving_lane_status(("works_0",), None) is None
    assert uper.driving_lane_status(("works_2",), counts) is None
    assert uper.driving_lane_status(("nowhere_0",), counts) is None
    assert uper.driving_lane_status(("works",), counts) is None
    denm = Denm(
        station_id=9,
        station_type=StationType.ROAD_SIDE_UNIT,
        originating_station=9,
        sequence_number=1,
        detection_time=2.0,
        reference_time=2.0,
        x=0.0,
        y=0.0,
        latitude=48.0,
        longitude=11.0,
        closed_lanes=("works_0",),
    )
    v = uper.spec().decode("DENM", uper.encode(denm, lane_count=counts))
    assert v["denm"]["alacarte"]["roadWorks"]["closedLanes"]["drivingLaneStatus"] == (b"\x40", 2)
    assert "alacarte" not in uper.spec().decode("DENM", uper.encode(denm))["denm"]
