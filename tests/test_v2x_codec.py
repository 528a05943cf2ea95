"""The V2X / planning-seam codecs: round trips, ETSI wire integers, and hostile input."""

import dataclasses
import json
import math

import msgspec
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from v2x import codec_etsi as etsi
from v2x.codec import (
    CODECS,
    MAX_PAYLOAD,
    CodecError,
    WireVersionError,
    decode,
    encode,
    json_schema,
    quantize,
)
from v2x.messages import (
    Cam,
    CamLowFrequency,
    CauseCode,
    Cpm,
    Delivery,
    Denm,
    DriveDirection,
    PathPoint,
    PerceivedObject,
    PlatoonRole,
    SensorInfo,
    SensorType,
    StationType,
    Termination,
)
from v2x.plan import (
    WIRE_VERSION,
    Crossing,
    EgoState,
    ObjectClass,
    ObjectState,
    PlannerCycle,
    PlanRequest,
    ReferenceWindow,
    Trajectory,
    TrajectoryStatus,
)

codecs = pytest.mark.parametrize("codec", CODECS)
slow = settings(
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large], deadline=None
)

DEG = math.pi / 180.0
"""Radians per degree."""

# -- strategies ---------------------------------------------------------------------------------

angles = st.floats(-math.pi, math.pi, exclude_max=True)
"""Mathematical yaw over all of [-pi, pi) [rad]."""
station_ids = st.integers(0, 2**32 - 1)
station_types = st.sampled_from(StationType)
sim_times = st.floats(0.0, 1e6)
"""Simulation time [s] (11.6 days)."""
net = st.floats(-1e5, 1e5)
"""Net-frame coordinate [m]."""
latitudes = st.floats(-90.0, 90.0)
longitudes = st.floats(-180.0, 180.0)


@st.composite
def path_histories(draw, max_points=40):
    """A walk into the past: steps of up to 50 m, 20 ms .. 5 s apart."""
    x = y = t = 0.0
    points = []
    for _ in range(draw(st.integers(0, max_points))):
        x += draw(st.floats(-50.0, 50.0))
        y += draw(st.floats(-50.0, 50.0))
        t += draw(st.floats(0.02, 5.0))
        points.append(PathPoint(dx=x, dy=y, dt=t))
    return tuple(points)


low_frequencies = st.builds(
    CamLowFrequency,
    vehicle_role=st.integers(0, 15),
    exterior_lights=st.integers(0, 255),
    path_history=path_histories(),
    platoon_role=st.sampled_from(PlatoonRole),
)


def cams(latitude=latitudes, low_frequency=st.none() | low_frequencies):
    """CAMs over the elements' whole regular ranges."""
    return st.builds(
        Cam,
        station_id=station_ids,
        station_type=station_types,
        generation_time=sim_times,
        x=net,
        y=net,
        latitude=latitude,
        longitude=longitudes,
        pos_confidence=st.floats(0.0, 40.93),
        heading=angles,
        heading_confidence=st.floats(0.1 * DEG, 12.5 * DEG),
        speed=st.floats(0.0, 80.0),
        speed_confidence=st.floats(0.01, 1.25),
        drive_direction=st.sampled_from(DriveDirection),
        length=st.floats(0.1, 102.1),
        width=st.floats(0.1, 6.0),
        longitudinal_acceleration=st.floats(-15.9, 15.9),
        curvature=st.floats(-1.0, 1.0),
        yaw_rate=st.floats(-327.65 * DEG, 327.65 * DEG),
        low_frequency=low_frequency,
    )


wild = st.floats(allow_nan=False)
"""Any float but NaN, infinities included: beyond every element's range."""
wild_cams = st.builds(
    Cam,
    station_id=station_ids,
    station_type=station_types,
    generation_time=wild,
    x=wild,
    y=wild,
    latitude=wild,
    longitude=wild,
    pos_confidence=wild,
    heading=wild,
    heading_confidence=wild,
    speed=wild,
    speed_confidence=wild,
    length=wild,
    width=wild,
    longitudinal_acceleration=wild,
    curvature=wild,
    yaw_rate=wild,
    low_frequency=st.none() | low_frequencies,
)
"""CAMs with values beyond every range: the codec saturates them (or sends unavailable)."""

sensors = st.builds(
    SensorInfo,
    sensor_id=st.integers(0, 255),
    sensor_type=st.sampled_from(SensorType),
    x=net,
    y=net,
    range=st.floats(0.0, 1000.0),
    heading=angles,
    fov=st.floats(0.0, 2 * math.pi),
)


@st.composite
def cpms(draw, max_objects=20):
    x0, y0 = draw(net), draw(net)
    near = st.floats(-1300.0, 1300.0)
    objects = [
        PerceivedObject(
            object_id=draw(st.integers(0, 65_535)),
            measurement_delta_time=draw(st.floats(-2.048, 2.047)),
            x=x0 + draw(near),
            y=y0 + draw(near),
            vx=draw(st.floats(-80.0, 80.0)),
            vy=draw(st.floats(-80.0, 80.0)),
            ax=draw(st.floats(-15.9, 15.9)),
            ay=draw(st.floats(-15.9, 15.9)),
            heading=draw(angles),
            length=draw(st.floats(0.0, 102.3)),
            width=draw(st.floats(0.0, 102.3)),
            classification=draw(st.sampled_from(ObjectClass)),
            pos_cov=(
                draw(st.floats(0.0, 100.0)),
                draw(st.floats(0.0, 100.0)),
                draw(st.floats(-50.0, 50.0)),
            ),
        )
        for _ in range(draw(st.integers(0, max_objects)))
    ]
    sensor_list = [
        dataclasses.replace(s, x=x0 + draw(near), y=y0 + draw(near))
        for s in draw(st.lists(sensors, max_size=4))
    ]
    return Cpm(
        station_id=draw(station_ids),
        station_type=draw(station_types),
        generation_time=draw(sim_times),
        x=x0,
        y=y0,
        latitude=draw(latitudes),
        longitude=draw(longitudes),
        heading=draw(angles),
        sensors=tuple(sensor_list),
        objects=tuple(objects),
    )


def denms(termination=st.sampled_from(Termination)):
    return st.builds(
        Denm,
        station_id=station_ids,
        station_type=station_types,
        originating_station=station_ids,
        sequence_number=st.integers(0, 65_535),
        detection_time=sim_times,
        reference_time=sim_times,
        x=net,
        y=net,
        latitude=latitudes,
        longitude=longitudes,
        cause=st.sampled_from(CauseCode),
        sub_cause=st.integers(0, 255),
        relevance_distance=st.floats(0.0, 65_535.0),
        validity_duration=st.floats(0.0, 86_400.0),
        termination=termination,
        closed_lanes=st.lists(st.text(max_size=12), max_size=4).map(tuple),
        event_extent=st.floats(0.0, 5000.0),
    )


messages = st.one_of(cams(), cpms(max_objects=3), denms())

f64 = st.floats(allow_nan=False)
"""A float64 of the planning seam: any value, infinities included (NaN: tested apart)."""


def f64_arrays(n):
    return hnp.arrays(np.float64, n, elements=f64)


@st.composite
def reference_windows(draw, max_samples=100):
    n = draw(st.integers(2, max_samples))
    names = ("s", "x", "y", "heading", "curvature", "b_left", "b_right", "speed_limit")
    crossings = draw(st.lists(crossings_st(), max_size=2))
    return ReferenceWindow(
        **{k: draw(f64_arrays(n)) for k in names}, route_length=draw(f64), crossings=crossings
    )


@st.composite
def crossings_st(draw):
    n = draw(st.integers(3, 8))
    a, b = sorted(draw(st.tuples(f64, f64)))
    return Crossing(s_in=a, s_out=b, x=draw(f64_arrays(n)), y=draw(f64_arrays(n)))


ego_states = st.builds(EgoState, **{f.name: f64 for f in dataclasses.fields(EgoState)})
object_states = st.builds(
    ObjectState,
    id=st.text(max_size=10),
    cls=st.sampled_from(ObjectClass),
    x=f64,
    y=f64,
    heading=f64,
    speed=f64,
    accel=f64,
    length=f64,
    width=f64,
    pos_var=f64,
)
deliveries = st.builds(Delivery, message=messages, sender=station_ids, t_sent=f64, t_received=f64)
plan_requests = st.builds(
    PlanRequest,
    run=st.text(max_size=20),
    ego_id=st.text(max_size=10),
    seq=st.integers(0, 2**63 - 1),
    t=f64,
    ego=ego_states,
    target_speed=f64,
    reference=reference_windows(),
    objects=st.lists(object_states, max_size=40).map(tuple),
    map_version=st.integers(0, 2**63 - 1),
    friction=f64,
    v2x=st.lists(deliveries, max_size=4).map(tuple),
)


counts = st.dictionaries(st.text(max_size=8), st.integers(-(2**63), 2**63 - 1), max_size=3)
cycles = st.none() | st.builds(
    PlannerCycle,
    events=st.lists(st.text(max_size=12), max_size=4).map(tuple),
    solver_times=st.lists(f64, max_size=4).map(tuple),
    statuses=counts,
    chosen=counts,
)


@st.composite
def trajectories(draw, max_samples=60):
    n = draw(st.integers(0, max_samples))
    names = ("t", "x", "y", "heading", "speed", "accel", "curvature")
    controls = draw(st.dictionaries(st.text(max_size=8), f64_arrays(n), max_size=3))
    return Trajectory(
        **{k: draw(f64_arrays(n)) for k in names},
        controls=controls,
        planner_id=draw(st.text(max_size=10)),
        solve_time=draw(f64),
        status=draw(st.sampled_from(TrajectoryStatus)),
        ego_id=draw(st.text(max_size=10)),
        seq=draw(st.integers(-1, 2**63 - 1)),
        cycle=draw(cycles),
    )


# -- comparisons --------------------------------------------------------------------------------


def assert_frozen_array_equal(a, b):
    assert isinstance(a, np.ndarray) and a.dtype == np.float64 and not a.flags.writeable
    assert np.array_equal(a, b, equal_nan=True)


def assert_same_request(a: PlanRequest, b: PlanRequest):
    """PlanRequest has no __eq__ (it holds arrays): every field, arrays exactly."""
    for name in (
        "run",
        "ego_id",
        "seq",
        "t",
        "ego",
        "target_speed",
        "objects",
        "map_version",
        "friction",
        "v2x",
        "version",
    ):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("s", "x", "y", "heading", "curvature", "b_left", "b_right", "speed_limit"):
        assert_frozen_array_equal(getattr(a.reference, name), getattr(b.reference, name))
    assert a.reference.route_length == b.reference.route_length
    assert len(a.reference.crossings) == len(b.reference.crossings)
    for ca, cb in zip(a.reference.crossings, b.reference.crossings):
        assert (ca.s_in, ca.s_out) == (cb.s_in, cb.s_out)
        assert_frozen_array_equal(ca.x, cb.x)
        assert_frozen_array_equal(ca.y, cb.y)


def assert_same_trajectory(a: Trajectory, b: Trajectory):
    for name in ("planner_id", "solve_time", "status", "ego_id", "seq", "version"):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("t", "x", "y", "heading", "speed", "accel", "curvature"):
        assert_frozen_array_equal(getattr(a, name), getattr(b, name))
    assert list(a.controls) == list(b.controls)
    for k in a.controls:
        assert_frozen_array_equal(a.controls[k], b.controls[k])
    assert (a.cycle is None) == (b.cycle is None)
    if a.cycle is not None:
        assert a.cycle.events == b.cycle.events
        assert a.cycle.statuses == b.cycle.statuses and a.cycle.chosen == b.cycle.chosen
        assert np.array_equal(a.cycle.solver_times, b.cycle.solver_times, equal_nan=True)


def assert_round_trip(m, codec):
    """decode(encode(m)) is quantize(m), exactly, and re-encodes to the same bytes."""
    data = encode(m, codec)
    back = decode(data, codec, expect=type(m))
    assert back == quantize(m)
    assert encode(back, codec) == data
    # the decoder's fast constructors build the same objects as the dataclasses' __init__
    assert vars(dataclasses.replace(back)) == vars(back)
    return back


def angle_diff(a, b):
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


# -- ETSI elements ------------------------------------------------------------------------------

QUANTITIES = [
    q for q in vars(etsi).values() if isinstance(q, (etsi.Quantity, etsi.HeadingQuantity))
]


@pytest.mark.slow
@pytest.mark.parametrize("q", QUANTITIES, ids=lambda q: q.name)
@given(data=st.data())
def test_every_code_of_an_element_survives_decode_then_encode(q, data):
    n = data.draw(st.integers(q.min_code, q.max_code))
    assume(n != 3600 or not isinstance(q, etsi.HeadingQuantity))  # 3600 is north again
    si = q.decode(n)
    assert (math.isnan(si) and n == q.unavailable) or q.encode(si) == n


@pytest.mark.parametrize(
    "q", [q for q in QUANTITIES if isinstance(q, etsi.Quantity)], ids=lambda q: q.name
)
def test_range_limits_and_outofrange_codes_survive_decode_then_encode(q):
    for n in {q.lo, q.hi, q.below, q.above, q.lo + 1, q.hi - 1}:
        assert q.encode(q.decode(n)) == n
    assert q.encode(-math.inf) == q.below and q.encode(math.inf) == q.above


@pytest.mark.parametrize(
    "q", [q for q in QUANTITIES if q.unavailable is not None], ids=lambda q: q.name
)
def test_nan_is_unavailable(q):
    assert q.encode(math.nan) == q.unavailable
    assert math.isnan(q.decode(q.unavailable))


def test_nan_without_unavailable_is_refused():
    with pytest.raises(CodecError, match="TimestampIts"):
        etsi.TIMESTAMP_ITS.encode(math.nan)


@pytest.mark.parametrize(
    "psi, code",
    [
        (0.0, 900),
        (math.pi / 2, 0),
        (-math.pi / 2, 1800),
        (math.pi, 2700),
        (-math.pi, 2700),
        (math.pi / 4, 450),
        (3 * math.pi / 4, 3150),
        (-1e-9, 900),
    ],
)
def test_heading_is_tenths_of_a_degree_from_north_clockwise(psi, code):
    assert etsi.HEADING.encode(psi) == code
    assert angle_diff(etsi.HEADING.decode(code), psi) < 1e-8


@given(angles)
def test_decoded_heading_is_within_half_a_tenth_of_a_degree_and_in_range(psi):
    back = etsi.HEADING.decode(etsi.HEADING.encode(psi))
    assert -math.pi <= back < math.pi
    assert angle_diff(back, psi) <= 0.05 * DEG + 1e-12


@pytest.mark.parametrize(
    "q, si, code",
    [
        (etsi.SPEED_VALUE, 200.0, 16_382),
        (etsi.SPEED_VALUE, 163.81, 16_381),
        (etsi.SPEED_VALUE, -1.0, 0),
        (etsi.SPEED_VALUE, math.inf, 16_382),
        (etsi.ACCELERATION_VALUE, 30.0, 160),
        (etsi.ACCELERATION_VALUE, -30.0, -160),
        (etsi.VEHICLE_WIDTH, 0.0, 1),
        (etsi.VEHICLE_WIDTH, 7.0, 61),
        (etsi.VEHICLE_LENGTH_VALUE, 150.0, 1022),
        (etsi.YAW_RATE_VALUE, 10.0, 32_766),
        (etsi.CURVATURE_VALUE, 2.0, 30_000),
        (etsi.LATITUDE, 91.0, 900_000_000),
        (etsi.HEADING_CONFIDENCE, 0.0, 1),
        (etsi.HEADING_CONFIDENCE, 1.0, 126),
        (etsi.SEMI_AXIS_LENGTH, 100.0, 4094),
        (etsi.TIMESTAMP_ITS, -5.0, 0),
    ],
)
def test_values_beyond_a_range_take_the_outofrange_code_or_saturate(q, si, code):
    assert q.encode(si) == code


# -- CAM ----------------------------------------------------------------------------------------

MUNICH = dict(latitude=48.1351253, longitude=11.5819805)


@codecs
def test_known_cam_has_the_etsi_integers_and_decodes_back(codec):
    cam = Cam(
        station_id=4711,
        station_type=StationType.PASSENGER_CAR,
        generation_time=65.6,
        x=120.25,
        y=-3.5,
        heading=0.0,
        speed=8.3,
        **MUNICH,
    )
    data = encode(cam, codec)
    w = msgspec.json.decode(encode(cam, "json"))
    assert w["type"] == "cam" and w["version"] == WIRE_VERSION
    assert w["heading_value"] == 900  # east
    assert w["speed_value"] == 830
    assert w["latitude"] == 481_351_253 and w["longitude"] == 115_819_805
    assert w["generation_time_ms"] == 65_600 and w["generation_delta_time"] == 65_600 - 65_536
    assert w["vehicle_length_value"] == 45 and w["vehicle_width"] == 18
    assert w["x_cm"] == 12_025 and w["y_cm"] == -350
    # the msgpack array is the JSON object's values in order
    assert msgspec.msgpack.decode(encode(cam, "msgpack")) == list(w.values())
    back = decode(data, codec, expect=Cam)
    assert back.speed == 8.3 and back.heading == 0.0 and back.generation_time == 65.6
    assert back.latitude == MUNICH["latitude"] and back.longitude == MUNICH["longitude"]
    assert back.x == 120.25 and back.y == -3.5 and back.station_id == 4711


def test_cam_beyond_ranges_saturates_and_nan_is_unavailable():
    cam = Cam(
        station_id=1,
        station_type=StationType.BUS,
        generation_time=1.0,
        x=0.0,
        y=0.0,
        latitude=0.0,
        longitude=0.0,
        speed=200.0,
        longitudinal_acceleration=math.nan,
        width=9.0,
    )
    w = msgspec.json.decode(encode(cam, "json"))
    assert w["speed_value"] == 16_382 and w["longitudinal_acceleration_value"] == 161
    assert w["vehicle_width"] == 61
    back = decode(encode(cam))
    assert back.speed == 163.82 and math.isnan(back.longitudinal_acceleration)
    assert back.width == 6.1


@pytest.mark.slow
@codecs
@slow
@given(cam=cams())
def test_cam_round_trip(cam, codec):
    assert_round_trip(cam, codec)


@pytest.mark.slow
@codecs
@slow
@given(cam=cams(low_frequency=low_frequencies))
def test_cam_with_low_frequency_container_round_trip(cam, codec):
    back = assert_round_trip(cam, codec)
    assert back.low_frequency is not None
    assert len(back.low_frequency.path_history) == len(cam.low_frequency.path_history)


@pytest.mark.slow
@codecs
@slow
@given(cam=wild_cams)
def test_cam_beyond_every_range_round_trip(cam, codec):
    data = encode(cam, codec)
    back = decode(data, codec)
    assert repr(back) == repr(quantize(cam))  # repr: NaN (unavailable) compares equal
    assert encode(back, codec) == data


@pytest.mark.slow
@slow
@given(cam=cams(latitude=st.floats(-85.0, 85.0), low_frequency=low_frequencies))
def test_cam_is_reproduced_within_each_elements_resolution(cam):
    q = quantize(cam)
    assert q.station_id == cam.station_id and q.station_type == cam.station_type
    assert abs(q.generation_time - cam.generation_time) <= 0.0005 + 1e-9
    assert abs(q.x - cam.x) <= 0.005 + 1e-9 and abs(q.y - cam.y) <= 0.005 + 1e-9
    assert abs(q.latitude - cam.latitude) <= 0.5e-7 + 1e-12
    assert abs(q.longitude - cam.longitude) <= 0.5e-7 + 1e-12
    assert abs(q.pos_confidence - cam.pos_confidence) <= 0.005 + 1e-9
    assert angle_diff(q.heading, cam.heading) <= 0.05 * DEG + 1e-12
    assert abs(q.heading_confidence - cam.heading_confidence) <= 0.05 * DEG + 1e-12
    assert abs(q.speed - cam.speed) <= 0.005 + 1e-9
    assert abs(q.speed_confidence - cam.speed_confidence) <= 0.005 + 1e-9
    assert abs(q.length - cam.length) <= 0.05 + 1e-9 and abs(q.width - cam.width) <= 0.05 + 1e-9
    assert abs(q.longitudinal_acceleration - cam.longitudinal_acceleration) <= 0.05 + 1e-9
    assert abs(q.curvature - cam.curvature) <= 0.5 / 30_000 + 1e-12
    assert abs(q.yaw_rate - cam.yaw_rate) <= 0.005 * DEG + 1e-12
    k_north, k_east = etsi.path_units(etsi.LATITUDE.encode(cam.latitude))
    for p, qp in zip(cam.low_frequency.path_history, q.low_frequency.path_history):
        assert abs(qp.dy - p.dy) <= 0.5 * k_north + 1e-9
        assert abs(qp.dx - p.dx) <= 0.5 * k_east + 1e-9
        assert abs(qp.dt - p.dt) <= 0.005 + 1e-9


def test_path_history_is_deltas_between_points_in_tenths_of_microdegrees():
    lf = CamLowFrequency(
        path_history=(PathPoint(dx=0.0, dy=-11.1, dt=0.5), PathPoint(dx=0.0, dy=-22.2, dt=1.0))
    )
    cam = Cam(
        station_id=1,
        station_type=StationType.PASSENGER_CAR,
        generation_time=0.0,
        x=0.0,
        y=0.0,
        latitude=0.0,
        longitude=0.0,
        low_frequency=lf,
    )
    path = msgspec.json.decode(encode(cam, "json"))["low_frequency"]["path_history"]
    # 1e-7 deg of latitude is 1.1057 cm at the equator: 11.1 m south ~ -1004 units, twice
    assert [p["delta_latitude"] for p in path] == [-1004, -1004]
    assert [p["delta_longitude"] for p in path] == [0, 0]
    assert [p["path_delta_time"] for p in path] == [50, 50]  # 10 ms units since the previous


# -- CPM, DENM ----------------------------------------------------------------------------------


@pytest.mark.slow
@codecs
@slow
@given(cpm=cpms())
def test_cpm_round_trip(cpm, codec):
    back = assert_round_trip(cpm, codec)
    assert len(back.objects) == len(cpm.objects) and len(back.sensors) == len(cpm.sensors)


@pytest.mark.slow
@slow
@given(cpm=cpms())
def test_cpm_objects_are_reproduced_within_resolution(cpm):
    q = quantize(cpm)
    for o, qo in zip(cpm.objects, q.objects):
        assert abs(qo.x - o.x) <= 0.005 + 1e-6 and abs(qo.y - o.y) <= 0.005 + 1e-6
        assert abs(qo.vx - o.vx) <= 0.005 + 1e-9 and abs(qo.ay - o.ay) <= 0.05 + 1e-9
        assert abs(qo.measurement_delta_time - o.measurement_delta_time) <= 0.0005 + 1e-9
        assert angle_diff(qo.heading, o.heading) <= 0.05 * DEG + 1e-12
        assert all(abs(a - b) <= 0.5e-4 + 1e-9 for a, b in zip(qo.pos_cov, o.pos_cov))
        assert qo.classification == o.classification and qo.object_id == o.object_id


def test_cpm_object_position_is_a_centimetre_offset_to_the_station():
    obj = PerceivedObject(
        object_id=3,
        measurement_delta_time=-0.1,
        x=110.0,
        y=195.5,
        vx=1.0,
        vy=0.0,
        pos_cov=(0.25, 0.25, 0.0),
    )
    cpm = Cpm(
        station_id=9,
        station_type=StationType.ROAD_SIDE_UNIT,
        generation_time=2.0,
        x=100.0,
        y=200.0,
        latitude=0.0,
        longitude=0.0,
        objects=(obj,),
    )
    w = msgspec.json.decode(encode(cpm, "json"))["objects"][0]
    assert (w["x_coordinate"], w["y_coordinate"]) == (1000, -450)
    assert w["measurement_delta_time"] == -100 and w["x_velocity"] == 100
    assert w["var_x_cm2"] == 2500 and w["classification"] == "vehicle"
    assert decode(encode(cpm)).objects == (obj,)


@pytest.mark.slow
@pytest.mark.parametrize("termination", list(Termination))
@codecs
@slow
@given(data=st.data())
def test_denm_round_trip_for_each_termination(termination, codec, data):
    denm = data.draw(denms(termination=st.just(termination)))
    back = assert_round_trip(denm, codec)
    assert back.termination is termination
    w = msgspec.json.decode(encode(denm, "json"))
    assert w["termination"] == (None if termination is Termination.NONE else int(termination))


def test_denm_times_are_milliseconds_and_durations_seconds():
    denm = Denm(
        station_id=5,
        station_type=StationType.ROAD_SIDE_UNIT,
        originating_station=5,
        sequence_number=2,
        detection_time=12.3456,
        reference_time=13.0,
        x=0.0,
        y=0.0,
        latitude=0.0,
        longitude=0.0,
        relevance_distance=350.4,
        validity_duration=90.6,
        closed_lanes=("e1_0",),
        event_extent=55.5,
    )
    w = msgspec.json.decode(encode(denm, "json"))
    assert (w["detection_time"], w["reference_time"]) == (12_346, 13_000)
    assert (w["relevance_distance"], w["validity_duration"]) == (350, 91)
    assert w["event_extent_cm"] == 5550 and w["closed_lanes"] == ["e1_0"]
    assert w["cause_code"] == 3 and w["termination"] is None


# -- PlanRequest, Trajectory --------------------------------------------------------------------


@pytest.mark.slow
@codecs
@slow
@given(req=plan_requests)
def test_plan_request_round_trip(req, codec):
    data = encode(req, codec)
    back = decode(data, codec, expect=PlanRequest)
    assert_same_request(back, quantize(req))
    assert back.v2x == tuple(dataclasses.replace(d, message=quantize(d.message)) for d in req.v2x)
    # every float64 of the request itself comes back exactly
    assert back.ego == req.ego and back.objects == req.objects and back.t == req.t
    for name in ("s", "x", "speed_limit"):
        assert np.array_equal(getattr(back.reference, name), getattr(req.reference, name))
    assert encode(back, codec) == data


@pytest.mark.slow
@codecs
@slow
@given(traj=trajectories())
def test_trajectory_round_trip(traj, codec):
    data = encode(traj, codec)
    back = decode(data, codec, expect=Trajectory)
    assert_same_trajectory(back, traj)
    assert encode(back, codec) == data


@codecs
def test_nan_floats_of_the_planning_seam_survive(codec):
    traj = Trajectory(
        t=[0.0, 0.1],
        x=[math.nan, 1.0],
        y=[0.0, -math.inf],
        heading=[0.0, 0.0],
        speed=[1.0, 1.0],
        accel=[0.0, 0.0],
        curvature=[0.0, 0.0],
        solve_time=math.nan,
        controls={"steer": [math.inf, math.nan]},
    )
    back = decode(encode(traj, codec), codec)
    assert math.isnan(back.solve_time) and math.isnan(back.x[0]) and back.y[1] == -math.inf
    assert back.controls["steer"][0] == math.inf and math.isnan(back.controls["steer"][1])


def small_request(**changes) -> PlanRequest:
    n = 5
    ref = ReferenceWindow(
        s=np.arange(n) * 1.0,
        x=np.arange(n) * 1.0,
        y=np.zeros(n),
        heading=np.zeros(n),
        curvature=np.zeros(n),
        b_left=np.full(n, 1.75),
        b_right=np.full(n, 1.75),
        speed_limit=np.full(n, 13.89),
    )
    ego = EgoState(
        x=0.0,
        y=0.0,
        heading=0.0,
        speed=8.3,
        accel=0.0,
        steer=0.0,
        length=4.5,
        width=1.8,
        wheelbase=2.7,
        rear_to_cog=1.3,
        cog_to_front=2.5,
    )
    cam = Cam(
        station_id=2,
        station_type=StationType.PASSENGER_CAR,
        generation_time=9.95,
        x=30.0,
        y=0.0,
        speed=7.0,
        **MUNICH,
    )
    fields = dict(
        run="r1",
        ego_id="EGO",
        seq=3,
        t=10.0,
        ego=ego,
        target_speed=13.89,
        reference=ref,
        objects=(
            ObjectState(
                id="v1",
                cls=ObjectClass.VEHICLE,
                x=30.0,
                y=0.0,
                heading=0.0,
                speed=7.0,
                accel=0.0,
                length=4.5,
                width=1.8,
            ),
        ),
        v2x=(Delivery(message=cam, sender=2, t_sent=9.95, t_received=9.97),),
    )
    return PlanRequest(**{**fields, **changes})


def test_plan_request_json_is_an_object_with_named_fields():
    req = small_request()
    d = json.loads(encode(req, "json"))
    assert d["type"] == "plan_request" and d["version"] == WIRE_VERSION
    assert d["ego"]["speed"] == 8.3 and d["ego_id"] == "EGO" and d["seq"] == 3
    assert d["reference"]["x"] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert d["reference"]["route_length"] == "inf"  # JSON has no number for it
    assert d["objects"][0]["cls"] == "vehicle"
    assert d["v2x"][0]["message"]["type"] == "cam"
    assert d["v2x"][0]["message"]["speed_value"] == 700


def test_msgpack_arrays_are_raw_little_endian_float64():
    req = small_request()
    w = msgspec.msgpack.decode(encode(req))
    assert w[0] == "plan_request" and w[1] == WIRE_VERSION
    # [type, version, run, ego_id, seq, t, ego, target_speed, reference, ...]
    reference = w[8]
    assert reference[1] == np.arange(5, dtype="<f8").tobytes()  # reference.x


@codecs
def test_a_request_without_crossings_still_decodes(codec):
    """`reference.crossings` is optional on the wire: a payload of a sender that predates it
    (its reference without the trailing field) decodes with none."""
    req = small_request()
    if codec == "json":
        d = json.loads(encode(req, "json"))
        del d["reference"]["crossings"]
        data = json.dumps(d).encode()
    else:
        w = msgspec.msgpack.decode(encode(req))
        assert w[8][-1] == []
        w[8] = w[8][:-1]
        data = msgspec.msgpack.encode(w)
    assert decode(data, codec, expect=PlanRequest).reference.crossings == ()


def test_crossings_travel_in_route_order():
    zebra = Crossing(s_in=12.0, s_out=15.2, x=[10.0, 14.0, 14.0, 10.0], y=[-2.0, -2.0, 2.0, 2.0])
    req = small_request()
    req = dataclasses.replace(
        req, reference=dataclasses.replace(req.reference, crossings=[zebra, zebra])
    )
    for codec in ("msgpack", "json"):
        back = decode(encode(req, codec), codec, expect=PlanRequest).reference.crossings
        assert len(back) == 2 and back[0].s_in == 12.0 and back[1].s_out == 15.2
        assert np.array_equal(back[0].x, zebra.x) and np.array_equal(back[0].y, zebra.y)


def test_a_crossing_needs_an_outline_and_ordered_ends():
    with pytest.raises(ValueError, match="3 or more"):
        Crossing(s_in=0.0, s_out=1.0, x=[0.0, 1.0], y=[0.0, 1.0])
    with pytest.raises(ValueError, match="before s_in"):
        Crossing(s_in=2.0, s_out=1.0, x=[0.0, 1.0, 1.0], y=[0.0, 0.0, 1.0])


def test_trajectory_json_from_another_language_uses_defaults():
    payload = (
        b'{"type": "trajectory", "version": 1, "t": [0, 0.1], "x": [0, 1], "y": [0, 0],'
        b' "heading": [0, 0], "speed": [10, 10], "accel": [0, 0], "curvature": [0, 0],'
        b' "seq": 4}'
    )
    traj = decode(payload, "json", expect=Trajectory)
    assert traj.seq == 4 and traj.status is TrajectoryStatus.OK and traj.controls == {}
    assert np.array_equal(traj.x, [0.0, 1.0]) and traj.x.dtype == np.float64


def test_inputs_may_be_bytearray_or_memoryview():
    data = encode(small_request())
    for buf in (bytearray(data), memoryview(data)):
        assert_same_request(decode(buf, expect=PlanRequest), quantize(small_request()))


# -- JSON schema --------------------------------------------------------------------------------


@pytest.mark.slow
def test_json_schema_validates_json_payloads():
    jsonschema = pytest.importorskip("jsonschema")
    for kind, obj in (
        ("plan_request", small_request()),
        (
            "trajectory",
            Trajectory(
                t=[0.0, 0.1],
                x=[0, 1],
                y=[0, 0],
                heading=[0, 0],
                speed=[1, 1],
                accel=[0, 0],
                curvature=[0, 0],
                controls={"steer": [0.0, 0.1]},
            ),
        ),
    ):
        schema = json_schema(kind)
        assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
        validator = jsonschema.Draft202012Validator(schema)
        jsonschema.Draft202012Validator.check_schema(schema)
        doc = json.loads(encode(obj, "json"))
        validator.validate(doc)
        bad = {**doc, "version": WIRE_VERSION + 1}
        assert not validator.is_valid(bad)
        assert not validator.is_valid({**doc, "surprise": 1})


@pytest.mark.slow
@slow
@given(req=plan_requests)
def test_json_schema_validates_any_plan_request(req):
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.Draft202012Validator(json_schema("plan_request")).validate(
        json.loads(encode(req, "json"))
    )


def test_json_schema_rejects_a_field_out_of_its_etsi_range():
    jsonschema = pytest.importorskip("jsonschema")
    doc = json.loads(encode(small_request(), "json"))
    doc["v2x"][0]["message"]["speed_value"] = 20_000
    assert not jsonschema.Draft202012Validator(json_schema("plan_request")).is_valid(doc)
    with pytest.raises(CodecError):
        decode(json.dumps(doc).encode(), "json")


def test_json_schema_of_an_unknown_kind():
    with pytest.raises(ValueError, match="'nope'"):
        json_schema("nope")


# -- hostile input ------------------------------------------------------------------------------


def decodes_or_codec_error(data: bytes, codec: str):
    """The decoding contract: a payload object or CodecError, nothing else."""
    try:
        out = decode(data, codec)
    except CodecError:
        return None
    assert isinstance(out, (Cam, Cpm, Denm, PlanRequest, Trajectory))
    return out


@pytest.mark.slow
@codecs
@settings(max_examples=300)
@given(data=st.binary(max_size=300))
def test_garbage_bytes_are_codec_errors(data, codec):
    decodes_or_codec_error(data, codec)


json_like = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**63 - 1)
    | st.floats()
    | st.text(max_size=8)
    | st.sampled_from(["cam", "cpm", "denm", "plan_request", "trajectory"]),
    lambda inner: (
        st.lists(inner, max_size=6) | st.dictionaries(st.text(max_size=8), inner, max_size=6)
    ),
    max_leaves=30,
)


@pytest.mark.slow
@codecs
@settings(max_examples=300)
@given(
    obj=json_like,
    head=st.sampled_from(["cam", "cpm", "denm", "plan_request", "trajectory"]),
    shaped=st.booleans(),
)
def test_well_formed_but_wrong_documents_are_codec_errors(obj, head, shaped, codec):
    if shaped:  # a payload's head with a random body
        obj = [head, WIRE_VERSION, *(obj if isinstance(obj, list) else [obj])]
        if codec == "json":
            obj = {"type": head, "version": WIRE_VERSION, "body": obj}
    enc = msgspec.json.encode if codec == "json" else msgspec.msgpack.encode
    decodes_or_codec_error(enc(obj), codec)


valid_payloads = st.one_of(cams(), cpms(max_objects=4), denms(), plan_requests, trajectories())


@pytest.mark.slow
@codecs
@slow
@given(obj=valid_payloads, data=st.data())
def test_truncated_payloads_are_codec_errors(obj, codec, data):
    payload = encode(obj, codec)
    cut = data.draw(st.integers(0, len(payload) - 1))
    with pytest.raises(CodecError):
        decode(payload[:cut], codec)


@pytest.mark.slow
@codecs
@slow
@given(obj=valid_payloads, data=st.data())
def test_corrupted_payloads_decode_or_are_codec_errors(obj, codec, data):
    payload = bytearray(encode(obj, codec))
    for _ in range(data.draw(st.integers(1, 4))):
        payload[data.draw(st.integers(0, len(payload) - 1))] = data.draw(st.integers(0, 255))
    decodes_or_codec_error(bytes(payload), codec)


def test_the_planners_truncated_request_is_a_codec_error():
    with pytest.raises(CodecError):
        decode(encode(small_request())[:-7], expect=PlanRequest)
    for junk in (b"", b"\x00\x01garbage", b"\xc1", b"[", b"{}", b"null"):
        for codec in CODECS:
            with pytest.raises(CodecError):
                decode(junk, codec)


@codecs
@pytest.mark.parametrize("version", [0, 2, 99, -1, 2**40])
def test_unknown_wire_version_names_the_version(codec, version):
    obj = small_request()
    if codec == "json":
        doc = json.loads(encode(obj, "json"))
        doc["version"] = version
        payload = json.dumps(doc).encode()
    else:
        doc = msgspec.msgpack.decode(encode(obj))
        doc[1] = version
        payload = msgspec.msgpack.encode(doc)
    with pytest.raises(WireVersionError, match=str(version)) as info:
        decode(payload, codec, expect=PlanRequest)
    assert info.value.version == version


@codecs
def test_unknown_version_with_another_layout_is_still_a_version_error(codec):
    payload = (
        msgspec.json.encode({"type": "trajectory", "version": 7, "samples": [[0, 1]]})
        if codec == "json"
        else msgspec.msgpack.encode(["trajectory", 7, b"\x00"])
    )
    with pytest.raises(WireVersionError, match="7"):
        decode(payload, codec, expect=Trajectory)


def test_a_nested_message_of_another_version_is_a_version_error():
    doc = json.loads(encode(small_request(), "json"))
    doc["v2x"][0]["message"]["version"] = 5
    with pytest.raises(WireVersionError, match="5"):
        decode(json.dumps(doc).encode(), "json")


@codecs
def test_oversized_payloads_are_codec_errors(codec):
    with pytest.raises(CodecError, match="MAX_PAYLOAD"):
        decode(b" " * (MAX_PAYLOAD + 1), codec)
    padded = encode(small_request(), codec) + (b" " * MAX_PAYLOAD if codec == "json" else b"")
    if codec == "json":  # valid JSON, only too long
        with pytest.raises(CodecError, match="MAX_PAYLOAD"):
            decode(padded, codec)
    n = MAX_PAYLOAD // 50
    big = Trajectory(
        **{k: np.full(n, 1 / 3) for k in ("t", "x", "y", "heading", "speed", "accel", "curvature")}
    )
    with pytest.raises(CodecError, match="MAX_PAYLOAD"):
        encode(big, codec)


@codecs
def test_wrong_expected_type_is_a_codec_error(codec):
    cam = Cam(
        station_id=1,
        station_type=StationType.PASSENGER_CAR,
        generation_time=0.0,
        x=0.0,
        y=0.0,
        **MUNICH,
    )
    payload = encode(cam, codec)
    with pytest.raises(CodecError, match="expected a denm payload, got a cam"):
        decode(payload, codec, expect=Denm)
    with pytest.raises(CodecError, match="expected a trajectory payload"):
        decode(encode(small_request(), codec), codec, expect=Trajectory)
    assert decode(payload, codec, expect=Cam) == quantize(cam)


def test_unknown_type_tag_is_a_codec_error():
    with pytest.raises(CodecError, match="unknown type 'spat'"):
        decode(msgspec.msgpack.encode(["spat", WIRE_VERSION, 1, 2]))


def test_inconsistent_generation_delta_time_is_a_codec_error():
    cam = Cam(
        station_id=1,
        station_type=StationType.PASSENGER_CAR,
        generation_time=1.0,
        x=0.0,
        y=0.0,
        **MUNICH,
    )
    doc = json.loads(encode(cam, "json"))
    doc["generation_delta_time"] += 1
    with pytest.raises(CodecError, match="generationDeltaTime"):
        decode(json.dumps(doc).encode(), "json")


def test_api_misuse_is_not_a_codec_error():
    with pytest.raises(ValueError, match="unknown codec 'xml'"):
        encode(small_request(), "xml")
    with pytest.raises(TypeError, match="not dict"):
        encode({"a": 1})
    with pytest.raises(TypeError, match="expect"):
        decode(encode(small_request()), expect=dict)
    with pytest.raises(CodecError, match="not str"):
        decode("{}", "json")


@pytest.mark.parametrize(
    "obj, match",
    [
        (
            Cam(
                station_id=-1,
                station_type=StationType.PASSENGER_CAR,
                generation_time=0.0,
                x=0.0,
                y=0.0,
                **MUNICH,
            ),
            "station_id",
        ),
        (
            Cam(
                station_id=2**32,
                station_type=StationType.PASSENGER_CAR,
                generation_time=0.0,
                x=0.0,
                y=0.0,
                **MUNICH,
            ),
            "station_id",
        ),
        (
            Cam(
                station_id=1,
                station_type=StationType.PASSENGER_CAR,
                generation_time=0.0,
                x=math.nan,
                y=0.0,
                **MUNICH,
            ),
            "NaN",
        ),
        (
            Cam(
                station_id=1,
                station_type=StationType.PASSENGER_CAR,
                generation_time=0.0,
                x=0.0,
                y=0.0,
                low_frequency=CamLowFrequency(path_history=(PathPoint(1.0, 1.0, 0.1),) * 41),
                **MUNICH,
            ),
            "40 points",
        ),
        (
            Denm(
                station_id=1,
                station_type=StationType.ROAD_SIDE_UNIT,
                originating_station=1,
                sequence_number=70_000,
                detection_time=0.0,
                reference_time=0.0,
                x=0.0,
                y=0.0,
                **MUNICH,
            ),
            "sequence_number",
        ),
        (small_request(version=2), "version"),
    ],
)
def test_values_the_wire_cannot_carry_are_refused_on_encode(obj, match):
    with pytest.raises(CodecError, match=match):
        encode(obj)
