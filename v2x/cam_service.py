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

import numpy as np

from .angles import wrap_angle, wrap_angles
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


class CamFleet:
    """The CA basic services of many stations at once: `CamService`'s rules as array operations.

    Each station has a slot (`add`); `check` runs the generation rules of every station given
    at one time t, `path_points` reads a due station's path history for its CAM, and `record`
    then records the path points of that time, as `CamService.update` does for one station (the
    same comparisons on the same float64 values: a station's decisions are bit for bit
    `CamService`'s; a comparison within 1e-9 of its threshold is recomputed with the scalar
    formula, so that numpy's hypot and modulo cannot flip one).

    :param settings: the generation rules' parameters, shared by every station
    """

    def __init__(self, settings: CamSettings = CamSettings()) -> None:
        self.settings = settings
        self.size = 0
        self._alloc(64)

    def _alloc(self, cap: int) -> None:
        L = max(self.settings.path_history_length, 1)
        old = getattr(self, "_cap", 0)

        def grow(name: str, fill, dtype, shape=()) -> None:
            a = np.full((cap,) + shape, fill, dtype=dtype)
            if old:
                a[:old] = getattr(self, name)
            setattr(self, name, a)

        grow("t0", np.nan, float)
        grow("k", 0, np.int64)
        grow("has_last", False, bool)
        grow("last", np.nan, float, (4,))  # t, x, y, heading
        grow("last_speed", np.nan, float)
        grow("t_gen_cam", self.settings.t_gen_max, float)
        grow("n_left", 0, np.int64)
        grow("t_last_lf", np.nan, float)  # NaN: never
        grow("hist", np.nan, float, (L, 4))  # ring of (t, x, y, heading)
        grow("head", 0, np.int64)
        grow("count", 0, np.int64)
        self._cap = cap

    def add(self, n: int = 1) -> np.ndarray:
        """Slots for n new stations (their first `check` generates a CAM)."""
        if self.size + n > self._cap:
            self._alloc(max(2 * self._cap, self.size + n))
        slots = np.arange(self.size, self.size + n)
        self.size += n
        return slots

    def check(
        self, t: float, slots: np.ndarray, x, y, heading, speed
    ) -> tuple[np.ndarray, np.ndarray]:
        """Run the generation rules of the stations `slots` at time t [s] with their states.

        :returns: (due, low): bool per station: a CAM is generated now; it carries the
            low-frequency container
        """
        cfg = self.settings
        n = len(slots)
        due = np.zeros(n, dtype=bool)
        low = np.zeros(n, dtype=bool)
        if n == 0:
            return due, low
        t0 = self.t0[slots]
        fresh = np.isnan(t0)
        if fresh.any():
            self.t0[slots[fresh]] = t
            t0 = np.where(fresh, t, t0)
        k = self.k[slots]
        on = t >= t0 + k * cfg.t_check - EPS
        if not on.any():
            return due, low
        i = np.flatnonzero(on)
        s = slots[i]
        self.k[s] = np.floor((t - t0[i]) / cfg.t_check + EPS).astype(np.int64) + 1
        first = ~self.has_last[s]
        last = self.last[s]
        elapsed = t - last[:, 0]
        ok = first | ~(elapsed < cfg.t_gen_min - EPS)
        hx, hy, hh = x[i], y[i], heading[i]
        dist = np.hypot(hx - last[:, 1], hy - last[:, 2])
        turn = np.abs(wrap_angles(hh - last[:, 3]))
        dv = np.abs(speed[i] - self.last_speed[s])
        d_head = turn > cfg.heading_threshold
        d_pos = dist > cfg.position_threshold
        near = (
            ~first
            & ok
            & (
                (np.abs(turn - cfg.heading_threshold) < 1e-9)
                | (np.abs(dist - cfg.position_threshold) < 1e-9)
            )
        )
        for j in np.flatnonzero(near):  # the scalar formulas where a threshold is that close
            lx, ly, lh = last[j, 1], last[j, 2], last[j, 3]
            d_head[j] = abs(wrap_angle(float(hh[j]) - float(lh))) > cfg.heading_threshold
            d_pos[j] = math.hypot(float(hx[j]) - lx, float(hy[j]) - ly) > cfg.position_threshold
        dyn = ~first & ok & (d_head | d_pos | (dv > cfg.speed_threshold))
        tg = self.t_gen_cam[s]
        nl = self.n_left[s]
        if dyn.any():
            if cfg.n_gen_cam == 0:
                tg = np.where(dyn, cfg.t_gen_max, tg)
            else:
                tg = np.where(
                    dyn, np.minimum(np.maximum(elapsed, cfg.t_gen_min), cfg.t_gen_max), tg
                )
            nl = np.where(dyn, cfg.n_gen_cam, nl)
        timed = ~first & ok & ~dyn & (elapsed >= self.t_gen_cam[s] - EPS)
        if timed.any():
            dec = timed & (nl > 0)
            nl = np.where(dec, nl - 1, nl)
            tg = np.where(dec & (nl == 0), cfg.t_gen_max, tg)
        self.t_gen_cam[s] = tg
        self.n_left[s] = nl
        gen = first | dyn | timed
        if not gen.any():
            return due, low
        g = s[gen]
        tl = self.t_last_lf[g]
        lf = np.isnan(tl) | (t - tl >= cfg.t_low_frequency - EPS)
        self.t_last_lf[g[lf]] = t
        self.has_last[g] = True
        self.last[g, 0] = t
        self.last[g, 1] = hx[gen]
        self.last[g, 2] = hy[gen]
        self.last[g, 3] = hh[gen]
        self.last_speed[g] = speed[i][gen]
        due[i[gen]] = True
        low[i[np.flatnonzero(gen)[lf]]] = True
        return due, low

    def path_points(self, slot: int, t: float, x: float, y: float) -> tuple[PathPoint, ...]:
        """The path history of station `slot` in a CAM generated at t from (x, y), newest first
        (read before `record` of that time, as `CamService` builds it)."""
        return tuple(
            PathPoint(dx=dx, dy=dy, dt=dt) for dx, dy, dt in self.path_offsets(slot, t, x, y)
        )

    def path_offsets(
        self, slot: int, t: float, x: float, y: float
    ) -> list[tuple[float, float, float]]:
        """`path_points` as (dx, dy, dt) tuples, without the PathPoint objects (the same
        floats: the ring's rows read in one indexing, the same Python float arithmetic)."""
        c = int(self.count[slot])
        if c == 0:
            return []
        L = self.hist.shape[1]
        rows = self.hist[slot, (int(self.head[slot]) + np.arange(c - 1, -1, -1)) % L].tolist()
        max_age = self.settings.path_history_max_age + EPS
        return [(px - x, py - y, t - pt) for pt, px, py, _ in rows if EPS < t - pt <= max_age]

    def record(self, t: float, slots: np.ndarray, x, y, heading) -> None:
        """Record the path points of time t (after `check` and the CAMs of t)."""
        cfg = self.settings
        if cfg.path_history_length == 0 or len(slots) == 0:
            return
        L = self.hist.shape[1]
        limit = cfg.path_history_max_age + EPS
        while True:  # age out, oldest first
            c = self.count[slots]
            old = self.hist[slots, self.head[slots], 0]
            drop = (c > 0) & (t - old > limit)
            if not drop.any():
                break
            d = slots[drop]
            self.head[d] = (self.head[d] + 1) % L
            self.count[d] -= 1
        c = self.count[slots]
        head = self.head[slots]
        last = self.hist[slots, (head + c - 1) % L]
        dist = np.hypot(x - last[:, 1], y - last[:, 2])
        turn = np.abs(wrap_angles(heading - last[:, 3]))
        stay = (dist < cfg.path_history_spacing) & (turn < cfg.path_history_turn)
        near = (c > 0) & (
            (np.abs(dist - cfg.path_history_spacing) < 1e-9)
            | (np.abs(turn - cfg.path_history_turn) < 1e-9)
        )
        for j in np.flatnonzero(near):
            _, px, py, ph = last[j].tolist()
            stay[j] = (
                math.hypot(float(x[j]) - px, float(y[j]) - py) < cfg.path_history_spacing
                and abs(wrap_angle(float(heading[j]) - ph)) < cfg.path_history_turn
            )
        add = (c == 0) | ~stay
        if not add.any():
            return
        a = slots[add]
        ca, ha = c[add], head[add]
        pos = (ha + ca) % L
        self.hist[a, pos, 0] = t
        self.hist[a, pos, 1] = x[add]
        self.hist[a, pos, 2] = y[add]
        self.hist[a, pos, 3] = heading[add]
        full = ca == L
        self.head[a[full]] = (ha[full] + 1) % L
        self.count[a[~full]] += 1
