"""Obstacle predictions from what the ego receives over V2X (no ground truth).

`ObstacleTracker` keeps the latest report of every object from the PlanRequests' V2X
deliveries: CPM perceived objects (roadside units' and, where the scenario delivers them, the
ego's own sensors) and CAMs of other stations. Reports of the same road user from several
sources are merged when their positions, brought to the same time, lie within `merge_gate` of
each other and their classes agree (the most precise report wins). A report that is older than
`track_timeout` is dropped (a pedestrian's or cyclist's after `vru_timeout`: with lossy V2X a
walker standing at the kerb may go unreported for longer than a second, and forgetting it is
what brushes it); vehicles that are the ego itself (CPMs of roadside units see it) are
dropped by position (a report of a vehicle within 0.4 ego lengths of the ego's footprint centre).

`predict` turns each track into a constant-velocity Gaussian prediction over the horizon: mean
mu(tau) = p + v (age + tau), covariance Sigma_0 plus a growing part, wider along the object's
motion than across it (see `predict`), with age the report's age at the request time.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from v2x.messages import Cam, Cpm, StationType
from v2x.plan import ObjectClass, PlanRequest

from ..vehicle.footprint import cog_to_centre

_VRU = (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST)

STATION_CLASS = {
    StationType.PEDESTRIAN: ObjectClass.PEDESTRIAN,
    StationType.CYCLIST: ObjectClass.CYCLIST,
}


@dataclass(frozen=True)
class Track:
    """The latest report of one object."""

    key: tuple
    cls: ObjectClass
    t: float
    """Measurement time [s]."""
    x: float
    y: float
    vx: float
    vy: float
    length: float
    width: float
    var: tuple[float, float, float]
    """(s_xx, s_xy, s_yy) [m^2]."""

    @property
    def radius(self) -> float:
        """Radius of the single disc the obstacle is modelled as [m]: the half diagonal for a VRU
        or a static object; for a vehicle the half width plus a quarter of its excess length
        (vehicles are long: the full half diagonal would block the neighbouring lane)."""
        if self.cls is ObjectClass.VEHICLE:
            return 0.5 * self.width + 0.25 * max(self.length - self.width, 0.0)
        return 0.5 * math.hypot(max(self.length, 0.3), max(self.width, 0.3))


@dataclass(frozen=True)
class Prediction:
    """One obstacle over the horizon: arrays over the stages 0..N."""

    track: Track
    mu: np.ndarray
    """(N+1, 2) mean positions [m]."""
    sigma: np.ndarray
    """(N+1, 3) covariances (s_xx, s_xy, s_yy) [m^2]."""
    radius: float


class ObstacleTracker:
    """Tracks from V2X deliveries, kept across requests."""

    def __init__(
        self,
        track_timeout: float = 1.0,
        sigma_pos_min: float = 0.1,
        merge_gate: float = 1.5,
        vru_timeout: float | None = None,
    ) -> None:
        self.track_timeout = track_timeout
        self.vru_timeout = track_timeout if vru_timeout is None else vru_timeout
        self.sigma_pos_min = sigma_pos_min
        self.merge_gate = merge_gate
        self.tracks: dict[tuple, Track] = {}
        self._renames: dict = {}

    def reset(self) -> None:
        self.tracks.clear()
        self._renames.clear()

    def update(self, request: PlanRequest) -> list[Track]:
        """Take the request's deliveries in; the live, merged tracks at the request time."""
        v0 = self.sigma_pos_min**2
        for d in request.v2x:
            msg = d.message
            if isinstance(msg, Cpm):
                for o in msg.objects:
                    key = ("cpm", msg.station_id, o.object_id)
                    t = msg.generation_time + o.measurement_delta_time
                    sxx, syy, sxy = o.pos_cov
                    self._put(
                        Track(
                            key=key,
                            cls=o.classification,
                            t=t,
                            x=o.x,
                            y=o.y,
                            vx=o.vx,
                            vy=o.vy,
                            length=o.length,
                            width=o.width,
                            var=(max(sxx, v0), sxy, max(syy, v0)),
                        )
                    )
            elif isinstance(msg, Cam):
                key = ("cam", msg.station_id)
                var = max((msg.pos_confidence / 2.4477) ** 2, v0)  # 95 % ellipse -> 1 sigma
                self._put(
                    Track(
                        key=key,
                        cls=STATION_CLASS.get(msg.station_type, ObjectClass.VEHICLE),
                        t=msg.generation_time,
                        x=msg.x,
                        y=msg.y,
                        vx=msg.speed * math.cos(msg.heading),
                        vy=msg.speed * math.sin(msg.heading),
                        length=msg.length,
                        width=msg.width,
                        var=(var, 0.0, var),
                    )
                )
        t = request.t
        self.tracks = {
            k: tr
            for k, tr in self.tracks.items()
            if t - tr.t <= (self.vru_timeout if tr.cls in _VRU else self.track_timeout)
        }
        ego = request.ego
        centre = cog_to_centre(ego.cog_to_front, ego.length)
        cx, cy = ego.x + centre * math.cos(ego.heading), ego.y + centre * math.sin(ego.heading)
        out: list[Track] = []
        at: list[tuple] = []  # (class, x, y) of out's tracks now (not LEGACY2)
        # most precise first, then merge the rest into it; a merged object is named by the
        # smallest key of its reports, so that its identity does not flip between sources
        for tr in sorted(self.tracks.values(), key=lambda r: (r.var[0] + r.var[2], -r.t, r.key)):
            px, py = tr.x + tr.vx * (t - tr.t), tr.y + tr.vy * (t - tr.t)
            if tr.cls is ObjectClass.VEHICLE and math.hypot(px - cx, py - cy) < 0.4 * ego.length:
                continue  # the ego itself, as someone else perceives it
            if not LEGACY2:  # the kept tracks' positions now taken once (the same numbers)
                for i, (kc, kx, ky) in enumerate(at):
                    if kc == tr.cls and math.hypot(kx - px, ky - py) < self.merge_gate:
                        if tr.key < out[i].key:
                            out[i] = self._renamed(out[i], tr.key)
                        break
                else:
                    out.append(tr)
                    at.append((tr.cls, px, py))
                continue
            for i, kept in enumerate(out):
                kx, ky = kept.x + kept.vx * (t - kept.t), kept.y + kept.vy * (t - kept.t)
                if kept.cls == tr.cls and math.hypot(kx - px, ky - py) < self.merge_gate:
                    if tr.key < kept.key:
                        out[i] = dataclasses.replace(kept, key=tr.key)
                    break
            else:
                out.append(tr)
        return sorted(out, key=lambda r: r.key)

    def _renamed(self, tr: Track, key: tuple) -> Track:
        """`dataclasses.replace(tr, key=key)`; not `LEGACY3`: the one made in an earlier cycle
        for the same track object and key (a merged report stays the same for several cycles;
        a track is immutable, so an equal one)."""
        if LEGACY3:
            return dataclasses.replace(tr, key=key)
        memo = self._renames
        got = memo.get(id(tr))
        if got is not None and got[0] is tr and got[1] == key:
            return got[2]
        if len(memo) > 256:
            memo.clear()
        new = dataclasses.replace(tr, key=key)
        memo[id(tr)] = (tr, key, new)  # tr kept alive: its id is not reused while here
        return new

    def _put(self, tr: Track) -> None:
        old = self.tracks.get(tr.key)
        if old is None or tr.t >= old.t:
            self.tracks[tr.key] = tr


def predict(
    tracks: list[Track],
    t: float,
    n_stages: int,
    dt: float,
    sigma_speed: float,
    sigma_max: float = float("inf"),
    sigma_along: float | None = None,
    sigma_along_max: float | None = None,
) -> list[Prediction]:
    """Constant-velocity predictions with growing covariance at t + k dt, k = 0..n_stages.

    The added standard deviation grows as sigma_speed tau across the object's motion and as
    sigma_along tau along it (a walker may stop or hurry; it rarely turns on the spot), each
    capped (sigma_max, sigma_along_max). A standing road user grows the same in every
    direction; a static object (a bollard, a parked box) does not grow.
    """
    sigma_along = sigma_speed if sigma_along is None else sigma_along
    sigma_along_max = sigma_max if sigma_along_max is None else sigma_along_max
    tau = dt * np.arange(n_stages + 1)
    if not LEGACY:
        return _predict_all(tracks, t, tau, sigma_speed, sigma_max, sigma_along, sigma_along_max)
    out = []
    for tr in tracks:
        age = max(t - tr.t, 0.0)
        h = age + tau
        mu = np.stack([tr.x + tr.vx * h, tr.y + tr.vy * h], axis=1)
        speed = math.hypot(tr.vx, tr.vy)
        cross = np.minimum((sigma_speed * h) ** 2, sigma_max**2)
        if tr.cls is ObjectClass.STATIC:  # it stays where it was measured
            along = cross = np.zeros_like(h)
            c, s = 1.0, 0.0
        elif speed > 0.2:
            along = np.minimum((sigma_along * h) ** 2, sigma_along_max**2)
            c, s = tr.vx / speed, tr.vy / speed
        else:
            along, c, s = cross, 1.0, 0.0
        sxx = tr.var[0] + along * c * c + cross * s * s
        syy = tr.var[2] + along * s * s + cross * c * c
        sxy = tr.var[1] + (along - cross) * c * s
        sigma = np.stack([sxx, sxy, syy], axis=1)
        out.append(Prediction(track=tr, mu=mu, sigma=sigma, radius=tr.radius))
    return out


LEGACY = False
"""`predict` a track at a time (before issue 22; the same numbers): the benchmark's baseline."""
LEGACY3 = False
"""`predict` with `np.where` over the static and moving tracks also when all or none are and
every track's row made anew, and the tracker renaming a merged track anew every cycle (before
issue 22's third round outside the solver; the same numbers and tracks): the benchmark's
baseline."""
LEGACY2 = False
"""`predict`'s covariances stacked by `np.stack` (before issue 22's second round outside the
solver; the same numbers): the benchmark's baseline."""


def predict_for(cfg, tracks: list[Track], t: float) -> list[Prediction]:
    """`predict` over the horizon of a `CaMpcSettings` (its stages, step and growth)."""
    return predict(
        tracks, t, cfg.horizon_steps, cfg.dt,
        cfg.sigma_speed, cfg.sigma_max, cfg.sigma_along, cfg.sigma_along_max,
    )  # fmt: skip


def _predict_all(tracks, t, tau, sigma_speed, sigma_max, sigma_along, sigma_along_max):
    """`predict` of every track at once: the same expressions, element by element, on
    (tracks, N+1) arrays (the speeds and directions per track as before, with `math`)."""
    if not tracks:
        return []
    rows = []
    if not LEGACY3:  # a track's row but its age made once per track object (`_ROWS`)
        if len(_ROWS) > 1024:
            _ROWS.clear()
        radii = []
        for tr in tracks:
            got = _ROWS.get(id(tr))
            if got is None or got[0] is not tr:
                got = _ROWS[id(tr)] = (tr, _track_row(tr), tr.radius)  # tr kept: id not reused
            rows.append((max(t - tr.t, 0.0),) + got[1])
            radii.append(got[2])
        tab = np.array(rows, dtype=float)
        var = tab[:, 9:12]
    else:
        for tr in tracks:  # per track: (age, x, vx, y, vy, direction, static, moving)
            speed = math.hypot(tr.vx, tr.vy)
            static = tr.cls is ObjectClass.STATIC
            go = not static and speed > 0.2
            c, s = (tr.vx / speed, tr.vy / speed) if go else (1.0, 0.0)
            rows.append((max(t - tr.t, 0.0), tr.x, tr.vx, tr.y, tr.vy, c, s, static, go))
        tab = np.array(rows, dtype=float)  # the columns: the numbers of the lists before
        var = np.array([tr.var for tr in tracks], dtype=float)
        radii = [tr.radius for tr in tracks]
    h = tab[:, 0:1] + tau
    mu = np.empty((len(tracks), tau.size, 2))
    mu[:, :, 0] = tab[:, 1:2] + tab[:, 2:3] * h
    mu[:, :, 1] = tab[:, 3:4] + tab[:, 4:5] * h
    c, s = tab[:, 5:6], tab[:, 6:7]
    cross = np.minimum((sigma_speed * h) ** 2, sigma_max**2)
    n_static = sum(row[7] for row in rows)
    n_moving = sum(row[8] for row in rows)
    if LEGACY3 or n_static or 0 < n_moving < len(rows):
        static, moving = tab[:, 7:8] > 0.0, tab[:, 8:9] > 0.0
        along = np.where(moving, np.minimum((sigma_along * h) ** 2, sigma_along_max**2), cross)
        zero = np.zeros_like(h)
        along = np.where(static, zero, along)
        cross = np.where(static, zero, cross)
    elif n_moving:  # every track moving, none static: the branches `np.where` picks
        along = np.minimum((sigma_along * h) ** 2, sigma_along_max**2)
    else:  # every track standing, none static
        along = cross
    sxx = var[:, 0:1] + along * c * c + cross * s * s
    syy = var[:, 2:3] + along * s * s + cross * c * c
    sxy = var[:, 1:2] + (along - cross) * c * s
    if LEGACY2:
        sigma = np.stack([sxx, sxy, syy], axis=2)
    else:  # the same columns, filled in place
        sigma = np.empty(sxx.shape + (3,))
        sigma[:, :, 0], sigma[:, :, 1], sigma[:, :, 2] = sxx, sxy, syy
    return [
        Prediction(track=tr, mu=mu[i], sigma=sigma[i], radius=radii[i])
        for i, tr in enumerate(tracks)
    ]


_ROWS: dict = {}
"""`_predict_all`: id of a track -> (the track, `_track_row`, its radius)."""


def _track_row(tr: Track) -> tuple:
    """`_predict_all`'s row of a track but its age: (x, vx, y, vy, direction, static, moving,
    s_xx, s_xy, s_yy), the numbers its lists take (a track is immutable)."""
    speed = math.hypot(tr.vx, tr.vy)
    static = tr.cls is ObjectClass.STATIC
    go = not static and speed > 0.2
    c, s = (tr.vx / speed, tr.vy / speed) if go else (1.0, 0.0)
    return (tr.x, tr.vx, tr.y, tr.vy, c, s, static, go) + tuple(tr.var)
