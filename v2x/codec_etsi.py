"""ETSI integer data elements: how an SI value becomes the integer the standard sends, and back.

Each element is a module-level `Quantity` named after its ETSI data element (TS 102 894-2, the
common data dictionary, V1.3.1 unless noted; CPM elements from TS 103 324 V2.1.1 and
TR 103 562). A Quantity maps ``si -> round(si * scale)`` inside the element's regular range. A
value beyond the range takes the element's outOfRange code where the standard has one and
otherwise saturates at the range limit; NaN takes the ``unavailable`` code where there is one and
is refused (`CodecError`) where there is none. Decoding is ``n / scale`` for every code except
``unavailable`` (-> NaN): an outOfRange code decodes to the limit it stands for ("163.82 m/s or
more" -> 163.82 m/s).

Decoding a code and encoding the result gives back the same code, for every code of every
element (the tests walk each element's whole range); that is what makes re-encoding a decoded
message byte-exact. Rounding is Python's `round` (half to even).

The elements the EVENTS model needs but ETSI does not have (net-frame coordinates, full
simulation time, covariance) are marked "EVENTS extension" and given ranges that no simulation
reaches.
"""

from __future__ import annotations

import math
import operator
from enum import Enum
from typing import Annotated, TypeVar

from msgspec import Meta

from .codec_errors import CodecError

_DEG = 180.0 / math.pi
"""Degrees per radian."""
_RAD = math.pi / 180.0
"""Radians per degree."""
_NAN = math.nan


class Quantity:
    """An ETSI integer element carrying an SI value linearly: ``code = round(si * scale)``.

    :param name: the ETSI data element (used in error messages and the JSON schema)
    :param unit: the element's unit as the standard states it, e.g. "0.01 m/s"
    :param scale: codes per SI unit, e.g. 100 for 0.01 m/s
    :param lo: lowest regular code
    :param hi: highest regular code
    :param below: code for values under the range (default: ``lo``, i.e. saturate)
    :param above: code for values over the range (default: ``hi``); the outOfRange code
    :param unavailable: code for NaN; None: the element has none and NaN is refused
    """

    __slots__ = (
        "name",
        "unit",
        "scale",
        "lo",
        "hi",
        "below",
        "above",
        "unavailable",
        "encode",
        "decode",
        "wire",
    )

    def __init__(
        self,
        name: str,
        unit: str,
        scale: float,
        lo: int,
        hi: int,
        *,
        below: int | None = None,
        above: int | None = None,
        unavailable: int | None = None,
        note: str = "",
    ) -> None:
        below = lo if below is None else below
        above = hi if above is None else above
        self.name, self.unit, self.scale = name, unit, scale
        self.lo, self.hi, self.below, self.above = lo, hi, below, above
        self.unavailable = unavailable
        lo_open, hi_open = lo - 0.5, hi + 0.5

        def encode(x: float) -> int:
            v = x * scale
            if lo_open < v < hi_open:
                return round(v)
            if v >= hi_open:
                return above
            if v <= lo_open:
                return below
            if unavailable is None:
                raise CodecError(f"{name} cannot carry NaN (the element has no 'unavailable')")
            return unavailable

        if unavailable is None:

            def decode(n: int) -> float:
                return n / scale
        else:

            def decode(n: int) -> float:
                return _NAN if n == unavailable else n / scale

        self.encode = encode
        """SI value -> code."""
        self.decode = decode
        """Code -> SI value."""
        codes = [c for c in (below, above, unavailable) if c is not None]
        parts = [f"{name} [{unit}], regular {lo}..{hi}"]
        if above != hi:
            parts.append(f"{above} = outOfRange (over)")
        if below != lo:
            parts.append(f"{below} = outOfRange (under)")
        if unavailable is not None:
            parts.append(f"{unavailable} = unavailable")
        if note:
            parts.append(note)
        self.wire = Annotated[
            int, Meta(ge=min(lo, *codes), le=max(hi, *codes), description="; ".join(parts))
        ]
        """The msgspec type of the code on the wire (range-checked on decode)."""

    @property
    def min_code(self) -> int:
        return min(c for c in (self.lo, self.below, self.unavailable) if c is not None)

    @property
    def max_code(self) -> int:
        return max(c for c in (self.hi, self.above, self.unavailable) if c is not None)

    def __repr__(self) -> str:
        return f"Quantity({self.name!r}, {self.unit!r})"


class HeadingQuantity:
    """A WGS84 heading element (HeadingValue): 0.1 deg from north, clockwise, 0..3599; 3601
    unavailable. The SI side is the mathematical yaw psi [rad], counter-clockwise from east:
    ``code = round(10 * ((90 - deg(psi)) mod 360)) mod 3600``; decoding gives psi in [-pi, pi)."""

    __slots__ = ("name", "unavailable", "min_code", "max_code", "wire")

    def __init__(self, name: str) -> None:
        self.name = name
        self.unavailable = 3601
        self.min_code, self.max_code = 0, 3601
        self.wire = Annotated[
            int,
            Meta(
                ge=0,
                le=3601,
                description=(
                    f"{name} [0.1 deg], from WGS84 north, clockwise: 0 north, 900 east, 1800 south, "
                    "2700 west; 3601 = unavailable"
                ),
            ),
        ]

    @staticmethod
    def encode(psi: float) -> int:
        d = (90.0 - psi * _DEG) % 360.0
        if d == d:  # not NaN (an infinite yaw gives NaN too)
            return round(d * 10.0) % 3600
        return 3601

    @staticmethod
    def decode(n: int) -> float:
        if n == 3601:
            return _NAN
        d = 90.0 - n / 10.0
        if d < -180.0:
            d += 360.0
        return d * _RAD


# --- positions --------------------------------------------------------------------------------

LATITUDE = Quantity(
    "Latitude",
    "0.1 microdegree",
    1e7,
    -900_000_000,
    900_000_000,
    unavailable=900_000_001,
    note="beyond +-90 deg saturates",
)
"""ReferencePosition.latitude; the SI side is degrees (WGS84)."""
LONGITUDE = Quantity(
    "Longitude",
    "0.1 microdegree",
    1e7,
    -1_800_000_000,
    1_800_000_000,
    unavailable=1_800_000_001,
    note="beyond +-180 deg saturates",
)
"""ReferencePosition.longitude [deg]."""
SEMI_AXIS_LENGTH = Quantity("SemiAxisLength", "0.01 m", 100, 0, 4093, above=4094, unavailable=4095)
"""PosConfidenceEllipse.semiMajorConfidence / semiMinorConfidence [m]."""
NET_COORDINATE = Quantity(
    "NetCoordinate (EVENTS extension)",
    "0.01 m",
    100,
    -(2**31 - 1),
    2**31 - 1,
    note="x or y in the SUMO net frame",
)
"""Net-frame x or y [m]; the simulator's own position of a station or event."""
CARTESIAN_COORDINATE_LARGE = Quantity(
    "CartesianCoordinateLarge",
    "0.01 m",
    1,
    -131_071,
    131_070,
    below=-131_072,
    above=131_071,
    note="offset to the station's reference position",
)
"""TS 103 324 V2.1.1 CartesianCoordinateLarge (xCoordinate / yCoordinate of a perceived object or
a sensor): offset east / north to the originating station's reference position. Scale 1: the
caller passes centimetres (so the offset is taken between centimetre-rounded positions)."""
DELTA_LATITUDE = Quantity(
    "DeltaLatitude",
    "0.1 microdegree",
    1,
    -131_071,
    131_071,
    unavailable=131_072,
    note="offset to the previous path point",
)
"""PathPoint.pathPosition.deltaLatitude; scale 1: the caller passes 0.1-microdegree units."""
DELTA_LONGITUDE = Quantity(
    "DeltaLongitude",
    "0.1 microdegree",
    1,
    -131_071,
    131_071,
    unavailable=131_072,
    note="offset to the previous path point",
)
"""PathPoint.pathPosition.deltaLongitude; scale 1 like DELTA_LATITUDE."""

_WGS84_A = 6_378_137.0
"""WGS84 semi-major axis [m]."""
_WGS84_E2 = 6.694_379_990_14e-3
"""WGS84 first eccentricity squared [-]."""


def path_units(latitude_code: int) -> tuple[float, float]:
    """Metres per 0.1 microdegree of latitude (north) and of longitude (east) at a latitude.

    :param latitude_code: the station's Latitude code (the decoded one, so encoder and decoder
        use the same scale); ``unavailable`` is taken as the equator
    :return: (north, east) [m per 1e-7 deg], from the WGS84 meridian and prime-vertical radii
    """
    phi = 0.0 if latitude_code == LATITUDE.unavailable else latitude_code / 1e7 * _RAD
    s = math.sin(phi)
    w = 1.0 - _WGS84_E2 * s * s
    meridian = _WGS84_A * (1.0 - _WGS84_E2) / (w * math.sqrt(w))
    parallel = max(_WGS84_A / math.sqrt(w) * math.cos(phi), 1e-9)
    return meridian * _RAD * 1e-7, parallel * _RAD * 1e-7


# --- kinematics -------------------------------------------------------------------------------

HEADING = HeadingQuantity("HeadingValue")
"""Heading.headingValue of a station (also used for perceived objects and sensor boresights)."""
HEADING_CONFIDENCE = Quantity(
    "HeadingConfidence",
    "0.1 deg",
    1800.0 / math.pi,
    1,
    125,
    above=126,
    unavailable=127,
    note="0 saturates to 1",
)
"""Heading.headingConfidence; the SI side is radians."""
SPEED_VALUE = Quantity(
    "SpeedValue",
    "0.01 m/s",
    100,
    0,
    16_381,
    above=16_382,
    unavailable=16_383,
    note="negative saturates to 0 (standstill)",
)
"""Speed.speedValue [m/s] (CDD V2 adds outOfRange 16382; V1.3.1 has 0..16382 regular)."""
SPEED_CONFIDENCE = Quantity("SpeedConfidence", "0.01 m/s", 100, 1, 125, above=126, unavailable=127)
"""Speed.speedConfidence [m/s]."""
ACCELERATION_VALUE = Quantity(
    "LongitudinalAccelerationValue",
    "0.1 m/s^2",
    10,
    -159,
    159,
    below=-160,
    above=160,
    unavailable=161,
)
"""LongitudinalAcceleration.longitudinalAccelerationValue [m/s^2] (CDD V2 outOfRange codes)."""
CURVATURE_VALUE = Quantity(
    "CurvatureValue",
    "1/30000 1/m",
    30_000,
    -30_000,
    30_000,
    unavailable=30_001,
    note="positive left; beyond +-1 1/m saturates",
)
"""Curvature.curvatureValue [1/m] (V1.3.1: -30000..30001, no outOfRange code)."""
YAW_RATE_VALUE = Quantity(
    "YawRateValue",
    "0.01 deg/s",
    18_000.0 / math.pi,
    -32_765,
    32_765,
    below=-32_766,
    above=32_766,
    unavailable=32_767,
    note="positive counter-clockwise (to the left)",
)
"""YawRate.yawRateValue; the SI side is rad/s (CDD V2 outOfRange codes)."""
VEHICLE_LENGTH_VALUE = Quantity(
    "VehicleLengthValue",
    "0.1 m",
    10,
    1,
    1021,
    above=1022,
    unavailable=1023,
    note="under 0.1 m saturates to 1",
)
"""VehicleLength.vehicleLengthValue [m]."""
VEHICLE_WIDTH = Quantity(
    "VehicleWidth", "0.1 m", 10, 1, 60, above=61, unavailable=62, note="under 0.1 m saturates to 1"
)
"""VehicleWidth [m]."""

# --- CPM --------------------------------------------------------------------------------------

VELOCITY_COMPONENT = Quantity(
    "VelocityComponentValue",
    "0.01 m/s",
    100,
    -16_382,
    16_381,
    below=-16_383,
    above=16_382,
    unavailable=16_383,
)
"""TS 103 324 V2.1.1 cartesianVelocity xVelocity / yVelocity (east / north) [m/s]."""
ACCELERATION_COMPONENT = Quantity(
    "AccelerationValue", "0.1 m/s^2", 10, -159, 159, below=-160, above=160, unavailable=161
)
"""Cartesian acceleration xAcceleration / yAcceleration (east / north) [m/s^2]."""
OBJECT_DIMENSION_VALUE = Quantity(
    "ObjectDimensionValue", "0.1 m", 10, 0, 1023, note="TR 103 562 range, which has 0"
)
"""planarObjectDimension1 / 2 (length / width) [m]."""
MEASUREMENT_DELTA_TIME = Quantity(
    "DeltaTimeMilliSecondSigned",
    "1 ms",
    1000,
    -2048,
    2047,
    note="measurementDeltaTime; negative: before generation",
)
"""PerceivedObject.measurementDeltaTime [s], with the model's sign (negative: earlier)."""
POSITION_VARIANCE = Quantity("PositionVariance (EVENTS extension)", "1 cm^2", 10_000, 0, 2**32 - 1)
"""var_x / var_y of a perceived object [m^2] (ETSI sends a confidence ellipse instead)."""
POSITION_COVARIANCE = Quantity(
    "PositionCovariance (EVENTS extension)", "1 cm^2", 10_000, -(2**31 - 1), 2**31 - 1
)
"""cov_xy of a perceived object [m^2]."""
RANGE = Quantity("Range", "0.1 m", 10, 0, 10_000)
"""TR 103 562 sensor detection range [m]."""
OPENING_ANGLE = Quantity(
    "CartesianAngleValue",
    "0.1 deg",
    1800.0 / math.pi,
    0,
    3600,
    unavailable=3601,
    note="horizontal opening angle; 3600 = all around",
)
"""A sensor's horizontal opening angle [rad] (TS 103 324 sends start and end angles; the span
and the boresight are equivalent and unambiguous for a sensor that sees all around)."""

# --- time and DENM ----------------------------------------------------------------------------

TIMESTAMP_ITS = Quantity(
    "TimestampIts",
    "1 ms",
    1000,
    0,
    4_398_046_511_103,
    note="simulation time, not ms since 2004 (negative saturates to 0)",
)
"""An absolute time [s]: DENM detectionTime / referenceTime, and the full generation time that
the EVENTS extension adds to CAM and CPM beside generationDeltaTime."""
GENERATION_DELTA_TIME_WIRE = Annotated[
    int,
    Meta(
        ge=0, le=65_535, description=("GenerationDeltaTime [1 ms]: generation time in ms mod 65536")
    ),
]
"""generationDeltaTime = TimestampIts mod 65536."""
PATH_DELTA_TIME = Quantity(
    "PathDeltaTime", "10 ms", 1, 1, 65_535, note="time since the previous path point"
)
"""PathPoint.pathDeltaTime; scale 1: the caller passes 10 ms units."""
RELEVANCE_DISTANCE = Quantity(
    "RelevanceDistance (EVENTS: metres)",
    "1 m",
    1,
    0,
    65_535,
    note="ETSI sends a class (lessThan50m ... over10km)",
)
"""ManagementContainer.relevanceDistance as a radius [m]; ETSI's classes would lose the
scenario's radius, so the metres are sent."""
VALIDITY_DURATION = Quantity("ValidityDuration", "1 s", 1, 0, 86_400)
"""ManagementContainer.validityDuration [s]."""
EVENT_EXTENT = Quantity("EventExtent (EVENTS extension)", "0.01 m", 100, 0, 2**31 - 1)
"""Length of a DENM's event zone along the road [m]."""

# --- identifiers ------------------------------------------------------------------------------

STATION_ID_MAX = 2**32 - 1
"""StationID is 0..4294967295."""


def ident_wire(name: str, hi: int) -> object:
    """The msgspec type of an identifier element 0..hi."""
    return Annotated[int, Meta(ge=0, le=hi, description=f"{name}, 0..{hi}")]


def check_ident(x: object, hi: int, what: str) -> int:
    """An identifier as a plain int in 0..hi, or CodecError naming the field."""
    if x.__class__ is int and 0 <= x <= hi:  # fast path
        return x  # type: ignore[return-value]
    if isinstance(x, bool):
        raise CodecError(f"{what} must be an integer, got {x!r}")
    try:
        n = operator.index(x)  # numpy integers, IntEnum members
    except TypeError:
        raise CodecError(f"{what} must be an integer, got {x!r}") from None
    if not 0 <= n <= hi:
        raise CodecError(f"{what} = {n} is outside its range 0..{hi}")
    return n


E = TypeVar("E", bound=Enum)


def check_enum(x: object, enum: type[E], what: str) -> E:
    """A member of `enum` (given a member or its value), or CodecError naming the field."""
    if x.__class__ is enum:
        return x  # type: ignore[return-value]
    try:
        return enum(x)
    except ValueError:
        raise CodecError(f"{what} = {x!r} is not a {enum.__name__}") from None
