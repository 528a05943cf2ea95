"""V2X messages in SI units: CAM (EN 302 637-2), CPM (TS 103 324), DENM (EN 302 637-3).

Every field is in SI units and the project's conventions (angles in radians, mathematical:
counter-clockwise from east; positions in the SUMO net's Cartesian frame [m] plus WGS84 lat/lon
[deg]; times in simulation seconds). Each field's docstring names its ETSI counterpart; the
conversion to ETSI units (0.01 m/s, 0.1 deg from north clockwise, 1e-7 deg lat/lon, ...) happens
only inside the codecs (`v2x.codec`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, IntEnum

from .plan import ObjectClass


class StationType(IntEnum):
    """ITS-Container StationType (TS 102 894-2)."""

    UNKNOWN = 0
    PEDESTRIAN = 1
    CYCLIST = 2
    MOPED = 3
    MOTORCYCLE = 4
    PASSENGER_CAR = 5
    BUS = 6
    LIGHT_TRUCK = 7
    HEAVY_TRUCK = 8
    TRAILER = 9
    SPECIAL_VEHICLE = 10
    TRAM = 11
    ROAD_SIDE_UNIT = 15


class PlatoonRole(str, Enum):
    """Role of a vehicle in a platoon (carried in the CAM's low-frequency container)."""

    NONE = "none"
    LEADER = "leader"
    FOLLOWER = "follower"


STATION_ROLES: dict[str, PlatoonRole] = {
    "none": PlatoonRole.NONE,
    "platoon-leader": PlatoonRole.LEADER,
    "platoon-follower": PlatoonRole.FOLLOWER,
}
"""The role names a scenario's `[[ego]] role` may take, and the role each station's CAMs carry."""


class DriveDirection(IntEnum):
    """ITS-Container DriveDirection."""

    FORWARD = 0
    BACKWARD = 1
    UNAVAILABLE = 2


@dataclass(frozen=True)
class PathPoint:
    """ITS-Container PathPoint: a past position relative to the current reference position."""

    dx: float
    """DeltaLongitude, as an east offset [m] (the codec converts to 1e-7 deg)."""
    dy: float
    """DeltaLatitude, as a north offset [m]."""
    dt: float
    """PathDeltaTime: how long ago [s], > 0."""


@dataclass(frozen=True)
class CamLowFrequency:
    """CAM low-frequency container (BasicVehicleContainerLowFrequency), sent at most every 500 ms."""

    vehicle_role: int = 0
    """VehicleRole (0 = default)."""
    exterior_lights: int = 0
    """ExteriorLights bit string as an integer."""
    path_history: tuple[PathPoint, ...] = ()
    """PathHistory, newest first (at most 40 points)."""
    platoon_role: PlatoonRole = PlatoonRole.NONE
    """Platoon role (an EVENTS extension; ETSI has no platoon field in CAM V1.4.1)."""


@dataclass(frozen=True)
class Cam:
    """Cooperative Awareness Message."""

    station_id: int
    """ItsPduHeader.stationID (0 .. 2^32-1)."""
    station_type: StationType
    """BasicContainer.stationType."""
    generation_time: float
    """Simulation time of generation [s]; the codec writes generationDeltaTime (ms mod 65536)."""
    x: float
    """Reference position in the net frame [m] (EVENTS extension, for simulation use)."""
    y: float
    """[m]."""
    latitude: float
    """ReferencePosition.latitude [deg]."""
    longitude: float
    """ReferencePosition.longitude [deg]."""
    pos_confidence: float = 0.5
    """PositionConfidenceEllipse.semiMajorConfidence (95 %) [m]; the same for the minor axis."""
    heading: float = 0.0
    """Heading.headingValue [rad] (codec: 0.1 deg, from north, clockwise)."""
    heading_confidence: float = 0.017
    """Heading.headingConfidence [rad]."""
    speed: float = 0.0
    """Speed.speedValue [m/s] (codec: 0.01 m/s)."""
    speed_confidence: float = 0.1
    """Speed.speedConfidence [m/s]."""
    drive_direction: DriveDirection = DriveDirection.FORWARD
    """DriveDirection."""
    length: float = 4.5
    """VehicleLength.vehicleLengthValue [m] (codec: 0.1 m)."""
    width: float = 1.8
    """VehicleWidth [m] (codec: 0.1 m)."""
    longitudinal_acceleration: float = 0.0
    """LongitudinalAcceleration [m/s^2] (codec: 0.1 m/s^2)."""
    curvature: float = 0.0
    """Curvature.curvatureValue [1/m] (codec: 1/30000 m^-1 units; positive left)."""
    yaw_rate: float = 0.0
    """YawRate.yawRateValue [rad/s] (codec: 0.01 deg/s; positive counter-clockwise)."""
    low_frequency: CamLowFrequency | None = None
    """Low-frequency container, when included."""


class SensorType(IntEnum):
    """CPM SensorType (TS 103 324)."""

    UNDEFINED = 0
    RADAR = 1
    LIDAR = 2
    MONOVIDEO = 3
    STEREOVISION = 4
    FUSION = 10


@dataclass(frozen=True)
class SensorInfo:
    """CPM SensorInformation: a sensor's detection area as a circular sector."""

    sensor_id: int
    """SensorInformation.sensorId (0..255)."""
    sensor_type: SensorType
    x: float
    """Sensor position in the net frame [m]."""
    y: float
    """[m]."""
    range: float
    """Detection range [m]."""
    heading: float
    """Boresight direction [rad]."""
    fov: float
    """Opening angle [rad] (2 pi for all around)."""


@dataclass(frozen=True)
class PerceivedObject:
    """CPM PerceivedObject, absolute in the net frame (the codec writes offsets to the reference)."""

    object_id: int
    """PerceivedObject.objectId (0..65535)."""
    measurement_delta_time: float
    """Measurement time relative to the CPM's generation time [s] (negative: earlier)."""
    x: float
    """[m]."""
    y: float
    """[m]."""
    vx: float
    """Velocity east [m/s]."""
    vy: float
    """Velocity north [m/s]."""
    ax: float = 0.0
    """[m/s^2]."""
    ay: float = 0.0
    """[m/s^2]."""
    heading: float = 0.0
    """[rad]."""
    length: float = 0.0
    """[m]."""
    width: float = 0.0
    """[m]."""
    classification: ObjectClass = ObjectClass.VEHICLE
    """ObjectClass of the classification with the highest confidence."""
    pos_cov: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Position covariance (var_x, var_y, cov_xy) [m^2] (codec: confidence ellipse)."""


@dataclass(frozen=True)
class Cpm:
    """Collective Perception Message."""

    station_id: int
    station_type: StationType
    generation_time: float
    """[s] simulation time."""
    x: float
    """Reference position of the originating station [m]."""
    y: float
    latitude: float
    """[deg]."""
    longitude: float
    """[deg]."""
    heading: float = 0.0
    """Originating station's heading [rad]."""
    sensors: tuple[SensorInfo, ...] = ()
    """SensorInformationContainer (sent at least every 1 s)."""
    objects: tuple[PerceivedObject, ...] = ()
    """PerceivedObjectContainer."""


class CauseCode(IntEnum):
    """DENM CauseCodeType (TS 102 894-2), the ones the scenarios use."""

    RESERVED = 0
    TRAFFIC_CONDITION = 1
    ACCIDENT = 2
    ROADWORKS = 3
    ADVERSE_WEATHER_ADHESION = 6
    HAZARDOUS_LOCATION_OBSTACLE = 10
    HUMAN_PRESENCE_ON_ROAD = 12
    COLLISION_RISK = 97
    DANGEROUS_SITUATION = 99


class Termination(IntEnum):
    """DENM Termination."""

    NONE = -1
    """Not a termination (a new or updated event)."""
    IS_CANCELLATION = 0
    IS_NEGATION = 1


@dataclass(frozen=True)
class Denm:
    """Decentralized Environmental Notification Message."""

    station_id: int
    station_type: StationType
    originating_station: int
    """ActionID.originatingStationID."""
    sequence_number: int
    """ActionID.sequenceNumber (0..65535)."""
    detection_time: float
    """ManagementContainer.detectionTime [s] simulation time."""
    reference_time: float
    """ManagementContainer.referenceTime [s]: the time of this version of the event."""
    x: float
    """Event position in the net frame [m]."""
    y: float
    latitude: float
    """ManagementContainer.eventPosition [deg]."""
    longitude: float
    """[deg]."""
    cause: CauseCode = CauseCode.ROADWORKS
    """SituationContainer.eventType.causeCode."""
    sub_cause: int = 0
    """SituationContainer.eventType.subCauseCode."""
    relevance_distance: float = 500.0
    """ManagementContainer.relevanceDistance, as a radius [m]."""
    validity_duration: float = 600.0
    """ManagementContainer.validityDuration [s]."""
    termination: Termination = Termination.NONE
    """ManagementContainer.termination."""
    closed_lanes: tuple[str, ...] = ()
    """RoadWorksContainerExtended.closedLanes, as SUMO lane ids."""
    event_extent: float = 0.0
    """Length of the event zone along the road from the event position [m]."""


Message = Cam | Cpm | Denm
"""Any V2X message."""


@dataclass(frozen=True)
class Delivery:
    """A message as a station received it through the channel model."""

    message: Message = field(repr=False)
    sender: int
    """Sending station id."""
    t_sent: float
    """[s]."""
    t_received: float
    """[s]."""
