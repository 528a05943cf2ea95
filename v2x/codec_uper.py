"""The ``etsi-uper`` codec: CAM, DENM and CPM as ETSI ITS stations put them on the air.

Unaligned PER (ITU-T X.691) of the standards' own ASN.1, kept in `v2x/asn1/` and compiled once
per process with asn1tools (`spec`):

- CAM: CAM-PDU-Descriptions of EN 302 637-2 V1.4.1 with ITS-Container of TS 102 894-2 V1.3.1
  (ItsPduHeader protocolVersion 2, messageID 2);
- DENM: DENM-PDU-Descriptions of EN 302 637-3 V1.3.1 (protocolVersion 2, messageID 1);
- CPM: CPM-PDU-Descriptions of TS 103 324 V2.1.1 with ETSI-ITS-CDD of TS 102 894-2 V2.x
  (protocolVersion 2, messageId 14).

The values come from the SI dataclasses (`v2x.messages`) through the element conversions of
`v2x.codec_etsi` (the same codes the msgpack and JSON codecs carry); a value beyond an element's
range takes its outOfRange code, or saturates where the element has none, and NaN its
``unavailable`` code: `encode` raises only for what no ETSI element can carry (an identifier
outside its range, a PathHistory of more than 40 points), as the other codecs do. Mandatory
elements the model has no value for are sent as the standard's ``unavailable`` (altitude, the
confidences of acceleration, curvature and yaw rate); the position, heading and speed
confidences are the message's own. What the ETSI messages have no element for is not sent:
the net-frame x / y (a decoder gets them back from latitude / longitude through its `to_xy`, or
NaN), the full generation time of CAM and CPM (generationDeltaTime is the time in ms modulo
65536; `t_ref` picks the full time nearest to it), the CAM's platoon role, the DENM's event
extent and its closed lanes as SUMO lane ids (the DENM carries them as a DrivingLaneStatus bit
string counted from the inside border of the road, when the encoder is given the lanes' count,
which a decoder cannot turn back into edge ids). DENM times are TimestampIts of simulation time (ms since the run's start,
where a vehicle would use ms since 2004).

The CPM: a roadside unit sends the originating RSU container, any other station the originating
vehicle container with its orientation (the CPM of V2.1.1 has no station type, so a decoder
knows only "RSU or not": StationType.UNKNOWN for the latter, and no heading for an RSU); each
sensor's detection area is a RadialShape around its position; each perceived object has its
position offset with a coordinate confidence of 1.96 sigma from the position variances (the
covariance is not sent, and decodes as 0), cartesian velocity and acceleration (confidences
unavailable), its zAngle, its length and width as objectDimensionX / Y (left out when zero), and
its class with confidence 100 % (vehicle: passengerCar, pedestrian: ordinary-pedestrian,
cyclist: bicyclist, static: singleObject). The containers are open types: a decoder skips a
container it does not read (a perception region container) by its length. A CPM decoded without
`to_xy` has no positions and cannot be encoded again.

Decoding refuses with `CodecError` whatever is not a well-formed CAM, DENM or CPM of these
versions; the caller drops and counts it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from importlib import resources
from typing import Any, Callable, NamedTuple

import asn1tools

from . import codec_convert as conv
from . import codec_etsi as etsi
from .angles import wrap_angle
from .codec_errors import CodecError
from .codec_wire import MSGPACK as _MSGPACK
from .messages import (
    Cam,
    CamLowFrequency,
    CauseCode,
    Cpm,
    Denm,
    DriveDirection,
    PerceivedObject,
    PlatoonRole,
    SensorInfo,
    SensorType,
    StationType,
    Termination,
)
from .plan import ObjectClass

__all__ = [
    "PROTOCOL_VERSION",
    "MESSAGE_ID",
    "spec",
    "encode",
    "decode",
    "message_kind",
    "CURVATURE_VALUE",
]

PROTOCOL_VERSION = 2
"""ItsPduHeader.protocolVersion of CAM V1.4.1, DENM V1.3.1 and CPM V2.1.1."""
MESSAGE_ID = {"denm": 1, "cam": 2, "cpm": 14}
"""ItsPduHeader.messageID of each message."""
_KIND_OF_ID = {v: k for k, v in MESSAGE_ID.items()}
_PDU = {"cam": "CAM", "denm": "DENM", "cpm": "CollectivePerceptionMessage"}
"""The ASN.1 type of each message's PDU."""

ASN1_FILES = (
    "ITS-Container.asn",
    "CAM-PDU-Descriptions.asn",
    "DENM-PDU-Descriptions.asn",
    "ETSI-ITS-CDD.asn",
    "CPM-OriginatingStationContainers.asn",
    "CPM-SensorInformationContainer.asn",
    "CPM-PerceivedObjectContainer.asn",
    "CPM-PDU-Descriptions.asn",
)
"""The ASN.1 modules in `v2x/asn1/`."""


@functools.cache
def spec(files: tuple[str, ...] = ASN1_FILES) -> Any:
    """The compiled UPER specification (compiled on first use, once per process)."""
    folder = resources.files("v2x") / "asn1"
    compiled = asn1tools.compile_files([str(folder / f) for f in files], "uper")
    _fix_union_constraints(compiled)
    return compiled


_UNION_CONSTRAINED = {("vehicleSubClass", "TrafficParticipantType"): (0, 14)}
"""INTEGER components whose PER-visible constraint is a union of values and ranges, and the
range it encodes in: ObjectClass.vehicleSubClass is TrafficParticipantType
(unknown|passengerCar..tram|agricultural), i.e. 0 | 5..11 | 14, whose effective constraint for
PER is 0..14 (X.691: a union is encoded in the range from its lowest to its highest value), 4
bits. asn1tools 0.169 keeps only the union's first value (0..0, no bits): fixed after compiling."""


def _fix_union_constraints(compiled: Any) -> None:
    seen: set[int] = set()

    def visit(t: Any) -> None:
        if t is None or id(t) in seen:
            return
        seen.add(id(t))
        key = (getattr(t, "name", None), getattr(t, "type_name", None))
        if key in _UNION_CONSTRAINED and hasattr(t, "set_restricted_to_range"):
            lo, hi = _UNION_CONSTRAINED[key]
            t.set_restricted_to_range(lo, hi, False)
        for attr in ("root_members", "additions"):
            for m in getattr(t, attr, None) or ():
                visit(m)
        for attr in ("root_index_to_member", "additions_index_to_member"):
            for m in (getattr(t, attr, None) or {}).values():
                visit(m)
        visit(getattr(t, "element_type", None))

    for compiled_type in compiled.types.values():
        visit(compiled_type.type)


# --- elements the CAM of V1.4.1 has in another form than codec_etsi's -------------------------

CURVATURE_VALUE = etsi.Quantity(
    "CurvatureValue",
    "1/10000 1/m",
    10_000,
    -1022,
    1021,
    below=-1023,
    above=1022,
    unavailable=1023,
    note="positive left; TS 102 894-2 V1.3.1 range",
)
"""Curvature.curvatureValue of TS 102 894-2 V1.3.1: 1/10000 m^-1 in -1023..1023, 1023
unavailable; -1023 and 1022 are the outOfRange codes of V2 (radius under 9.8 m)."""

_ALTITUDE_UNAVAILABLE = {"altitudeValue": 800_001, "altitudeConfidence": "unavailable"}
_VEHICLE_ROLES = (
    "default",
    "publicTransport",
    "specialTransport",
    "dangerousGoods",
    "roadWork",
    "rescue",
    "emergency",
    "safetyCar",
    "agriculture",
    "commercial",
    "military",
    "roadOperator",
    "taxi",
    "reserved1",
    "reserved2",
    "reserved3",
)
_DRIVE_DIRECTIONS = ("forward", "backward", "unavailable")
_TERMINATIONS = ("isCancellation", "isNegation")
_RELEVANCE_CLASSES = (
    (50.0, "lessThan50m"),
    (100.0, "lessThan100m"),
    (200.0, "lessThan200m"),
    (500.0, "lessThan500m"),
    (1000.0, "lessThan1000m"),
    (5000.0, "lessThan5km"),
    (10_000.0, "lessThan10km"),
)
"""RelevanceDistance classes: (exclusive upper bound [m], name); over10km beyond."""
_RELEVANCE_BOUND = {name: bound for bound, name in _RELEVANCE_CLASSES} | {"over10km": math.inf}
_INFORMATION_QUALITY = 7
"""SituationContainer.informationQuality of a scenario's own event (ground truth): highest."""


def relevance_class(radius: float) -> str:
    """The narrowest RelevanceDistance class whose bound covers a radius [m] (NaN: the widest);
    a decoder takes the bound as the radius, which encodes back to the same class."""
    for bound, name in _RELEVANCE_CLASSES:
        if radius <= bound:
            return name
    return "over10km"


def _reference_position(latitude: int, longitude: int, semi_axis: int) -> dict:
    """A ReferencePosition with a circular confidence ellipse (orientation north)."""
    return {
        "latitude": latitude,
        "longitude": longitude,
        "positionConfidenceEllipse": {
            "semiMajorConfidence": semi_axis,
            "semiMinorConfidence": semi_axis,
            "semiMajorOrientation": 0,
        },
        "altitude": _ALTITUDE_UNAVAILABLE,
    }


class _PathPoint(NamedTuple):
    delta_latitude: int
    delta_longitude: int
    path_delta_time: int


class _PathWire:
    """What `codec_convert`'s path-history conversion builds its points with."""

    PathPoint = _PathPoint


def _bits_of_int(x: int, n: int) -> tuple[bytes, int]:
    """A BIT STRING (SIZE(n)) whose named bit k is bit k (value 2**k) of x."""
    v = 0
    for k in range(n):
        if x >> k & 1:
            v |= 1 << (n - 1 - k)
    nbytes = (n + 7) // 8
    return (v << (8 * nbytes - n)).to_bytes(nbytes, "big"), n


def _int_of_bits(value: tuple[bytes, int]) -> int:
    data, n = value
    v = int.from_bytes(data, "big") >> (8 * len(data) - n) if data else 0
    return sum(1 << k for k in range(n) if v >> (n - 1 - k) & 1)


def _full_time(delta_ms: int, t_ref: float | None) -> float:
    """The time [s] whose ms modulo 65536 is delta_ms, nearest to t_ref (None: delta_ms)."""
    if t_ref is None or t_ref != t_ref:
        return delta_ms / 1000.0
    ref = round(t_ref * 1000.0)
    k = round((ref - delta_ms) / 65_536)
    return max(delta_ms + 65_536 * k, delta_ms) / 1000.0


# --- CAM ---------------------------------------------------------------------------------------


def cam_value(m: Cam) -> dict:
    """The asn1tools value of a CAM."""
    w = conv.cam_to_wire(_without_net_position(m), _MSGPACK)
    hf = {
        "heading": {"headingValue": w.heading_value, "headingConfidence": w.heading_confidence},
        "speed": {"speedValue": w.speed_value, "speedConfidence": w.speed_confidence},
        "driveDirection": _DRIVE_DIRECTIONS[w.drive_direction],
        "vehicleLength": {
            "vehicleLengthValue": w.vehicle_length_value,
            "vehicleLengthConfidenceIndication": "noTrailerPresent",
        },
        "vehicleWidth": w.vehicle_width,
        "longitudinalAcceleration": {
            "longitudinalAccelerationValue": w.longitudinal_acceleration_value,
            "longitudinalAccelerationConfidence": 102,
        },
        "curvature": {
            "curvatureValue": CURVATURE_VALUE.encode(m.curvature),
            "curvatureConfidence": "unavailable",
        },
        "curvatureCalculationMode": "yawRateNotUsed",
        "yawRate": {"yawRateValue": w.yaw_rate_value, "yawRateConfidence": "unavailable"},
    }
    params: dict = {
        "basicContainer": {
            "stationType": int(w.station_type),
            "referencePosition": _reference_position(
                w.latitude, w.longitude, w.semi_major_confidence
            ),
        },
        "highFrequencyContainer": ("basicVehicleContainerHighFrequency", hf),
    }
    lf = m.low_frequency
    if lf is not None:
        points = conv._path_history_to_wire(lf.path_history, w.latitude, _PathWire)
        params["lowFrequencyContainer"] = (
            "basicVehicleContainerLowFrequency",
            {
                "vehicleRole": _VEHICLE_ROLES[w.low_frequency.vehicle_role],
                "exteriorLights": _bits_of_int(w.low_frequency.exterior_lights, 8),
                "pathHistory": [
                    {
                        "pathPosition": {
                            "deltaLatitude": p.delta_latitude,
                            "deltaLongitude": p.delta_longitude,
                            "deltaAltitude": 12_800,
                        },
                        "pathDeltaTime": p.path_delta_time,
                    }
                    for p in points
                ],
            },
        )
    return {
        "header": {
            "protocolVersion": PROTOCOL_VERSION,
            "messageID": MESSAGE_ID["cam"],
            "stationID": w.station_id,
        },
        "cam": {"generationDeltaTime": w.generation_delta_time, "camParameters": params},
    }


def cam_from_value(v: dict, to_xy: Callable | None, t_ref: float | None) -> Cam:
    params = v["cam"]["camParameters"]
    basic = params["basicContainer"]
    pos = basic["referencePosition"]
    lat, lon = pos["latitude"], pos["longitude"]
    kind, hf = params["highFrequencyContainer"]
    if kind != "basicVehicleContainerHighFrequency":
        raise CodecError(f"a CAM with a {kind} (only vehicle CAMs are read)")
    lf = None
    if "lowFrequencyContainer" in params:
        _, low = params["lowFrequencyContainer"]
        points = []
        for p in low["pathHistory"]:
            d = p["pathPosition"]
            if d["deltaLatitude"] == 131_072 or d["deltaLongitude"] == 131_072:
                raise CodecError("a PathPoint with an unavailable offset")
            points.append(
                _PathPoint(d["deltaLatitude"], d["deltaLongitude"], p.get("pathDeltaTime", 1))
            )
        lf = CamLowFrequency(
            vehicle_role=_VEHICLE_ROLES.index(low["vehicleRole"]),
            exterior_lights=_int_of_bits(low["exteriorLights"]),
            path_history=conv._path_history_from_wire(points, lat),
            platoon_role=PlatoonRole.NONE,
        )
    latitude, longitude = etsi.LATITUDE.decode(lat), etsi.LONGITUDE.decode(lon)
    x, y = _xy(to_xy, latitude, longitude)
    return conv._Cam(
        station_id=v["header"]["stationID"],
        station_type=_station_type(basic["stationType"]),
        generation_time=_full_time(v["cam"]["generationDeltaTime"], t_ref),
        x=x,
        y=y,
        latitude=latitude,
        longitude=longitude,
        pos_confidence=etsi.SEMI_AXIS_LENGTH.decode(
            pos["positionConfidenceEllipse"]["semiMajorConfidence"]
        ),
        heading=etsi.HEADING.decode(hf["heading"]["headingValue"]),
        heading_confidence=etsi.HEADING_CONFIDENCE.decode(hf["heading"]["headingConfidence"]),
        speed=etsi.SPEED_VALUE.decode(hf["speed"]["speedValue"]),
        speed_confidence=etsi.SPEED_CONFIDENCE.decode(hf["speed"]["speedConfidence"]),
        drive_direction=DriveDirection(_DRIVE_DIRECTIONS.index(hf["driveDirection"])),
        length=etsi.VEHICLE_LENGTH_VALUE.decode(hf["vehicleLength"]["vehicleLengthValue"]),
        width=etsi.VEHICLE_WIDTH.decode(hf["vehicleWidth"]),
        longitudinal_acceleration=etsi.ACCELERATION_VALUE.decode(
            hf["longitudinalAcceleration"]["longitudinalAccelerationValue"]
        ),
        curvature=CURVATURE_VALUE.decode(hf["curvature"]["curvatureValue"]),
        yaw_rate=etsi.YAW_RATE_VALUE.decode(hf["yawRate"]["yawRateValue"]),
        low_frequency=lf,
    )


def _without_net_position(m: Any) -> Any:
    """`m` with x, y = 0 where they are NaN (a decoded message): CAM and DENM do not carry them."""
    if m.x == m.x and m.y == m.y:
        return m
    return dataclasses.replace(m, x=0.0, y=0.0)


def _station_type(n: int) -> StationType:
    try:
        return StationType(n)
    except ValueError:
        return StationType.UNKNOWN


def _xy(to_xy: Callable | None, latitude: float, longitude: float) -> tuple[float, float]:
    if to_xy is None or latitude != latitude or longitude != longitude:
        return math.nan, math.nan
    x, y = to_xy(latitude, longitude)
    return float(x), float(y)


# --- DENM --------------------------------------------------------------------------------------


def _lane_index(lane: str) -> tuple[str, int] | None:
    """A SUMO lane id's edge and index (`edge_k` -> (edge, k)), None when it has none."""
    head, sep, tail = lane.rpartition("_")
    return (head, int(tail)) if sep and head and tail.isdigit() else None


def driving_lane_status(
    closed_lanes: tuple[str, ...], lane_count: Callable[[str], int | None] | None
) -> tuple[bytes, int] | None:
    """RoadWorksContainerExtended.closedLanes.drivingLaneStatus of SUMO lane ids, or None.

    TS 102 894-2 counts the driving lanes from the inside border of the road: bit 0 is the
    innermost lane, and the string has as many bits as the carriageway has lanes. SUMO counts
    from the right (index 0 is the outermost lane in right-hand traffic), so lane k of an edge
    of n lanes is bit n - 1 - k; the lane count comes from `lane_count(edge)` (the run's
    network). Without it, or for a lane id that names no lane of a known edge, or for more than
    13 lanes, nothing is sent rather than a wrong lane.
    """
    if not closed_lanes or lane_count is None:
        return None
    bits, size = set(), 0
    for lane in closed_lanes:
        parsed = _lane_index(lane)
        if parsed is None:
            return None
        edge, k = parsed
        try:
            n = lane_count(edge)
        except Exception:
            n = None
        if not n or not 0 <= k < n or n > 13:
            return None
        bits.add(n - 1 - k)
        size = max(size, n)
    return _bits_of_int(sum(1 << b for b in bits), size)


def denm_value(m: Denm, lane_count: Callable[[str], int | None] | None = None) -> dict:
    """The asn1tools value of a DENM (`lane_count`: see `driving_lane_status`)."""
    w = conv.denm_to_wire(_without_net_position(m), _MSGPACK)
    management: dict = {
        "actionID": {
            "originatingStationID": w.originating_station_id,
            "sequenceNumber": w.sequence_number,
        },
        "detectionTime": w.detection_time,
        "referenceTime": w.reference_time,
        "eventPosition": _reference_position(w.latitude, w.longitude, 1),
        "relevanceDistance": relevance_class(m.relevance_distance),
        "stationType": int(w.station_type),
    }
    if w.termination is not None:
        management["termination"] = _TERMINATIONS[w.termination]
    if w.validity_duration != 600:  # the DEFAULT is left out (canonical PER)
        management["validityDuration"] = w.validity_duration
    denm: dict = {
        "management": management,
        "situation": {
            "informationQuality": _INFORMATION_QUALITY,
            "eventType": {"causeCode": int(w.cause_code), "subCauseCode": w.sub_cause_code},
        },
    }
    status = driving_lane_status(tuple(w.closed_lanes), lane_count)
    if status is not None:
        denm["alacarte"] = {"roadWorks": {"closedLanes": {"drivingLaneStatus": status}}}
    return {
        "header": {
            "protocolVersion": PROTOCOL_VERSION,
            "messageID": MESSAGE_ID["denm"],
            "stationID": w.station_id,
        },
        "denm": denm,
    }


def denm_from_value(v: dict, to_xy: Callable | None, t_ref: float | None) -> Denm:
    d = v["denm"]
    mg = d["management"]
    if "situation" not in d:
        raise CodecError("a DENM without a situation container (no cause code)")
    event = d["situation"]["eventType"]
    try:
        cause = CauseCode(event["causeCode"])
    except ValueError:
        raise CodecError(f"cause code {event['causeCode']} is not one the scenarios use") from None
    pos = mg["eventPosition"]
    latitude = etsi.LATITUDE.decode(pos["latitude"])
    longitude = etsi.LONGITUDE.decode(pos["longitude"])
    x, y = _xy(to_xy, latitude, longitude)
    termination = mg.get("termination")
    validity = mg.get("validityDuration", 600)
    if validity.__class__ is not int:  # asn1tools gives an absent DEFAULT by its reference name
        validity = 600
    return conv._Denm(
        station_id=v["header"]["stationID"],
        station_type=_station_type(mg["stationType"]),
        originating_station=mg["actionID"]["originatingStationID"],
        sequence_number=mg["actionID"]["sequenceNumber"],
        detection_time=etsi.TIMESTAMP_ITS.decode(mg["detectionTime"]),
        reference_time=etsi.TIMESTAMP_ITS.decode(mg["referenceTime"]),
        x=x,
        y=y,
        latitude=latitude,
        longitude=longitude,
        cause=cause,
        sub_cause=event["subCauseCode"],
        relevance_distance=_RELEVANCE_BOUND[mg["relevanceDistance"]]
        if "relevanceDistance" in mg
        else math.inf,
        validity_duration=float(validity),
        termination=Termination.NONE
        if termination is None
        else Termination(_TERMINATIONS.index(termination)),
        closed_lanes=(),
        event_extent=0.0,
    )


# --- CPM ---------------------------------------------------------------------------------------

_CONTAINER_ID = {
    "originatingVehicleContainer": 1,
    "originatingRsuContainer": 2,
    "sensorInformationContainer": 3,
    "perceptionRegionContainer": 4,
    "perceivedObjectContainer": 5,
}
_CONTAINER_OF_ID = {v: k for k, v in _CONTAINER_ID.items()}
_CONTAINER_TYPE = {
    "originatingVehicleContainer": "OriginatingVehicleContainer",
    "originatingRsuContainer": "OriginatingRsuContainer",
    "sensorInformationContainer": "SensorInformationContainer",
    "perceivedObjectContainer": "PerceivedObjectContainer",
}
"""The containers this codec writes and reads (a perception region container is skipped)."""
_SENSOR_TYPE_CODE = {
    SensorType.UNDEFINED: 0,
    SensorType.RADAR: 1,
    SensorType.LIDAR: 2,
    SensorType.MONOVIDEO: 3,
    SensorType.STEREOVISION: 4,
    SensorType.FUSION: 12,
}
"""The model's sensor types -> TS 102 894-2 V2 SensorType (a fusion system is localAggregation)."""
_SENSOR_TYPE_OF_CODE = {v: k for k, v in _SENSOR_TYPE_CODE.items()}
_OBJECT_CLASS = {
    ObjectClass.VEHICLE: ("vehicleSubClass", 5),
    ObjectClass.PEDESTRIAN: ("vruSubClass", ("pedestrian", 1)),
    ObjectClass.CYCLIST: ("vruSubClass", ("bicyclistAndLightVruVehicle", 1)),
    ObjectClass.STATIC: ("otherSubClass", 1),
}
"""ObjectClass -> the CDD ObjectClass: passengerCar, ordinary-pedestrian, bicyclist,
singleObject."""
_CLASSIFICATION_CONFIDENCE = 100
"""ConfidenceLevel [%] of a classification: the simulator's classes are ground truth."""
STANDARD_LENGTH_12B = etsi.Quantity("StandardLength12b", "0.1 m", 10, 0, 4095)
"""A sensor's detection range (RadialShape.range) [m]; beyond 409.5 m saturates."""
CARTESIAN_COORDINATE = etsi.Quantity(
    "CartesianCoordinate",
    "0.01 m",
    1,
    -32_767,
    32_766,
    below=-32_768,
    above=32_767,
    note="scale 1: the caller passes centimetres",
)
"""A sensor's position offset (RadialShape.shapeReferencePoint) east / north [cm]."""
CARTESIAN_ANGLE_VALUE = etsi.Quantity(
    "CartesianAngleValue",
    "0.1 deg",
    1,
    0,
    3599,
    unavailable=3601,
    note="scale 1: the caller passes 0.1 deg",
)
COORDINATE_CONFIDENCE = etsi.Quantity(
    "CoordinateConfidence",
    "0.01 m",
    100,
    1,
    4094,
    above=4095,
    unavailable=4096,
    note="95 % half-width of a coordinate",
)
"""CartesianCoordinateWithConfidence.confidence [m]: 1.96 sigma of the coordinate."""
OBJECT_DIMENSION = etsi.Quantity(
    "ObjectDimensionValue", "0.1 m", 10, 1, 254, above=255, unavailable=256
)
"""ObjectDimension.value (CDD V2) [m]; an object without the dimension leaves it out."""
_Z95 = 1.959_963_984_540_054
"""Two-sided 95 % quantile of the normal distribution."""


def _angle_code(rad: float) -> int:
    """A CartesianAngleValue: counter-clockwise from the x axis (east), 0.1 deg, 0..3599."""
    if rad != rad or rad in (math.inf, -math.inf):
        return 3601
    return round(math.degrees(rad) % 360.0 * 10.0) % 3600


def _opening_angles(heading: float, fov: float) -> tuple[int, int]:
    """(horizontalOpeningAngleStart, ...End) of a sensor looking along `heading` over `fov`
    [rad]: the span is the fov in 0.1 deg, rounded once, and the end is the start plus it, so
    that decoding gives that span and encoding the decoded sensor gives the same codes. A span
    that rounds to 359.9 deg or more is the full circle (0, 3599): the decoder reads it as
    2 pi (a fov of 359.96 deg once rounded both ends to 180.0 deg, a span of 0)."""
    if fov != fov or fov >= 2.0 * math.pi - 1e-9:
        return 0, 3599
    start = _angle_code(heading - 0.5 * fov)
    if start > 3599 or fov < 0.0:  # a heading that is not finite, or a negative fov: as before
        return start, _angle_code(heading + 0.5 * fov)
    span = round(math.degrees(fov) * 10.0)
    if span >= 3599:
        return 0, 3599
    return start, (start + span) % 3600


def _angle_si(code: int) -> float:
    if code >= 3600:
        return math.nan
    d = code / 10.0
    return math.radians(d - 360.0 if d >= 180.0 else d)


def _wrap(container: str, value: Any) -> dict:
    data = spec().encode(
        _CONTAINER_TYPE[container], value, check_constraints=False, check_types=False
    )
    return {"containerId": _CONTAINER_ID[container], "containerData": data}


def cpm_value(m: Cpm) -> dict:
    """The asn1tools value of a CPM (containers encoded into their open types)."""
    w = conv.cpm_to_wire(m, _MSGPACK)
    rsu = w.station_type == StationType.ROAD_SIDE_UNIT
    containers = [
        _wrap("originatingRsuContainer", {})
        if rsu
        else _wrap(
            "originatingVehicleContainer",
            {"orientationAngle": {"value": w.heading_value, "confidence": 127}},
        )
    ]
    if m.sensors:
        infos = []
        for s, ws in zip(m.sensors, w.sensors):
            start, end = _opening_angles(s.heading, s.fov)
            infos.append(
                {
                    "sensorId": ws.sensor_id,
                    "sensorType": _SENSOR_TYPE_CODE[ws.sensor_type],
                    "perceptionRegionShape": (
                        "radial",
                        {
                            "shapeReferencePoint": {
                                "xCoordinate": CARTESIAN_COORDINATE.encode(ws.x_coordinate),
                                "yCoordinate": CARTESIAN_COORDINATE.encode(ws.y_coordinate),
                            },
                            "range": STANDARD_LENGTH_12B.encode(s.range),
                            "horizontalOpeningAngleStart": start,
                            "horizontalOpeningAngleEnd": end,
                        },
                    ),
                    "shadowingApplies": True,
                }
            )
        containers.append(_wrap("sensorInformationContainer", infos))
    if m.objects:
        objects = []
        for o, wo in zip(m.objects, w.objects):
            sx = math.sqrt(o.pos_cov[0]) if o.pos_cov[0] > 0.0 else 0.0
            sy = math.sqrt(o.pos_cov[1]) if o.pos_cov[1] > 0.0 else 0.0
            obj: dict = {
                "objectId": wo.object_id,
                "measurementDeltaTime": wo.measurement_delta_time,
                "position": {
                    "xCoordinate": {
                        "value": wo.x_coordinate,
                        "confidence": COORDINATE_CONFIDENCE.encode(_Z95 * sx),
                    },
                    "yCoordinate": {
                        "value": wo.y_coordinate,
                        "confidence": COORDINATE_CONFIDENCE.encode(_Z95 * sy),
                    },
                },
                "velocity": (
                    "cartesianVelocity",
                    {
                        "xVelocity": {"value": wo.x_velocity, "confidence": 127},
                        "yVelocity": {"value": wo.y_velocity, "confidence": 127},
                    },
                ),
                "acceleration": (
                    "cartesianAcceleration",
                    {
                        "xAcceleration": {"value": wo.x_acceleration, "confidence": 102},
                        "yAcceleration": {"value": wo.y_acceleration, "confidence": 102},
                    },
                ),
                "angles": {"zAngle": {"value": _angle_code(o.heading), "confidence": 127}},
                "classification": [
                    {
                        "objectClass": _OBJECT_CLASS[wo.classification],
                        "confidence": _CLASSIFICATION_CONFIDENCE,
                    }
                ],
            }
            if wo.object_dimension_length > 0:  # 0.05 m or more; else left out
                obj["objectDimensionX"] = {
                    "value": OBJECT_DIMENSION.encode(o.length),
                    "confidence": 32,
                }
            if wo.object_dimension_width > 0:
                obj["objectDimensionY"] = {
                    "value": OBJECT_DIMENSION.encode(o.width),
                    "confidence": 32,
                }
            objects.append(obj)
        containers.append(
            _wrap(
                "perceivedObjectContainer",
                {"numberOfPerceivedObjects": min(len(objects), 255), "perceivedObjects": objects},
            )
        )
    return {
        "header": {
            "protocolVersion": PROTOCOL_VERSION,
            "messageId": MESSAGE_ID["cpm"],
            "stationId": w.station_id,
        },
        "payload": {
            "managementContainer": {
                "referenceTime": w.generation_time_ms,
                "referencePosition": _reference_position(w.latitude, w.longitude, 4095),
            },
            "cpmContainers": containers,
        },
    }


def _object_class(v: tuple) -> ObjectClass:
    kind, sub = v
    if kind == "vehicleSubClass":
        return ObjectClass.VEHICLE
    if kind == "vruSubClass":
        return ObjectClass.PEDESTRIAN if sub[0] == "pedestrian" else ObjectClass.CYCLIST
    return ObjectClass.STATIC


def _variance(code: int) -> float:
    sigma = COORDINATE_CONFIDENCE.decode(code) / _Z95
    return 0.0 if code == 1 else sigma * sigma


def cpm_from_value(v: dict, to_xy: Callable | None, t_ref: float | None) -> Cpm:
    mg = v["payload"]["managementContainer"]
    pos = mg["referencePosition"]
    latitude = etsi.LATITUDE.decode(pos["latitude"])
    longitude = etsi.LONGITUDE.decode(pos["longitude"])
    x0, y0 = _xy(to_xy, latitude, longitude)
    station_type, heading = StationType.UNKNOWN, math.nan
    sensors: list = []
    objects: list = []
    for c in v["payload"]["cpmContainers"]:
        name = _CONTAINER_OF_ID.get(c["containerId"])
        if name not in _CONTAINER_TYPE:
            continue  # a perception region container or a later addition: skipped whole
        data = spec().decode(_CONTAINER_TYPE[name], c["containerData"])
        if name == "originatingRsuContainer":
            station_type = StationType.ROAD_SIDE_UNIT
        elif name == "originatingVehicleContainer":
            heading = etsi.HEADING.decode(min(data["orientationAngle"]["value"], 3601))
        elif name == "sensorInformationContainer":
            for s in data:
                kind, shape = s.get("perceptionRegionShape", (None, None))
                if kind != "radial":
                    continue
                start, end = (
                    shape["horizontalOpeningAngleStart"],
                    shape["horizontalOpeningAngleEnd"],
                )
                span = (end - start) % 3600
                fov = 2.0 * math.pi if span >= 3599 else math.radians(span / 10.0)
                ref = shape.get("shapeReferencePoint", {"xCoordinate": 0, "yCoordinate": 0})
                sensors.append(
                    SensorInfo(
                        sensor_id=s["sensorId"],
                        sensor_type=_SENSOR_TYPE_OF_CODE.get(s["sensorType"], SensorType.UNDEFINED),
                        x=x0 + ref["xCoordinate"] / 100.0,
                        y=y0 + ref["yCoordinate"] / 100.0,
                        range=STANDARD_LENGTH_12B.decode(shape["range"]),
                        heading=0.0
                        if span >= 3599
                        else wrap_angle(math.radians((start + span / 2.0) / 10.0)),
                        fov=fov,
                    )
                )
        else:
            for o in data["perceivedObjects"]:
                p = o["position"]
                vel = o.get("velocity", ("cartesianVelocity", None))
                acc = o.get("acceleration", ("cartesianAcceleration", None))
                vx = vy = ax = ay = math.nan
                if vel[0] == "cartesianVelocity" and vel[1] is not None:
                    vx = etsi.VELOCITY_COMPONENT.decode(vel[1]["xVelocity"]["value"])
                    vy = etsi.VELOCITY_COMPONENT.decode(vel[1]["yVelocity"]["value"])
                if acc[0] == "cartesianAcceleration" and acc[1] is not None:
                    ax = etsi.ACCELERATION_COMPONENT.decode(acc[1]["xAcceleration"]["value"])
                    ay = etsi.ACCELERATION_COMPONENT.decode(acc[1]["yAcceleration"]["value"])
                classes = o.get("classification")
                objects.append(
                    PerceivedObject(
                        object_id=o.get("objectId", 0),
                        measurement_delta_time=o["measurementDeltaTime"] / 1000.0,
                        x=x0 + p["xCoordinate"]["value"] / 100.0,
                        y=y0 + p["yCoordinate"]["value"] / 100.0,
                        vx=vx,
                        vy=vy,
                        ax=ax,
                        ay=ay,
                        heading=_angle_si(o["angles"]["zAngle"]["value"])
                        if "angles" in o
                        else math.nan,
                        length=OBJECT_DIMENSION.decode(o["objectDimensionX"]["value"])
                        if "objectDimensionX" in o
                        else 0.0,
                        width=OBJECT_DIMENSION.decode(o["objectDimensionY"]["value"])
                        if "objectDimensionY" in o
                        else 0.0,
                        classification=_object_class(
                            max(classes, key=lambda c: c["confidence"])["objectClass"]
                        )
                        if classes
                        else ObjectClass.VEHICLE,
                        pos_cov=(
                            _variance(p["xCoordinate"]["confidence"]),
                            _variance(p["yCoordinate"]["confidence"]),
                            0.0,
                        ),
                    )
                )
    return Cpm(
        station_id=v["header"]["stationId"],
        station_type=station_type,
        generation_time=etsi.TIMESTAMP_ITS.decode(mg["referenceTime"]),
        x=x0,
        y=y0,
        latitude=latitude,
        longitude=longitude,
        heading=0.0 if station_type is StationType.ROAD_SIDE_UNIT else heading,
        sensors=tuple(sensors),
        objects=tuple(objects),
    )


# --- the codec ---------------------------------------------------------------------------------

_TO_VALUE = {Cam: ("cam", cam_value), Denm: ("denm", denm_value), Cpm: ("cpm", cpm_value)}
_FROM_VALUE = {"cam": cam_from_value, "denm": denm_from_value, "cpm": cpm_from_value}
_CLASS_OF_KIND = {"cam": Cam, "denm": Denm, "cpm": Cpm}


def message_kind(data: bytes) -> str:
    """ "cam", "denm" or "cpm", from the ItsPduHeader at the start of a payload.

    :raises CodecError: a payload too short for the header, or of another protocol version or
        message
    """
    if len(data) < 6:
        raise CodecError(f"a UPER payload of {len(data)} bytes is shorter than an ItsPduHeader")
    version, msg_id = data[0], data[1]
    kind = _KIND_OF_ID.get(msg_id)
    if kind is None:
        raise CodecError(f"ItsPduHeader messageID {msg_id} is not a CAM, DENM or CPM")
    if version != PROTOCOL_VERSION:
        raise CodecError(
            f"a {kind.upper()} of protocolVersion {version}; this codec reads "
            f"version {PROTOCOL_VERSION}"
        )
    return kind


def encode(m: Cam | Cpm | Denm, *, lane_count: Callable[[str], int | None] | None = None) -> bytes:
    """One message in UPER.

    :param lane_count: edge id -> its number of lanes, for a DENM's closed lanes (None: they
        are not sent; see `driving_lane_status`)

    :raises TypeError: for anything but a Cam, Cpm or Denm
    :raises CodecError: for a value no ETSI element can carry (an identifier out of its range,
        more than 40 path points, ...)
    """
    try:
        kind, to_value = _TO_VALUE[m.__class__]
    except KeyError:
        raise TypeError(
            f"the etsi-uper codec carries Cam, Cpm and Denm, not {m.__class__.__name__}"
        ) from None
    try:
        value = denm_value(m, lane_count) if kind == "denm" else to_value(m)
    except CodecError as exc:
        raise CodecError(f"cannot encode a {m.__class__.__name__}: {exc}") from None
    try:
        return spec().encode(_PDU[kind], value, check_constraints=False, check_types=False)
    except Exception as exc:  # a value the converters let through; a bug, named
        raise CodecError(f"cannot encode a {m.__class__.__name__} in UPER: {exc}") from exc


def decode(
    data: bytes,
    expect: type | None = None,
    *,
    to_xy: Callable | None = None,
    t_ref: float | None = None,
) -> Cam | Cpm | Denm:
    """One message back from UPER.

    :param expect: Cam, Cpm or Denm: the payload must be one; None: any of them
    :param to_xy: callable(latitude, longitude) -> (x, y) in the net frame; None: x, y are NaN
    :param t_ref: a time [s] near the generation (e.g. the reception time): the full time of a
        CAM's or CPM's generationDeltaTime is the one nearest to it; None: generationDeltaTime
        as it is [ms mod 65536 -> s]
    :raises CodecError: a payload that is not a CAM, DENM or CPM of the versions above (of type
        `expect`)
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise CodecError(f"a payload is bytes, not {data.__class__.__name__}")
    data = bytes(data)
    kind = message_kind(data)
    if expect is not None and _CLASS_OF_KIND[kind] is not expect:
        raise CodecError(f"expected a {expect.__name__}, got a {kind.upper()}")
    if kind not in _FROM_VALUE:
        raise CodecError(f"the {kind.upper()} is not readable by this build of the codec")
    try:
        value = spec().decode(_PDU[kind], data)
    except Exception as exc:  # asn1tools' DecodeError, and what a truncated payload raises
        raise CodecError(f"malformed {kind.upper()}: {exc}") from None
    try:
        return _FROM_VALUE[kind](value, to_xy, t_ref)
    except CodecError:
        raise
    except Exception as exc:
        raise CodecError(f"invalid {kind.upper()}: {exc!r}") from exc
