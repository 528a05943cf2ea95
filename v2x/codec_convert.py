"""Converters between the SI dataclasses (`v2x.messages`, `v2x.plan`) and the wire structs.

One pair per payload type, written once for both wire families (`v2x.codec_wire`): a converter
takes the family `W` and builds ``W.Cam(...)`` etc.; the families differ only in struct layout and
in how float64 scalars and arrays are spelled (`Leaves`).

V2X messages become ETSI integers here (`v2x.codec_etsi`); PlanRequest and Trajectory keep their
float64 values exactly. Two choices of layout:

- **Path history in 0.1-microdegree deltas** (the ETSI PathPoint), not centimetres: a CAM's path
  then has the resolution and range a real one has (1.1 cm north, 1.1 cm * cos(latitude) east,
  each step at most 131071 units), which is what planners downstream should see. The metres of
  the model are converted with the WGS84 radii at the station's *encoded* latitude, so encoder
  and decoder use the same scale. As ETSI has it, each point is an offset to the previous one and
  its pathDeltaTime the time since the previous one; each step is taken from the previous
  *reconstructed* point, so rounding does not accumulate along the path (a step beyond the
  element's range saturates, and the points after it stay relative to where it ended).
- **CPM positions as centimetre offsets** to the station's reference position (TS 103 324
  xCoordinate / yCoordinate, east / north; SUMO's projected nets are east / north aligned), taken
  between centimetre-rounded positions, so an object comes back on the same centimetre grid as
  the station (the net-frame reference position travels as an EVENTS extension in cm).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import operator
from typing import Any, Callable, NamedTuple

import numpy as np

from . import codec_etsi as etsi
from .codec_errors import CodecError, WireVersionError
from .messages import (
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
from .plan import (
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

_check_ident = etsi.check_ident
_check_enum = etsi.check_enum
_SID = etsi.STATION_ID_MAX
_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


# --- leaves: float64 scalars and arrays -------------------------------------------------------


class Leaves(NamedTuple):
    """How a wire family spells float64 scalars and arrays."""

    f: Callable[[Any], Any]
    """float -> wire."""
    a: Callable[[np.ndarray], Any]
    """float64 array -> wire."""
    uf: Callable[[Any], float]
    """wire -> float."""
    ua: Callable[[Any], np.ndarray]
    """wire -> float64 array (the dataclasses copy it and make it read-only)."""


def _f64(x: Any) -> float:
    if x.__class__ is float:
        return x
    if isinstance(x, numbers.Real) and not isinstance(x, bool):
        return float(x)
    raise CodecError(f"expected a float, got {x!r}")


def _identity(x: Any) -> Any:
    return x


def _array_to_bytes(arr: np.ndarray) -> bytes:
    return np.ascontiguousarray(arr, dtype="<f8").tobytes()


def _array_from_bytes(data: bytes) -> np.ndarray:
    if len(data) % 8:
        raise CodecError(f"a float64 array of {len(data)} bytes (not a multiple of 8)")
    return np.frombuffer(data, dtype="<f8")


_NONFINITE = {math.inf: "inf", -math.inf: "-inf"}


def _json_float(x: Any) -> float | str:
    x = _f64(x)
    if x - x == 0.0:  # finite
        return x
    return _NONFINITE.get(x, "nan")


def _json_array(arr: np.ndarray) -> list:
    values = np.asarray(arr, dtype=np.float64).tolist()
    if not np.isfinite(arr).all():
        values = [_json_float(v) for v in values]
    return values


def _float_from_json(x: float | str) -> float:
    return float(x)  # the wire type admits only numbers and "inf" / "-inf" / "nan"


def _array_from_json(values: list) -> np.ndarray:
    if any(v.__class__ is str for v in values):
        values = [float(v) for v in values]
    return np.array(values, dtype=np.float64)


MSGPACK_LEAVES = Leaves(f=_f64, a=_array_to_bytes, uf=_identity, ua=_array_from_bytes)
"""float64 as msgpack floats, arrays as raw little-endian bytes."""
JSON_LEAVES = Leaves(f=_json_float, a=_json_array, uf=_float_from_json, ua=_array_from_json)
"""float64 as JSON numbers ("inf", "-inf", "nan" for the others), arrays as lists."""


def _constructor(cls: type) -> Callable[..., Any]:
    """``cls(**fields)``, fast: for a frozen dataclass whose ``__init__`` only assigns its fields,
    the instance dict is filled directly, as `pickle` and `copy` do (a CAM's dataclass
    ``__init__`` alone takes 2.5 us, a third of a CAM's encode + decode). Every field must be
    given. A class with ``__post_init__``, slots or ``init=False`` fields, or that is no
    dataclass, gets ``cls`` itself (the tests check that both build the same objects).
    """
    if (
        not dataclasses.is_dataclass(cls)
        or hasattr(cls, "__post_init__")
        or "__slots__" in cls.__dict__
        or not all(f.init for f in dataclasses.fields(cls))
    ):
        return cls
    new, names = object.__new__, [f.name for f in dataclasses.fields(cls)]

    def build(**fields: Any) -> Any:
        obj = new(cls)
        obj.__dict__.update(fields)
        return obj

    build.__doc__ = f"{cls.__name__}({', '.join(names)}) without its __init__."
    return build


def _check_str(x: Any, what: str) -> str:
    if x.__class__ is str:
        return x
    raise CodecError(f"{what} must be a str, got {x!r}")


def _check_int(x: Any, what: str) -> int:
    if x.__class__ is not int:
        if isinstance(x, bool):
            raise CodecError(f"{what} must be an integer, got {x!r}")
        try:
            x = operator.index(x)
        except TypeError:
            raise CodecError(f"{what} must be an integer, got {x!r}") from None
    if not _INT64_MIN <= x <= _INT64_MAX:
        raise CodecError(f"{what} = {x} does not fit a 64-bit integer")
    return x


_Cam, _CamLowFrequency, _PathPoint = map(_constructor, (Cam, CamLowFrequency, PathPoint))
_Cpm, _SensorInfo, _PerceivedObject = map(_constructor, (Cpm, SensorInfo, PerceivedObject))
_Denm, _Delivery = map(_constructor, (Denm, Delivery))
_EgoState, _ObjectState, _PlanRequest = map(_constructor, (EgoState, ObjectState, PlanRequest))


def _check_version(version: int, what: str) -> None:
    if version != WIRE_VERSION:
        raise CodecError(f"{what}.version is {version}; this codec writes version {WIRE_VERSION}")


def _check_generation_time(w: Any) -> None:
    if w.generation_delta_time != w.generation_time_ms % 65536:
        raise CodecError(
            f"generationDeltaTime {w.generation_delta_time} does not match the "
            f"generation time of {w.generation_time_ms} ms"
        )


# --- CAM --------------------------------------------------------------------------------------

# The element converters, bound once (a CAM is on the hot path: tens of thousands a second).
_TIMESTAMP, _TIMESTAMP_SI = etsi.TIMESTAMP_ITS.encode, etsi.TIMESTAMP_ITS.decode
_NET, _NET_SI = etsi.NET_COORDINATE.encode, etsi.NET_COORDINATE.decode
_LAT, _LAT_SI = etsi.LATITUDE.encode, etsi.LATITUDE.decode
_LON, _LON_SI = etsi.LONGITUDE.encode, etsi.LONGITUDE.decode
_HEADING, _HEADING_SI = etsi.HEADING.encode, etsi.HEADING.decode
_SEMI_AXIS, _SEMI_AXIS_SI = etsi.SEMI_AXIS_LENGTH.encode, etsi.SEMI_AXIS_LENGTH.decode
_HEADING_CONF, _HEADING_CONF_SI = etsi.HEADING_CONFIDENCE.encode, etsi.HEADING_CONFIDENCE.decode
_SPEED, _SPEED_SI = etsi.SPEED_VALUE.encode, etsi.SPEED_VALUE.decode
_SPEED_CONF, _SPEED_CONF_SI = etsi.SPEED_CONFIDENCE.encode, etsi.SPEED_CONFIDENCE.decode
_LENGTH, _LENGTH_SI = etsi.VEHICLE_LENGTH_VALUE.encode, etsi.VEHICLE_LENGTH_VALUE.decode
_WIDTH, _WIDTH_SI = etsi.VEHICLE_WIDTH.encode, etsi.VEHICLE_WIDTH.decode
_ACCEL, _ACCEL_SI = etsi.ACCELERATION_VALUE.encode, etsi.ACCELERATION_VALUE.decode
_CURVATURE, _CURVATURE_SI = etsi.CURVATURE_VALUE.encode, etsi.CURVATURE_VALUE.decode
_YAW_RATE, _YAW_RATE_SI = etsi.YAW_RATE_VALUE.encode, etsi.YAW_RATE_VALUE.decode


def _path_history_to_wire(points: tuple[PathPoint, ...], latitude: int, W: Any) -> list:
    if len(points) > 40:
        raise CodecError(f"a PathHistory has at most 40 points, got {len(points)}")
    k_north, k_east = etsi.path_units(latitude)
    delta_lat, delta_lon, delta_t = (
        etsi.DELTA_LATITUDE.encode,
        etsi.DELTA_LONGITUDE.encode,
        etsi.PATH_DELTA_TIME.encode,
    )
    out = []
    n = e = t = 0  # the previous point as the decoder will reconstruct it [wire units]
    for p in points:
        if p.dx != p.dx or p.dy != p.dy:
            raise CodecError("a PathPoint offset is NaN (DeltaLatitude/-Longitude need a value)")
        dn = delta_lat(p.dy / k_north - n)
        de = delta_lon(p.dx / k_east - e)
        dt = delta_t(p.dt * 100.0 - t)
        n, e, t = n + dn, e + de, t + dt
        out.append(W.PathPoint(dn, de, dt))
    return out


def _path_history_from_wire(points: list, latitude: int) -> tuple[PathPoint, ...]:
    k_north, k_east = etsi.path_units(latitude)
    out = []
    n = e = t = 0
    for w in points:
        n += w.delta_latitude
        e += w.delta_longitude
        t += w.path_delta_time
        out.append(_PathPoint(dx=e * k_east, dy=n * k_north, dt=t / 100.0))
    return tuple(out)


def cam_to_wire(m: Cam, W: Any) -> Any:
    t_ms = _TIMESTAMP(m.generation_time)
    latitude = _LAT(m.latitude)
    lf = m.low_frequency
    if lf is not None:
        lf = W.CamLowFrequency(
            _check_ident(lf.vehicle_role, 15, "CamLowFrequency.vehicle_role"),
            _check_ident(lf.exterior_lights, 255, "CamLowFrequency.exterior_lights"),
            _path_history_to_wire(lf.path_history, latitude, W),
            _check_enum(lf.platoon_role, PlatoonRole, "CamLowFrequency.platoon_role"),
        )
    return W.Cam(
        WIRE_VERSION,
        _check_ident(m.station_id, _SID, "Cam.station_id"),
        _check_enum(m.station_type, StationType, "Cam.station_type"),
        t_ms % 65536,
        t_ms,
        _NET(m.x),
        _NET(m.y),
        latitude,
        _LON(m.longitude),
        _SEMI_AXIS(m.pos_confidence),
        _HEADING(m.heading),
        _HEADING_CONF(m.heading_confidence),
        _SPEED(m.speed),
        _SPEED_CONF(m.speed_confidence),
        _check_enum(m.drive_direction, DriveDirection, "Cam.drive_direction"),
        _LENGTH(m.length),
        _WIDTH(m.width),
        _ACCEL(m.longitudinal_acceleration),
        _CURVATURE(m.curvature),
        _YAW_RATE(m.yaw_rate),
        lf,
    )


def cam_from_wire(w: Any) -> Cam:
    _check_generation_time(w)
    lf = w.low_frequency
    if lf is not None:
        lf = _CamLowFrequency(
            vehicle_role=lf.vehicle_role,
            exterior_lights=lf.exterior_lights,
            path_history=_path_history_from_wire(lf.path_history, w.latitude),
            platoon_role=lf.platoon_role,
        )
    return _Cam(
        station_id=w.station_id,
        station_type=w.station_type,
        generation_time=_TIMESTAMP_SI(w.generation_time_ms),
        x=_NET_SI(w.x_cm),
        y=_NET_SI(w.y_cm),
        latitude=_LAT_SI(w.latitude),
        longitude=_LON_SI(w.longitude),
        pos_confidence=_SEMI_AXIS_SI(w.semi_major_confidence),
        heading=_HEADING_SI(w.heading_value),
        heading_confidence=_HEADING_CONF_SI(w.heading_confidence),
        speed=_SPEED_SI(w.speed_value),
        speed_confidence=_SPEED_CONF_SI(w.speed_confidence),
        drive_direction=w.drive_direction,
        length=_LENGTH_SI(w.vehicle_length_value),
        width=_WIDTH_SI(w.vehicle_width),
        longitudinal_acceleration=_ACCEL_SI(w.longitudinal_acceleration_value),
        curvature=_CURVATURE_SI(w.curvature_value),
        yaw_rate=_YAW_RATE_SI(w.yaw_rate_value),
        low_frequency=lf,
    )


def quantize_cam(m: Cam, path: list[tuple[float, float, float]] | None = None) -> Cam:
    """``cam_from_wire(cam_to_wire(m, W))`` without the wire structs in between: each element's
    code computed and decoded at once, the path history's running offsets in one loop (the same
    converters in the same order, so the same values bit for bit; the same CodecError for what the
    wire cannot carry). What `v2x.codec.quantize` does to a CAM, for the co-simulator's hot path
    (`cosim.v2x_layer`).

    :param path: the low-frequency container's path history as (dx, dy, dt) tuples, newest
        first, in place of its `path_history` (`CamFleet.path_offsets`: no PathPoint objects
        in between); None: the container's own
    """
    t_ms = _TIMESTAMP(m.generation_time)
    latitude = _LAT(m.latitude)
    lf = m.low_frequency
    if lf is not None:
        points = [(p.dx, p.dy, p.dt) for p in lf.path_history] if path is None else path
        if len(points) > 40:
            raise CodecError(f"a PathHistory has at most 40 points, got {len(points)}")
        vehicle_role = _check_ident(lf.vehicle_role, 15, "CamLowFrequency.vehicle_role")
        lights = _check_ident(lf.exterior_lights, 255, "CamLowFrequency.exterior_lights")
        out = []
        if points:
            k_north, k_east = etsi.path_units(latitude)
            delta_lat, delta_lon, delta_t = _DELTA_LAT, _DELTA_LON, _PATH_DT
            n = e = t = 0
            append, point = out.append, _PathPoint
            for dx, dy, dt in points:
                if dx != dx or dy != dy:
                    raise CodecError(
                        "a PathPoint offset is NaN (DeltaLatitude/-Longitude need a value)"
                    )
                n += delta_lat(dy / k_north - n)
                e += delta_lon(dx / k_east - e)
                t += delta_t(dt * 100.0 - t)
                append(point(dx=e * k_east, dy=n * k_north, dt=t / 100.0))
        lf = _CamLowFrequency(
            vehicle_role=vehicle_role,
            exterior_lights=lights,
            path_history=tuple(out),
            platoon_role=_check_enum(lf.platoon_role, PlatoonRole, "CamLowFrequency.platoon_role"),
        )
    elif path is not None:
        raise ValueError("quantize_cam: a path history for a CAM without a low-frequency container")
    return _Cam(
        station_id=_check_ident(m.station_id, _SID, "Cam.station_id"),
        station_type=_check_enum(m.station_type, StationType, "Cam.station_type"),
        generation_time=_TIMESTAMP_SI(t_ms),
        x=_NET_SI(_NET(m.x)),
        y=_NET_SI(_NET(m.y)),
        latitude=_LAT_SI(latitude),
        longitude=_LON_SI(_LON(m.longitude)),
        pos_confidence=_SEMI_AXIS_SI(_SEMI_AXIS(m.pos_confidence)),
        heading=_HEADING_SI(_HEADING(m.heading)),
        heading_confidence=_HEADING_CONF_SI(_HEADING_CONF(m.heading_confidence)),
        speed=_SPEED_SI(_SPEED(m.speed)),
        speed_confidence=_SPEED_CONF_SI(_SPEED_CONF(m.speed_confidence)),
        drive_direction=_check_enum(m.drive_direction, DriveDirection, "Cam.drive_direction"),
        length=_LENGTH_SI(_LENGTH(m.length)),
        width=_WIDTH_SI(_WIDTH(m.width)),
        longitudinal_acceleration=_ACCEL_SI(_ACCEL(m.longitudinal_acceleration)),
        curvature=_CURVATURE_SI(_CURVATURE(m.curvature)),
        yaw_rate=_YAW_RATE_SI(_YAW_RATE(m.yaw_rate)),
        low_frequency=lf,
    )


_DELTA_LAT = etsi.DELTA_LATITUDE.encode
_DELTA_LON = etsi.DELTA_LONGITUDE.encode
_PATH_DT = etsi.PATH_DELTA_TIME.encode


# --- CPM --------------------------------------------------------------------------------------

_OFFSET = etsi.CARTESIAN_COORDINATE_LARGE.encode


def _sensor_to_wire(s: SensorInfo, x_cm: int, y_cm: int, W: Any) -> Any:
    return W.SensorInfo(
        _check_ident(s.sensor_id, 255, "SensorInfo.sensor_id"),
        _check_enum(s.sensor_type, SensorType, "SensorInfo.sensor_type"),
        _OFFSET(s.x * 100.0 - x_cm),
        _OFFSET(s.y * 100.0 - y_cm),
        etsi.RANGE.encode(s.range),
        _HEADING(s.heading),
        etsi.OPENING_ANGLE.encode(s.fov),
    )


def _object_to_wire(o: PerceivedObject, x_cm: int, y_cm: int, W: Any) -> Any:
    var_x, var_y, cov_xy = o.pos_cov
    vel, acc, dim = (
        etsi.VELOCITY_COMPONENT.encode,
        etsi.ACCELERATION_COMPONENT.encode,
        etsi.OBJECT_DIMENSION_VALUE.encode,
    )
    return W.PerceivedObject(
        _check_ident(o.object_id, 65_535, "PerceivedObject.object_id"),
        etsi.MEASUREMENT_DELTA_TIME.encode(o.measurement_delta_time),
        _OFFSET(o.x * 100.0 - x_cm),
        _OFFSET(o.y * 100.0 - y_cm),
        vel(o.vx),
        vel(o.vy),
        acc(o.ax),
        acc(o.ay),
        _HEADING(o.heading),
        dim(o.length),
        dim(o.width),
        _check_enum(o.classification, ObjectClass, "PerceivedObject.classification"),
        etsi.POSITION_VARIANCE.encode(var_x),
        etsi.POSITION_VARIANCE.encode(var_y),
        etsi.POSITION_COVARIANCE.encode(cov_xy),
    )


def cpm_to_wire(m: Cpm, W: Any) -> Any:
    if len(m.sensors) > 128 or len(m.objects) > 255:
        raise CodecError(
            f"a CPM carries at most 128 sensors and 255 objects, got "
            f"{len(m.sensors)} and {len(m.objects)}"
        )
    t_ms = _TIMESTAMP(m.generation_time)
    x_cm, y_cm = _NET(m.x), _NET(m.y)
    return W.Cpm(
        WIRE_VERSION,
        _check_ident(m.station_id, _SID, "Cpm.station_id"),
        _check_enum(m.station_type, StationType, "Cpm.station_type"),
        t_ms % 65536,
        t_ms,
        x_cm,
        y_cm,
        _LAT(m.latitude),
        _LON(m.longitude),
        _HEADING(m.heading),
        [_sensor_to_wire(s, x_cm, y_cm, W) for s in m.sensors],
        [_object_to_wire(o, x_cm, y_cm, W) for o in m.objects],
    )


def cpm_from_wire(w: Any) -> Cpm:
    _check_generation_time(w)
    x_cm, y_cm = w.x_cm, w.y_cm
    vel, acc, dim = (
        etsi.VELOCITY_COMPONENT.decode,
        etsi.ACCELERATION_COMPONENT.decode,
        etsi.OBJECT_DIMENSION_VALUE.decode,
    )
    sensors = tuple(
        _SensorInfo(
            sensor_id=s.sensor_id,
            sensor_type=s.sensor_type,
            x=(x_cm + s.x_coordinate) / 100.0,
            y=(y_cm + s.y_coordinate) / 100.0,
            range=etsi.RANGE.decode(s.range),
            heading=_HEADING_SI(s.boresight),
            fov=etsi.OPENING_ANGLE.decode(s.opening_angle),
        )
        for s in w.sensors
    )
    objects = tuple(
        _PerceivedObject(
            object_id=o.object_id,
            measurement_delta_time=etsi.MEASUREMENT_DELTA_TIME.decode(o.measurement_delta_time),
            x=(x_cm + o.x_coordinate) / 100.0,
            y=(y_cm + o.y_coordinate) / 100.0,
            vx=vel(o.x_velocity),
            vy=vel(o.y_velocity),
            ax=acc(o.x_acceleration),
            ay=acc(o.y_acceleration),
            heading=_HEADING_SI(o.heading_value),
            length=dim(o.object_dimension_length),
            width=dim(o.object_dimension_width),
            classification=o.classification,
            pos_cov=(
                etsi.POSITION_VARIANCE.decode(o.var_x_cm2),
                etsi.POSITION_VARIANCE.decode(o.var_y_cm2),
                etsi.POSITION_COVARIANCE.decode(o.cov_xy_cm2),
            ),
        )
        for o in w.objects
    )
    return _Cpm(
        station_id=w.station_id,
        station_type=w.station_type,
        generation_time=_TIMESTAMP_SI(w.generation_time_ms),
        x=_NET_SI(x_cm),
        y=_NET_SI(y_cm),
        latitude=_LAT_SI(w.latitude),
        longitude=_LON_SI(w.longitude),
        heading=_HEADING_SI(w.heading_value),
        sensors=sensors,
        objects=objects,
    )


# --- DENM -------------------------------------------------------------------------------------


def denm_to_wire(m: Denm, W: Any) -> Any:
    termination = _check_enum(m.termination, Termination, "Denm.termination")
    return W.Denm(
        WIRE_VERSION,
        _check_ident(m.station_id, _SID, "Denm.station_id"),
        _check_enum(m.station_type, StationType, "Denm.station_type"),
        _check_ident(m.originating_station, _SID, "Denm.originating_station"),
        _check_ident(m.sequence_number, 65_535, "Denm.sequence_number"),
        _TIMESTAMP(m.detection_time),
        _TIMESTAMP(m.reference_time),
        _NET(m.x),
        _NET(m.y),
        _LAT(m.latitude),
        _LON(m.longitude),
        _check_enum(m.cause, CauseCode, "Denm.cause"),
        _check_ident(m.sub_cause, 255, "Denm.sub_cause"),
        etsi.RELEVANCE_DISTANCE.encode(m.relevance_distance),
        etsi.VALIDITY_DURATION.encode(m.validity_duration),
        None if termination is Termination.NONE else int(termination),
        [_check_str(lane, "Denm.closed_lanes[]") for lane in m.closed_lanes],
        etsi.EVENT_EXTENT.encode(m.event_extent),
    )


def denm_from_wire(w: Any) -> Denm:
    return _Denm(
        station_id=w.station_id,
        station_type=w.station_type,
        originating_station=w.originating_station_id,
        sequence_number=w.sequence_number,
        detection_time=_TIMESTAMP_SI(w.detection_time),
        reference_time=_TIMESTAMP_SI(w.reference_time),
        x=_NET_SI(w.x_cm),
        y=_NET_SI(w.y_cm),
        latitude=_LAT_SI(w.latitude),
        longitude=_LON_SI(w.longitude),
        cause=w.cause_code,
        sub_cause=w.sub_cause_code,
        relevance_distance=etsi.RELEVANCE_DISTANCE.decode(w.relevance_distance),
        validity_duration=etsi.VALIDITY_DURATION.decode(w.validity_duration),
        termination=Termination.NONE if w.termination is None else Termination(w.termination),
        closed_lanes=tuple(w.closed_lanes),
        event_extent=etsi.EVENT_EXTENT.decode(w.event_extent_cm),
    )


def message_to_wire(m: Any, W: Any) -> Any:
    """A Cam, Cpm or Denm as its wire struct."""
    cls = m.__class__
    if cls is Cam:
        return cam_to_wire(m, W)
    if cls is Cpm:
        return cpm_to_wire(m, W)
    if cls is Denm:
        return denm_to_wire(m, W)
    raise CodecError(f"a Delivery carries a Cam, Cpm or Denm, not {cls.__name__}")


def message_from_wire(w: Any) -> Cam | Cpm | Denm:
    """A Cam, Cpm or Denm wire struct (of either family) as its dataclass."""
    if w.version != WIRE_VERSION:
        raise WireVersionError(w.version)
    tag = w.__struct_config__.tag
    if tag == "cam":
        return cam_from_wire(w)
    if tag == "cpm":
        return cpm_from_wire(w)
    return denm_from_wire(w)


# --- PlanRequest and Trajectory ---------------------------------------------------------------


def plan_request_to_wire(r: PlanRequest, W: Any, L: Leaves) -> Any:
    _check_version(r.version, "PlanRequest")
    f, a = L.f, L.a
    e, ref = r.ego, r.reference
    ego = W.EgoState(
        f(e.x),
        f(e.y),
        f(e.heading),
        f(e.speed),
        f(e.accel),
        f(e.steer),
        f(e.length),
        f(e.width),
        f(e.wheelbase),
        f(e.rear_to_cog),
        f(e.cog_to_front),
        f(e.yaw_rate),
        f(e.lateral_speed),
    )
    reference = W.ReferenceWindow(
        a(ref.s),
        a(ref.x),
        a(ref.y),
        a(ref.heading),
        a(ref.curvature),
        a(ref.b_left),
        a(ref.b_right),
        a(ref.speed_limit),
        f(ref.route_length),
        [W.Crossing(f(c.s_in), f(c.s_out), a(c.x), a(c.y)) for c in ref.crossings],
    )
    objects = [
        W.ObjectState(
            _check_str(o.id, "ObjectState.id"),
            _check_enum(o.cls, ObjectClass, "ObjectState.cls"),
            f(o.x),
            f(o.y),
            f(o.heading),
            f(o.speed),
            f(o.accel),
            f(o.length),
            f(o.width),
            f(o.pos_var),
        )
        for o in r.objects
    ]
    v2x = [
        W.Delivery(
            _check_ident(d.sender, _SID, "Delivery.sender"),
            f(d.t_sent),
            f(d.t_received),
            message_to_wire(d.message, W),
        )
        for d in r.v2x
    ]
    return W.PlanRequest(
        WIRE_VERSION,
        _check_str(r.run, "PlanRequest.run"),
        _check_str(r.ego_id, "PlanRequest.ego_id"),
        _check_int(r.seq, "PlanRequest.seq"),
        f(r.t),
        ego,
        f(r.target_speed),
        reference,
        objects,
        _check_int(r.map_version, "PlanRequest.map_version"),
        f(r.friction),
        v2x,
    )


def plan_request_from_wire(w: Any, L: Leaves) -> PlanRequest:
    uf, ua = L.uf, L.ua
    e, ref = w.ego, w.reference
    ego = _EgoState(
        x=uf(e.x),
        y=uf(e.y),
        heading=uf(e.heading),
        speed=uf(e.speed),
        accel=uf(e.accel),
        steer=uf(e.steer),
        length=uf(e.length),
        width=uf(e.width),
        wheelbase=uf(e.wheelbase),
        rear_to_cog=uf(e.rear_to_cog),
        cog_to_front=uf(e.cog_to_front),
        yaw_rate=uf(e.yaw_rate),
        lateral_speed=uf(e.lateral_speed),
    )
    try:
        reference = ReferenceWindow(
            s=ua(ref.s),
            x=ua(ref.x),
            y=ua(ref.y),
            heading=ua(ref.heading),
            curvature=ua(ref.curvature),
            b_left=ua(ref.b_left),
            b_right=ua(ref.b_right),
            speed_limit=ua(ref.speed_limit),
            route_length=uf(ref.route_length),
            crossings=tuple(
                Crossing(s_in=uf(c.s_in), s_out=uf(c.s_out), x=ua(c.x), y=ua(c.y))
                for c in ref.crossings
            ),
        )
    except ValueError as exc:  # sample counts that differ, fewer than 2 samples, bad outlines
        raise CodecError(str(exc)) from None
    objects = tuple(
        _ObjectState(
            id=o.id,
            cls=o.cls,
            x=uf(o.x),
            y=uf(o.y),
            heading=uf(o.heading),
            speed=uf(o.speed),
            accel=uf(o.accel),
            length=uf(o.length),
            width=uf(o.width),
            pos_var=uf(o.pos_var),
        )
        for o in w.objects
    )
    v2x = tuple(
        _Delivery(
            message=message_from_wire(d.message),
            sender=d.sender,
            t_sent=uf(d.t_sent),
            t_received=uf(d.t_received),
        )
        for d in w.v2x
    )
    return _PlanRequest(
        run=w.run,
        ego_id=w.ego_id,
        seq=w.seq,
        t=uf(w.t),
        ego=ego,
        target_speed=uf(w.target_speed),
        reference=reference,
        objects=objects,
        map_version=w.map_version,
        friction=uf(w.friction),
        v2x=v2x,
        version=WIRE_VERSION,
    )


def trajectory_to_wire(tr: Trajectory, W: Any, L: Leaves) -> Any:
    _check_version(tr.version, "Trajectory")
    f, a = L.f, L.a
    controls = {_check_str(k, "Trajectory.controls key"): a(v) for k, v in tr.controls.items()}
    return W.Trajectory(
        WIRE_VERSION,
        a(tr.t),
        a(tr.x),
        a(tr.y),
        a(tr.heading),
        a(tr.speed),
        a(tr.accel),
        a(tr.curvature),
        _check_str(tr.planner_id, "Trajectory.planner_id"),
        f(tr.solve_time),
        _check_enum(tr.status, TrajectoryStatus, "Trajectory.status"),
        _check_str(tr.ego_id, "Trajectory.ego_id"),
        _check_int(tr.seq, "Trajectory.seq"),
        controls,
        None if tr.cycle is None else _cycle_to_wire(tr.cycle, W, L),
    )


def _cycle_to_wire(c: PlannerCycle, W: Any, L: Leaves) -> Any:
    def counts(d: dict, what: str) -> dict:
        return {_check_str(k, f"{what} key"): _check_int(n, what) for k, n in d.items()}

    return W.PlannerCycle(
        [_check_str(e, "PlannerCycle.events") for e in c.events],
        [L.f(x) for x in c.solver_times],
        counts(c.statuses, "PlannerCycle.statuses"),
        counts(c.chosen, "PlannerCycle.chosen"),
    )


def _cycle_from_wire(w: Any, L: Leaves) -> PlannerCycle | None:
    if w is None:
        return None
    return PlannerCycle(
        events=tuple(w.events),
        solver_times=tuple(float(L.uf(x)) for x in w.solver_times),
        statuses=dict(w.statuses),
        chosen=dict(w.chosen),
    )


def trajectory_from_wire(w: Any, L: Leaves) -> Trajectory:
    uf, ua = L.uf, L.ua
    try:
        return Trajectory(
            t=ua(w.t),
            x=ua(w.x),
            y=ua(w.y),
            heading=ua(w.heading),
            speed=ua(w.speed),
            accel=ua(w.accel),
            curvature=ua(w.curvature),
            planner_id=w.planner_id,
            solve_time=uf(w.solve_time),
            status=w.status,
            ego_id=w.ego_id,
            seq=w.seq,
            controls={k: ua(v) for k, v in w.controls.items()},
            cycle=_cycle_from_wire(w.cycle, L),
        )
    except ValueError as exc:  # sample counts that differ
        if isinstance(exc, CodecError):
            raise
        raise CodecError(str(exc)) from None
