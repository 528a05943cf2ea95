"""Wire structs: the five payloads as msgspec Structs, declared once, built in two families.

The declarations below are templates. `build_family` turns them into concrete Struct types:

- the **msgpack** family: ``array_like`` Structs (a payload is a positional array, the fastest and
  smallest msgspec layout), float64 scalars as msgpack floats, float64 arrays as raw
  little-endian bytes (``bin``);
- the **json** family: objects with named fields (what a planner in another language parses, and
  what `json_schema` describes), float64 arrays as lists, and the non-finite floats that JSON
  lacks spelled ``"inf"``, ``"-inf"``, ``"nan"``.

Every payload is a tagged Struct: ``["cam", 1, ...]`` in msgpack, ``{"type": "cam", "version": 1,
...}`` in JSON; the tag comes first and the wire version second, in every version to come, so a
decoder can always say which version a payload it cannot read is of. The V2X messages keep their
tag and version when they sit inside a PlanRequest's deliveries (a message is the same bytes
wherever it travels).

V2X field names are the ETSI data elements in snake case (``speed_value`` is Speed.speedValue)
and carry ETSI integers (`v2x.codec_etsi`); the EVENTS extensions say their unit in the name
(``x_cm``, ``generation_time_ms``). PlanRequest / Trajectory fields keep the dataclasses' names
and SI units.
"""

from __future__ import annotations

import types
import typing
from typing import Annotated, Literal, Union

import msgspec
from msgspec import Meta, Struct

from . import codec_etsi as etsi
from .messages import CauseCode, DriveDirection, PlatoonRole, SensorType, StationType
from .plan import ObjectClass, TrajectoryStatus


class F64:
    """Template marker: a float64 scalar (msgpack float; JSON number or "inf"/"-inf"/"nan")."""


class F64Array:
    """Template marker: a 1-D float64 array (msgpack raw little-endian bytes; JSON list)."""


JSON_FLOAT = Union[float, Literal["inf", "-inf", "nan"]]
"""A float64 in JSON: a number, or one of the strings for the values JSON has no number for."""

StationId = etsi.ident_wire("StationID", etsi.STATION_ID_MAX)
Version = Annotated[int, Meta(description="wire version (v2x.plan.WIRE_VERSION)")]

# --- CAM (EN 302 637-2) -----------------------------------------------------------------------


class PathPoint(Struct):
    """PathPoint; each offset is to the previous point (the first: to the reference position)."""

    delta_latitude: etsi.DELTA_LATITUDE.wire
    """pathPosition.deltaLatitude [0.1 microdegree]."""
    delta_longitude: etsi.DELTA_LONGITUDE.wire
    """pathPosition.deltaLongitude [0.1 microdegree]."""
    path_delta_time: etsi.PATH_DELTA_TIME.wire
    """pathDeltaTime [10 ms] since the previous point."""


class CamLowFrequency(Struct):
    """BasicVehicleContainerLowFrequency."""

    vehicle_role: etsi.ident_wire("VehicleRole", 15)
    exterior_lights: etsi.ident_wire("ExteriorLights (BIT STRING SIZE(8) as an integer)", 255)
    path_history: Annotated[list[PathPoint], Meta(max_length=40, description="PathHistory")]
    platoon_role: PlatoonRole
    """EVENTS extension (no platoon field in CAM V1.4.1)."""


class Cam(Struct, tag="cam", tag_field="type"):
    """CAM: ItsPduHeader, BasicContainer, BasicVehicleContainerHighFrequency, [LowFrequency]."""

    version: Version
    station_id: StationId
    """ItsPduHeader.stationID."""
    station_type: StationType
    """BasicContainer.stationType."""
    generation_delta_time: etsi.GENERATION_DELTA_TIME_WIRE
    """CoopAwareness.generationDeltaTime."""
    generation_time_ms: etsi.TIMESTAMP_ITS.wire
    """EVENTS extension: the full simulation time of generation [ms]."""
    x_cm: etsi.NET_COORDINATE.wire
    """EVENTS extension: net-frame x [cm]."""
    y_cm: etsi.NET_COORDINATE.wire
    latitude: etsi.LATITUDE.wire
    """BasicContainer.referencePosition.latitude."""
    longitude: etsi.LONGITUDE.wire
    semi_major_confidence: etsi.SEMI_AXIS_LENGTH.wire
    """referencePosition.positionConfidenceEllipse.semiMajorConfidence. The model's ellipse is a
    circle, so semiMinorConfidence would repeat it and semiMajorOrientation means nothing: not
    sent."""
    heading_value: etsi.HEADING.wire
    """heading.headingValue."""
    heading_confidence: etsi.HEADING_CONFIDENCE.wire
    speed_value: etsi.SPEED_VALUE.wire
    """speed.speedValue."""
    speed_confidence: etsi.SPEED_CONFIDENCE.wire
    drive_direction: DriveDirection
    vehicle_length_value: etsi.VEHICLE_LENGTH_VALUE.wire
    """vehicleLength.vehicleLengthValue."""
    vehicle_width: etsi.VEHICLE_WIDTH.wire
    longitudinal_acceleration_value: etsi.ACCELERATION_VALUE.wire
    curvature_value: etsi.CURVATURE_VALUE.wire
    yaw_rate_value: etsi.YAW_RATE_VALUE.wire
    low_frequency: CamLowFrequency | None = None
    """lowFrequencyContainer, when included."""


# --- CPM (TS 103 324) -------------------------------------------------------------------------


class SensorInfo(Struct):
    """SensorInformation with a circular-sector detection area."""

    sensor_id: etsi.ident_wire("SensorInformation.sensorId", 255)
    sensor_type: SensorType
    x_coordinate: etsi.CARTESIAN_COORDINATE_LARGE.wire
    """Sensor position east of the station's reference position [cm]."""
    y_coordinate: etsi.CARTESIAN_COORDINATE_LARGE.wire
    """North of the reference position [cm]."""
    range: etsi.RANGE.wire
    boresight: etsi.HEADING.wire
    """The sector's centre line as a HeadingValue."""
    opening_angle: etsi.OPENING_ANGLE.wire


class PerceivedObject(Struct):
    """PerceivedObject, position and motion relative to the originating station."""

    object_id: etsi.ident_wire("PerceivedObject.objectId", 65_535)
    measurement_delta_time: etsi.MEASUREMENT_DELTA_TIME.wire
    x_coordinate: etsi.CARTESIAN_COORDINATE_LARGE.wire
    """position.xCoordinate: east of the station's reference position [cm]."""
    y_coordinate: etsi.CARTESIAN_COORDINATE_LARGE.wire
    """position.yCoordinate: north [cm]."""
    x_velocity: etsi.VELOCITY_COMPONENT.wire
    y_velocity: etsi.VELOCITY_COMPONENT.wire
    x_acceleration: etsi.ACCELERATION_COMPONENT.wire
    y_acceleration: etsi.ACCELERATION_COMPONENT.wire
    heading_value: etsi.HEADING.wire
    """The object's orientation as a HeadingValue (north, clockwise), like the CAM's."""
    object_dimension_length: etsi.OBJECT_DIMENSION_VALUE.wire
    """planarObjectDimension1."""
    object_dimension_width: etsi.OBJECT_DIMENSION_VALUE.wire
    """planarObjectDimension2."""
    classification: ObjectClass
    """Class with the highest confidence, by the model's enum value."""
    var_x_cm2: etsi.POSITION_VARIANCE.wire
    var_y_cm2: etsi.POSITION_VARIANCE.wire
    cov_xy_cm2: etsi.POSITION_COVARIANCE.wire


class Cpm(Struct, tag="cpm", tag_field="type"):
    """CPM: header, management container, originating-station container, sensors, objects."""

    version: Version
    station_id: StationId
    station_type: StationType
    generation_delta_time: etsi.GENERATION_DELTA_TIME_WIRE
    generation_time_ms: etsi.TIMESTAMP_ITS.wire
    x_cm: etsi.NET_COORDINATE.wire
    y_cm: etsi.NET_COORDINATE.wire
    latitude: etsi.LATITUDE.wire
    """ManagementContainer.referencePosition.latitude."""
    longitude: etsi.LONGITUDE.wire
    heading_value: etsi.HEADING.wire
    """The originating station's heading."""
    sensors: Annotated[
        list[SensorInfo], Meta(max_length=128, description="SensorInformationContainer")
    ]
    objects: Annotated[
        list[PerceivedObject], Meta(max_length=255, description="PerceivedObjectContainer")
    ]


# --- DENM (EN 302 637-3) ----------------------------------------------------------------------


class Denm(Struct, tag="denm", tag_field="type"):
    """DENM: header, management container, situation container, road-works container."""

    version: Version
    station_id: StationId
    station_type: StationType
    originating_station_id: StationId
    """ManagementContainer.actionID.originatingStationID."""
    sequence_number: etsi.ident_wire("ActionID.sequenceNumber", 65_535)
    detection_time: etsi.TIMESTAMP_ITS.wire
    """ManagementContainer.detectionTime [ms simulation time]."""
    reference_time: etsi.TIMESTAMP_ITS.wire
    """ManagementContainer.referenceTime."""
    x_cm: etsi.NET_COORDINATE.wire
    y_cm: etsi.NET_COORDINATE.wire
    latitude: etsi.LATITUDE.wire
    """ManagementContainer.eventPosition.latitude."""
    longitude: etsi.LONGITUDE.wire
    cause_code: CauseCode
    """SituationContainer.eventType.causeCode."""
    sub_cause_code: etsi.ident_wire("SubCauseCodeType", 255)
    relevance_distance: etsi.RELEVANCE_DISTANCE.wire
    validity_duration: etsi.VALIDITY_DURATION.wire
    termination: Literal[0, 1] | None
    """ManagementContainer.termination: 0 isCancellation, 1 isNegation, absent (null) for a new
    or updated event."""
    closed_lanes: list[str]
    """RoadWorksContainerExtended.closedLanes, as SUMO lane ids (ETSI: a lane bit string)."""
    event_extent_cm: etsi.EVENT_EXTENT.wire


# --- PlanRequest / Trajectory (v2x.plan) --------------------------------------------------------


class EgoState(Struct):
    x: F64
    y: F64
    heading: F64
    speed: F64
    accel: F64
    steer: F64
    length: F64
    width: F64
    wheelbase: F64
    rear_to_cog: F64
    cog_to_front: F64
    yaw_rate: F64 = 0.0
    lateral_speed: F64 = 0.0


class ObjectState(Struct):
    id: str
    cls: ObjectClass
    x: F64
    y: F64
    heading: F64
    speed: F64
    accel: F64
    length: F64
    width: F64
    pos_var: F64


class Crossing(Struct):
    s_in: F64
    s_out: F64
    x: F64Array
    y: F64Array


class ReferenceWindow(Struct):
    s: F64Array
    x: F64Array
    y: F64Array
    heading: F64Array
    curvature: F64Array
    b_left: F64Array
    b_right: F64Array
    speed_limit: F64Array
    route_length: F64
    crossings: list[Crossing] = []


class Delivery(Struct):
    sender: StationId
    t_sent: F64
    t_received: F64
    message: Cam | Cpm | Denm


class PlanRequest(Struct, tag="plan_request", tag_field="type"):
    version: Version
    run: str
    ego_id: str
    seq: int
    t: F64
    ego: EgoState
    target_speed: F64
    reference: ReferenceWindow
    objects: list[ObjectState]
    map_version: int
    friction: F64
    v2x: list[Delivery]


class PlannerCycle(Struct):
    events: list[str] = []
    solver_times: list[F64] = []
    statuses: dict[str, int] = {}
    chosen: dict[str, int] = {}


class Trajectory(Struct, tag="trajectory", tag_field="type"):
    version: Version
    t: F64Array
    x: F64Array
    y: F64Array
    heading: F64Array
    speed: F64Array
    accel: F64Array
    curvature: F64Array
    planner_id: str = ""
    solve_time: F64 = 0.0
    status: TrajectoryStatus = TrajectoryStatus.OK
    ego_id: str = ""
    seq: int = -1
    controls: dict[str, F64Array] = {}
    cycle: PlannerCycle | None = None


TEMPLATES: tuple[type[Struct], ...] = (
    PathPoint,
    CamLowFrequency,
    Cam,
    SensorInfo,
    PerceivedObject,
    Cpm,
    Denm,
    EgoState,
    ObjectState,
    Crossing,
    ReferenceWindow,
    Delivery,
    PlanRequest,
    PlannerCycle,
    Trajectory,
)
"""Every template, by name in a family."""


def build_family(
    name: str, *, array_like: bool, leaves: dict[type, object]
) -> types.SimpleNamespace:
    """Concrete Struct types for every template.

    :param name: the family's name (for the types' module-qualified names)
    :param array_like: positional arrays (msgpack) or objects with named fields (JSON)
    :param leaves: what each template marker (`F64`, `F64Array`) becomes
    :return: a namespace with one attribute per template name
    """
    built: dict[type, type] = {}

    def rewrite(tp: object) -> object:
        if tp in leaves:
            return leaves[tp]
        if isinstance(tp, type) and issubclass(tp, Struct):
            return mirror(tp)
        origin, args = typing.get_origin(tp), typing.get_args(tp)
        if origin is Annotated:
            return Annotated[(rewrite(args[0]), *tp.__metadata__)]  # type: ignore[attr-defined]
        if origin is Union or origin is types.UnionType:
            return Union[tuple(rewrite(a) for a in args)]
        if origin in (list, dict, tuple):
            return origin[tuple(rewrite(a) for a in args)]
        return tp

    def mirror(tmpl: type[Struct]) -> type[Struct]:
        if tmpl not in built:
            fields = []
            for f in msgspec.structs.fields(tmpl):
                if f.default is not msgspec.NODEFAULT:
                    fields.append((f.name, rewrite(f.type), f.default))
                elif f.default_factory is not msgspec.NODEFAULT:
                    fields.append(
                        (f.name, rewrite(f.type), msgspec.field(default_factory=f.default_factory))
                    )
                else:
                    fields.append((f.name, rewrite(f.type)))
            cfg = tmpl.__struct_config__
            built[tmpl] = msgspec.defstruct(
                tmpl.__name__,
                fields,
                array_like=array_like,
                forbid_unknown_fields=True,
                tag=cfg.tag,
                tag_field=cfg.tag_field,
                module=f"{__name__}.{name}",
            )
            built[tmpl].__doc__ = tmpl.__doc__
        return built[tmpl]

    return types.SimpleNamespace(**{t.__name__: mirror(t) for t in TEMPLATES})


MSGPACK = build_family("msgpack", array_like=True, leaves={F64: float, F64Array: bytes})
"""The msgpack family."""
JSON = build_family("json", array_like=False, leaves={F64: JSON_FLOAT, F64Array: list[JSON_FLOAT]})
"""The JSON family."""

TAGS: dict[str, str] = {
    t.__name__: t.__struct_config__.tag for t in (Cam, Cpm, Denm, PlanRequest, Trajectory)
}
"""Template name -> type tag on the wire."""
