"""CPM generation: the CP service's generation and object inclusion rules of TS 103 324 V2.1.1.

`CpmService.update` is called every simulation step with the station's current detections. A
generation event happens every T_GenCpm (`CpmSettings.t_gen`, 100 ms, on a grid that starts at
the first call). At each event every detected object is checked against the object inclusion
rules; a CPM is generated when at least one object is selected or the sensor information
container is due, and no CPM otherwise.

The reading implemented here:

- an object that is not a VRU is selected when it is new (never included, or forgotten, see
  below), or since it was last included its reference point moved more than 4 m, or its ground
  speed changed by more than 0.5 m/s, or its heading changed by more than 4 deg, or it was last
  included >= T_GenCpmMax (1 s) ago;
- a pedestrian or cyclist (ObjectClass.is_vru, the standard's "person"/"animal" classes for
  which only time counts) is selected when it is new or was last included >= 500 ms ago; the
  dynamics thresholds do not apply to it;
- with `vru_grouping` (off by default), when any VRU is selected, every VRU that would become
  due at the next generation event (last included >= 500 ms - T_GenCpm ago) is selected as well,
  the standard's optional reduction of the number of CPMs;
- an object not detected for longer than `track_memory` is forgotten, so that a re-detection
  counts as new; the object identity is the `Detection.object_id` the sensor model keeps stable;
- the sensor information container goes with the first CPM and then whenever >= 1 s passed
  since it was last sent (a CPM carrying only sensor information is sent when it is due);
- not modelled: the object confidence threshold, free-space addenda, message segmentation and
  DCC.

Detections are absolute in the net frame; the codec writes them relative to the reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from .angles import wrap_angle
from .messages import Cpm, PerceivedObject, SensorInfo, StationType
from .plan import ObjectClass

EPS = 1e-6
"""Tolerance of time comparisons [s]."""


@dataclass(frozen=True)
class Detection:
    """An object as a station's sensors measured it (net frame, SI units)."""

    object_id: int
    """Identity kept stable while the object is tracked (0..65535)."""
    t: float
    """Measurement time [s]."""
    x: float
    """Reference point (footprint centre) x [m]."""
    y: float
    """[m]."""
    vx: float
    """Velocity east [m/s]."""
    vy: float
    """Velocity north [m/s]."""
    ax: float
    """Acceleration east [m/s^2]."""
    ay: float
    """Acceleration north [m/s^2]."""
    heading: float
    """[rad]."""
    length: float
    """[m]."""
    width: float
    """[m]."""
    cls: ObjectClass
    """Classification."""
    pos_cov: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Position covariance (var_x, var_y, cov_xy) [m^2]."""

    @property
    def speed(self) -> float:
        """Ground speed [m/s]."""
        return math.hypot(self.vx, self.vy)


@dataclass(frozen=True)
class CpmSettings:
    """Parameters of the CPM generation rules (defaults: TS 103 324 V2.1.1)."""

    t_gen: float = 0.1
    """T_GenCpm: period of the generation events [s]."""
    position_threshold: float = 4.0
    """Movement of an object since it was last included that selects it (more than) [m]."""
    speed_threshold: float = 0.5
    """Ground speed change that selects an object (more than) [m/s]."""
    heading_threshold: float = math.radians(4.0)
    """Heading change that selects an object (more than) [rad]."""
    t_object_max: float = 1.0
    """T_GenCpmMax: an object last included this long ago is selected again [s]."""
    t_vru: float = 0.5
    """A pedestrian or cyclist last included this long ago is selected again [s]."""
    vru_grouping: bool = False
    """Also select the VRUs due at the next event whenever a VRU is selected."""
    t_sensor_info: float = 1.0
    """Interval of the sensor information container [s]."""
    track_memory: float = 1.0
    """An object not detected for longer than this is forgotten [s]."""

    def __post_init__(self) -> None:
        for name in ("t_gen", "t_object_max", "t_vru", "t_sensor_info"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0 s, got {getattr(self, name)}")
        for name in ("position_threshold", "speed_threshold", "heading_threshold", "track_memory"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")


@dataclass
class _Track:
    t_included: float
    x: float
    y: float
    speed: float
    heading: float
    t_seen: float


class CpmService:
    """The CP service of one station.

    :param station_id: ItsPduHeader.stationID
    :param station_type: the station's StationType
    :param sensors: the sensor information container (for a roadside unit, fixed); a moving
        station passes its current one to `update`
    :param settings: generation rule parameters
    """

    def __init__(
        self,
        station_id: int,
        station_type: StationType,
        sensors: tuple[SensorInfo, ...] = (),
        settings: CpmSettings = CpmSettings(),
    ) -> None:
        if not 0 <= station_id < 2**32:
            raise ValueError(f"station_id must be in [0, 2^32), got {station_id}")
        self.station_id = station_id
        self.station_type = station_type
        self.sensors = tuple(sensors)
        self.settings = settings
        self._t0: float | None = None
        self._k = 0
        self._t_sensor_info: float | None = None
        self._tracks: dict[int, _Track] = {}

    def update(
        self,
        t: float,
        station_x: float,
        station_y: float,
        lat: float,
        lon: float,
        heading: float,
        detections: Sequence[Detection],
        sensors: tuple[SensorInfo, ...] | None = None,
    ) -> Cpm | None:
        """Advance to time t [s]; the CPM generated now, if any.

        :param station_x: the station's reference position in the net frame [m]
        :param station_y: [m]
        :param lat: reference latitude [deg]
        :param lon: reference longitude [deg]
        :param heading: the station's heading [rad]
        :param detections: the objects the station perceives now (one per object id)
        :param sensors: the current sensor information (net-frame poses of a moving
            station's sensors); default: the one given at construction
        """
        cfg = self.settings
        if self._t0 is None:
            self._t0 = t
        if t < self._t0 + self._k * cfg.t_gen - EPS:
            return None
        self._k = math.floor((t - self._t0) / cfg.t_gen + EPS) + 1
        sensors = self.sensors if sensors is None else tuple(sensors)

        unique: dict[int, Detection] = {}
        for d in detections:
            unique.setdefault(d.object_id, d)
        self._forget(t, unique)
        selected = self._select(t, unique)

        info_due = bool(sensors) and (
            self._t_sensor_info is None or t - self._t_sensor_info >= cfg.t_sensor_info - EPS
        )
        if not selected and not info_due:
            return None
        if info_due:
            self._t_sensor_info = t
        objects = []
        for d in selected:
            self._tracks[d.object_id] = _Track(
                t_included=t, x=d.x, y=d.y, speed=d.speed, heading=d.heading, t_seen=d.t
            )
            objects.append(
                PerceivedObject(
                    object_id=d.object_id,
                    measurement_delta_time=d.t - t,
                    x=d.x,
                    y=d.y,
                    vx=d.vx,
                    vy=d.vy,
                    ax=d.ax,
                    ay=d.ay,
                    heading=d.heading,
                    length=d.length,
                    width=d.width,
                    classification=d.cls,
                    pos_cov=tuple(d.pos_cov),
                )
            )
        return Cpm(
            station_id=self.station_id,
            station_type=self.station_type,
            generation_time=t,
            x=station_x,
            y=station_y,
            latitude=lat,
            longitude=lon,
            heading=heading,
            sensors=sensors if info_due else (),
            objects=tuple(objects),
        )

    def _forget(self, t: float, detected: dict[int, Detection]) -> None:
        for oid, d in detected.items():
            tr = self._tracks.get(oid)
            if tr is not None:
                tr.t_seen = d.t
        memory = self.settings.track_memory
        for oid in [o for o, tr in self._tracks.items() if t - tr.t_seen > memory + EPS]:
            del self._tracks[oid]

    def _select(self, t: float, detected: dict[int, Detection]) -> list[Detection]:
        cfg = self.settings
        selected: list[Detection] = []
        vru_waiting: list[Detection] = []
        for d in detected.values():
            tr = self._tracks.get(d.object_id)
            if tr is None:
                selected.append(d)
                continue
            age = t - tr.t_included
            if d.cls.is_vru:
                if age >= cfg.t_vru - EPS:
                    selected.append(d)
                elif age >= cfg.t_vru - cfg.t_gen - EPS:
                    vru_waiting.append(d)
                continue
            if (
                age >= cfg.t_object_max - EPS
                or math.hypot(d.x - tr.x, d.y - tr.y) > cfg.position_threshold
                or abs(d.speed - tr.speed) > cfg.speed_threshold
                or abs(wrap_angle(d.heading - tr.heading)) > cfg.heading_threshold
            ):
                selected.append(d)
        if cfg.vru_grouping and vru_waiting and any(d.cls.is_vru for d in selected):
            chosen = {d.object_id for d in selected} | {d.object_id for d in vru_waiting}
            selected = [d for d in detected.values() if d.object_id in chosen]
        return selected
