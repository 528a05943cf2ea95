"""CAM generation: the CA basic service's frequency rules of EN 302 637-2 V1.4.1, clause 6.1.3.

`CamService.update` is called every simulation step with the station's state. Every
T_CheckCamGen (`CamSettings.t_check`, on a grid that starts at the first call) it checks the two
generation conditions and returns a `Cam` when one holds:

1. *dynamics*: the time since the last CAM is >= T_GenCam_Dcc (`t_gen_min` here: no DCC) and the
   heading changed by more than 4 deg, or the reference position moved more than 4 m, or the speed
   changed by more than 0.5 m/s, each against the values in the last CAM. T_GenCam is then set to
   the time elapsed since the last CAM (clipped to [t_gen_min, t_gen_max]) and kept for the next
   N_GenCam (3) consecutive CAMs, after which it goes back to T_GenCamMax;
2. *time*: the time since the last CAM is >= T_GenCam (and >= T_GenCam_Dcc).

When both hold at one check, condition 1 is taken (T_GenCam is set again). The first call
always generates a CAM. Consequences worth knowing: a station driving straight at a constant
speed v sends at 1 Hz only while v * 1 s <= 4 m; faster, the position rule fires every
`t_check * (floor(4 m / (v t_check)) + 1)` s (13.89 m/s: every 0.3 s).

The low-frequency container goes with the first CAM and then with the first CAM generated
>= 500 ms after the last CAM that had one. Its path history is read as follows (the standard
leaves the spacing to the implementation):

- a path point is recorded at every `update` call at which the station has moved at least
  `path_history_spacing` (1 m) from the last recorded point or turned by at least
  `path_history_turn` (2 deg) from its heading there, or when no point is kept (the first
  call; a parked station whose only point aged out);
- at most `path_history_length` (40) points are kept, none older than `path_history_max_age`
  (40 s);
- in a CAM the points are offsets of those past positions from the CAM's reference position
  (east, north [m], as `messages.PathPoint` defines them, not deltas between consecutive points)
  with their ages [s] > 0, newest first.

The net frame's x and y are taken as east and north.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from .angles import wrap_angle
from .messages import Cam, CamLowFrequency, DriveDirection, PathPoint, PlatoonRole, StationType

EPS = 1e-6
"""Tolerance of time comparisons [s] (simulation times are sums of 0.05 s steps)."""


@dataclass(frozen=True)
class CamSettings:
    """Parameters of the CAM generation rules (defaults: EN 302 637-2 V1.4.1)."""

    t_check: float = 0.1
    """T_CheckCamGen: period of the condition checks [s] (<= t_gen_min)."""
    t_gen_min: float = 0.1
    """T_GenCamMin, also used as T_GenCam_Dcc (no DCC in this model) [s]."""
    t_gen_max: float = 1.0
    """T_GenCamMax: the longest interval between CAMs [s]."""
    heading_threshold: float = math.radians(4.0)
    """Heading change since the last CAM that triggers a CAM (strictly more than) [rad]."""
    position_threshold: float = 4.0
    """Distance from the last CAM's reference position that triggers a CAM (more than) [m]."""
    speed_threshold: float = 0.5
    """Speed change since the last CAM that triggers a CAM (more than) [m/s]."""
    n_gen_cam: int = 3
    """N_GenCam: how many CAMs keep a T_GenCam set by a dynamics-triggered CAM."""
    t_low_frequency: float = 0.5
    """Least time between two CAMs with the low-frequency container [s]."""
    path_history_length: int = 40
    """Most path points kept and sent."""
    path_history_spacing: float = 1.0
    """Distance travelled from the last path point that records a new one [m]."""
    path_history_turn: float = math.radians(2.0)
    """Heading change from the last path point that records a new one [rad]."""
    path_history_max_age: float = 40.0
    """Path points older than this are dropped [s]."""

    def __post_init__(self) -> None:
        if not 0.0 < self.t_gen_min <= self.t_gen_max:
            raise ValueError(
                f"need 0 < t_gen_min <= t_gen_max, got {self.t_gen_min}, {self.t_gen_max}"
            )
        if not 0.0 < self.t_check <= self.t_gen_min + EPS:
            raise ValueError(f"t_check must be in (0, t_gen_min], got {self.t_check}")
        for name in (
            "heading_threshold",
            "position_threshold",
            "speed_threshold",
            "t_low_frequency",
            "path_history_spacing",
            "path_history_turn",
            "path_history_max_age",
        ):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.n_gen_cam < 0:
            raise ValueError(f"n_gen_cam must be >= 0, got {self.n_gen_cam}")
        if not 0 <= self.path_history_length <= 40:
            raise ValueError(
                f"path_history_length must be in [0, 40], got {self.path_history_length}"
            )


@dataclass(frozen=True)
class StationState:
    """What a station knows of itself at one instant (SI units, math angles)."""

    t: float
    """Simulation time [s]."""
    x: float
    """Reference position in the net frame (east) [m]."""
    y: float
    """[m] (north)."""
    latitude: float
    """[deg]."""
    longitude: float
    """[deg]."""
    heading: float
    """[rad], counter-clockwise from east."""
    speed: float
    """[m/s]; negative when reversing."""
    accel: float = 0.0
    """Longitudinal acceleration [m/s^2]."""
    yaw_rate: float = 0.0
    """[rad/s], positive counter-clockwise."""
    curvature: float = 0.0
    """[1/m], positive turning left."""
    length: float = 4.5
    """[m]."""
    width: float = 1.8
    """[m]."""


class CamService:
    """The CA basic service of one station: decides when to send a CAM and builds it.

    :param station_id: ItsPduHeader.stationID
    :param station_type: the station's StationType
    :param settings: generation rule parameters
    :param role: the station's role, carried in the low-frequency container; the attribute
        `role` may be changed between calls (a platoon that splits)
    """

    def __init__(
        self,
        station_id: int,
        station_type: StationType,
        settings: CamSettings = CamSettings(),
        role: PlatoonRole = PlatoonRole.NONE,
    ) -> None:
        if not 0 <= station_id < 2**32:
            raise ValueError(f"station_id must be in [0, 2^32), got {station_id}")
        self.station_id = station_id
        self.station_type = station_type
        self.settings = settings
        self.role = role
        self._t0: float | None = None
        """Time of the first call: origin of the check grid [s]."""
        self._k = 0
        """Index of the next check on the grid."""
        self._last: StationState | None = None
        """State at the last CAM."""
        self._t_gen_cam = settings.t_gen_max
        """Current T_GenCam [s]."""
        self._n_left = 0
        """CAMs still to be sent with a dynamics-set T_GenCam."""
        self._t_last_lf: float | None = None
        """Time of the last CAM with the low-frequency container [s]."""
        self._history: deque[tuple[float, float, float, float]] = deque(
            maxlen=settings.path_history_length or None
        )
        """Recorded path points (t, x, y, heading), oldest first."""

    @property
    def t_gen_cam(self) -> float:
        """The current T_GenCam [s]."""
        return self._t_gen_cam

    def update(self, state: StationState) -> Cam | None:
        """Advance to `state.t`; the CAM generated now, if one is due."""
        cam = None
        cfg = self.settings
        if self._t0 is None:
            self._t0 = state.t
        if state.t >= self._t0 + self._k * cfg.t_check - EPS:
            self._k = math.floor((state.t - self._t0) / cfg.t_check + EPS) + 1
            if self._due(state):
                cam = self._generate(state)
        self._record(state)
        return cam

    # -- rules ------------------------------------------------------------------------------
    def _due(self, s: StationState) -> bool:
        cfg = self.settings
        last = self._last
        if last is None:
            return True
        elapsed = s.t - last.t
        if elapsed < cfg.t_gen_min - EPS:
            return False
        dynamics = (
            abs(wrap_angle(s.heading - last.heading)) > cfg.heading_threshold
            or math.hypot(s.x - last.x, s.y - last.y) > cfg.position_threshold
            or abs(s.speed - last.speed) > cfg.speed_threshold
        )
        if dynamics:
            self._t_gen_cam = min(max(elapsed, cfg.t_gen_min), cfg.t_gen_max)
            self._n_left = cfg.n_gen_cam
            if self._n_left == 0:
                self._t_gen_cam = cfg.t_gen_max
            return True
        if elapsed >= self._t_gen_cam - EPS:
            if self._n_left > 0:
                self._n_left -= 1
                if self._n_left == 0:
                    self._t_gen_cam = cfg.t_gen_max
            return True
        return False

    def _generate(self, s: StationState) -> Cam:
        cfg = self.settings
        low = None
        if self._t_last_lf is None or s.t - self._t_last_lf >= cfg.t_low_frequency - EPS:
            low = CamLowFrequency(path_history=self._path_points(s), platoon_role=self.role)
            self._t_last_lf = s.t
        self._last = s
        return Cam(
            station_id=self.station_id,
            station_type=self.station_type,
            generation_time=s.t,
            x=s.x,
            y=s.y,
            latitude=s.latitude,
            longitude=s.longitude,
            heading=s.heading % (2.0 * math.pi),
            speed=abs(s.speed),
            drive_direction=DriveDirection.BACKWARD if s.speed < 0.0 else DriveDirection.FORWARD,
            length=s.length,
            width=s.width,
            longitudinal_acceleration=s.accel,
            curvature=s.curvature,
            yaw_rate=s.yaw_rate,
            low_frequency=low,
        )

    # -- path history -----------------------------------------------------------------------
    def _record(self, s: StationState) -> None:
        cfg = self.settings
        h = self._history
        if cfg.path_history_length == 0:
            return  # no path history kept
        while h and s.t - h[0][0] > cfg.path_history_max_age + EPS:
            h.popleft()
        if h:
            _, px, py, ph = h[-1]
            if (
                math.hypot(s.x - px, s.y - py) < cfg.path_history_spacing
                and abs(wrap_angle(s.heading - ph)) < cfg.path_history_turn
            ):
                return
        h.append((s.t, s.x, s.y, s.heading))

    def _path_points(self, s: StationState) -> tuple[PathPoint, ...]:
        max_age = self.settings.path_history_max_age + EPS
        return tuple(
            PathPoint(dx=px - s.x, dy=py - s.y, dt=s.t - pt)
            for pt, px, py, _ in reversed(self._history)
            if EPS < s.t - pt <= max_age
        )
