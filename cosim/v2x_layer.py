"""The V2X side of a run: stations, their CAM/CPM/DENM services, the channel, the mailboxes.

Stations are the egos (ids 1, 2, ... in scenario order), the connected SUMO vehicles (vType
parameter `v2x` = "true"; ids from 100 in order of departure) and the roadside units of the
scenario (`[[rsu]]`, their own ids). Every step each station's services decide whether a
message is due (EN 302 637-2 CAM rules, TS 103 324 CPM rules, DENM repetitions); every message
goes through the channel model to every ego other than its sender (range, loss, latency, from the
run's seeded generator) into that ego's mailbox, and -- when a Zenoh session is given -- is
published once on `events/RUN/v2x/{cam,cpm,denm}/STATION` for anyone listening. At each plan
request the ego's mailbox is emptied of what has arrived by then into `PlanRequest.v2x`.

Lat/lon: from the net's projection when it has one, else an equirectangular projection around
(`origin_latitude`, `origin_longitude`) of `[v2x]` -- exact enough (< 1 mm over 1 km) for a
few-hundred-metre scenario.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from hdmap.errors import MapError
from v2x.cam_service import CamFleet, CamService, StationState
from v2x.channel import Channel, ChannelSettings, Mailbox
from v2x.codec import quantize
from v2x.codec_convert import quantize_cam
from v2x.cpm_service import CpmService
from v2x.denm_service import DenmService
from v2x.messages import (
    STATION_ROLES,
    Cam,
    CamLowFrequency,
    CauseCode,
    Cpm,
    Delivery,
    DriveDirection,
    SensorType,
    StationType,
)

from .scenario import Scenario
from .sensors import Perception, SensorSpec, sensor_info
from .world import WorldSnapshot

LEGACY = False
"""True: `_send` quantises an ego's CAM through the wire structs (`codec.quantize`) as before;
False: by `codec_convert.quantize_cam`, the same values bit for bit without them."""
EARTH_RADIUS = 6_371_008.8
"""Mean Earth radius [m]."""
_NO_PATH = CamLowFrequency(path_history=())
"""A fleet CAM's low-frequency container before `quantize_cam` fills its path history."""
EGO_STATION_BASE = 1
VEHICLE_STATION_BASE = 100


@dataclass
class V2xStats:
    sent: Counter = field(default_factory=Counter)
    """Messages generated per kind ("cam", "cpm", "denm")."""
    attempts: int = 0
    """Sender-receiver pairs within range."""
    delivered: int = 0
    received: dict = field(default_factory=dict)
    """Per ego: Counter of received messages per kind."""


class Projection:
    """Net x/y [m] to WGS84 lat/lon [deg]."""

    def __init__(self, network, lat0: float, lon0: float) -> None:
        self._network = network
        self._lat0, self._lon0 = lat0, lon0
        try:
            network.lonlat(0.0, 0.0)
            self._native = True
        except MapError:
            self._native = False

    def __call__(self, x: float, y: float) -> tuple[float, float]:
        if self._native:
            lon, lat = self._network.lonlat(x, y)
            return float(lat), float(lon)
        lat = self._lat0 + math.degrees(y / EARTH_RADIUS)
        lon = self._lon0 + math.degrees(x / (EARTH_RADIUS * math.cos(math.radians(self._lat0))))
        return lat, lon


def _kind(msg) -> str:
    return "cam" if isinstance(msg, Cam) else "cpm" if isinstance(msg, Cpm) else "denm"


class V2xLayer:
    """All stations of a run and what they send to the egos.

    :param scenario: the scenario (its `[v2x]` and `[[rsu]]` tables)
    :param network: the run's RoadNetwork (for lat/lon)
    :param rng: the run's generator for the channel and the sensors
    :param publish: callable(kind, station, message) putting a message on Zenoh, or None; its
        `listened` (if it has one) False while nobody subscribes, so unreached CAMs are not built
    :param tap: callable(t, kind, station, message, latitude, longitude) seeing every message
        as it is sent, with the sender's position (e.g. `cosim.v2x_capture.V2xCapture`), or None
    :param vectorised: the connected vehicles' CAMs by `CamFleet` (all stations at once, a CAM
        built only when it reaches an ego or a publisher / tap sees it); False: one
        `CamService` per vehicle, each CAM built and sent alone (the reference the tests compare
        with: the same messages, draws and deliveries)
    """

    def __init__(
        self,
        scenario: Scenario,
        network,
        rng: np.random.Generator,
        publish=None,
        tap=None,
        vectorised: bool = True,
    ) -> None:
        self.settings = scenario.v2x
        s = self.settings
        self.rng = rng
        self.channel = Channel(
            ChannelSettings(
                range=s.range,
                loss=s.loss,
                loss_at_range=s.loss_at_range,
                latency=s.latency,
                latency_jitter=s.latency_jitter,
            ),
            rng,
        )
        self.project = Projection(network, s.origin_latitude, s.origin_longitude)
        self.publish = publish
        self.tap = tap
        self.stats = V2xStats()
        self.egos = [e.id for e in scenario.egos]
        self.ego_station = {e.id: EGO_STATION_BASE + i for i, e in enumerate(scenario.egos)}
        self.mailboxes = {e: Mailbox() for e in self.egos}
        self.stats.received = {e: Counter() for e in self.egos}
        self.cams: dict[str, CamService] = {}
        for e in scenario.egos:
            self.cams[e.id] = CamService(
                self.ego_station[e.id],
                StationType.PASSENGER_CAR,
                role=STATION_ROLES[e.role],
            )
        self._vehicle_station: dict[str, int] = {}
        self.vectorised = vectorised
        self.fleet = CamFleet()
        """The connected vehicles' CA services (slot i: station VEHICLE_STATION_BASE + i)."""
        self._slot_of_uid = np.full(0, -1, dtype=np.int64)
        """World uid (`ActorArrays.uid`) -> fleet slot; -1: none (not yet, or not connected)."""
        self._vehicle_ids: list[str] = []
        """Fleet slot -> SUMO vehicle id."""
        self.sensor = SensorSpec(
            sensor_id=1,
            sensor_type=SensorType.FUSION,
            range=s.sensor_range,
            fov=s.sensor_fov,
            mount_x=2.0,
            mount_y=0.0,
            mount_yaw=0.0,
            noise_std=s.sensor_noise,
            velocity_noise_std=0.1 * s.sensor_noise,
            mount_z=s.sensor_height,
        )
        self.perception: dict[str, Perception] = {e: Perception((self.sensor,)) for e in self.egos}
        self.cpms: dict[str, CpmService] = {}
        self.rsus = scenario.rsus
        self.rsu_sensor: dict[int, SensorSpec] = {}
        self.rsu_perception: dict[int, Perception] = {}
        self.rsu_cpm: dict[int, CpmService] = {}
        self.denm: dict[int, DenmService] = {}
        self._denm_done: set[int] = set()
        for r in scenario.rsus:
            if r.sensor_range > 0.0:
                spec = SensorSpec(
                    sensor_id=1,
                    sensor_type=SensorType.LIDAR,
                    range=r.sensor_range,
                    fov=r.sensor_fov,
                    mount_x=0.0,
                    mount_y=0.0,
                    mount_yaw=0.0,
                    noise_std=s.sensor_noise,
                    velocity_noise_std=0.1 * s.sensor_noise,
                    mount_z=r.sensor_height,
                )
                self.rsu_sensor[r.id] = spec
                self.rsu_perception[r.id] = Perception((spec,))
                self.rsu_cpm[r.id] = CpmService(
                    r.id, StationType.ROAD_SIDE_UNIT, (sensor_info(spec, r.x, r.y, r.heading),)
                )
            if r.denm_cause:
                self.denm[r.id] = DenmService(r.id)

    # -- one step ---------------------------------------------------------------------------
    def step(
        self,
        t: float,
        snap: WorldSnapshot,
        ego_states: dict[str, StationState],
        connected: dict[str, bool],
    ) -> None:
        """Run every station's services at time t; send what is due.

        :param ego_states: the active egos' own states (from their plants)
        :param connected: SUMO vehicle id -> whether it is a connected vehicle
        """
        if not self.settings.enabled:
            return
        ego_xy = {e: (st.x, st.y) for e, st in ego_states.items()}
        if self.settings.cam:
            for e, st in ego_states.items():
                cam = self.cams[e].update(st)
                if cam is not None:
                    self._send(cam, self.ego_station[e], (st.x, st.y), ego_xy, exclude=e, t=t)
            if self.vectorised:
                self._fleet_cams(t, snap, connected, ego_xy)
            else:
                self._vehicle_cams(t, snap, connected, ego_xy)
        if self.settings.cpm and _on_grid(t, 0.1):
            for e, st in ego_states.items():
                cpm = self._ego_cpm(e, st, snap)
                if cpm is not None:
                    self._send(cpm, self.ego_station[e], (st.x, st.y), ego_xy, exclude=e, t=t)
                    if self.settings.self_perception:  # on board: no channel
                        self.mailboxes[e].post(
                            Delivery(
                                message=quantize(cpm),
                                sender=self.ego_station[e],
                                t_sent=t,
                                t_received=t,
                            )
                        )
            for r in self.rsus:
                if r.id in self.rsu_cpm:
                    dets = self.rsu_perception[r.id].perceive(r.x, r.y, r.heading, snap, self.rng)
                    lat, lon = self.project(r.x, r.y)
                    cpm = self.rsu_cpm[r.id].update(t, r.x, r.y, lat, lon, r.heading, dets)
                    if cpm is not None:
                        self._send(cpm, r.id, (r.x, r.y), ego_xy, exclude=None, t=t)
        for r in self.rsus:
            svc = self.denm.get(r.id)
            if svc is None:
                continue
            out = []
            if r.id not in self._denm_done and t >= r.denm_time - 1e-9:
                self._denm_done.add(r.id)
                lat, lon = self.project(r.denm_x, r.denm_y)
                out.append(
                    svc.trigger(
                        t,
                        r.denm_x,
                        r.denm_y,
                        lat,
                        lon,
                        CauseCode(r.denm_cause),
                        relevance_distance=r.relevance_distance,
                        validity_duration=r.validity_duration,
                        closed_lanes=r.closed_lanes,
                        event_extent=r.event_extent,
                    )
                )
            else:
                out.extend(svc.update(t))
            for d in out:
                self._send(d, r.id, (r.x, r.y), ego_xy, exclude=None, t=t)

    def collect(self, ego: str, t: float) -> tuple[Delivery, ...]:
        """What reached `ego` by time t since the last collection, in arrival order."""
        got = self.mailboxes[ego].collect(t)
        for d in got:
            self.stats.received[ego][_kind(d.message)] += 1
        return tuple(got)

    # -- pieces -----------------------------------------------------------------------------
    def _vehicle_cams(self, t, snap: WorldSnapshot, connected, ego_xy) -> None:
        a = snap.actors
        for i, oid in enumerate(a.ids):
            if not connected.get(oid, False) or oid in self.ego_station:
                continue
            sid = self._vehicle_station.get(oid)
            if sid is None:
                sid = VEHICLE_STATION_BASE + len(self._vehicle_station)
                self._vehicle_station[oid] = sid
                self.cams[oid] = CamService(sid, StationType.PASSENGER_CAR)
            x, y = float(a.x[i]), float(a.y[i])
            lat, lon = self.project(x, y)
            st = StationState(
                t=t,
                x=x,
                y=y,
                latitude=lat,
                longitude=lon,
                heading=float(a.heading[i]),
                speed=float(a.speed[i]),
                accel=float(a.accel[i]),
                length=float(a.length[i]),
                width=float(a.width[i]),
            )
            cam = self.cams[oid].update(st)
            if cam is not None:
                self._send(cam, sid, (x, y), ego_xy, exclude=None, t=t)

    def _fleet_slots(self, a, connected) -> tuple[np.ndarray, np.ndarray]:
        """(actor indices, fleet slots) of the connected SUMO vehicles in the snapshot, in its
        order; a vehicle seen for the first time gets the next slot (and station id)."""
        uid = getattr(a, "uid", None)
        if uid is None:  # a snapshot not made by SumoWorld: look the ids up one by one
            slots = np.array([self._slot_of_id(oid, connected) for oid in a.ids], dtype=np.int64)
        else:
            if len(uid) and uid.max() >= len(self._slot_of_uid):
                grown = np.full(max(2 * len(self._slot_of_uid), int(uid.max()) + 1), -2)
                grown[: len(self._slot_of_uid)] = self._slot_of_uid
                self._slot_of_uid = grown
            slots = self._slot_of_uid[uid] if len(uid) else np.zeros(0, dtype=np.int64)
            for j in np.flatnonzero(slots == -2):  # not seen yet (-1: seen, not a station)
                slots[j] = self._slot_of_uid[uid[j]] = self._slot_of_id(a.ids[j], connected)
        idx = np.flatnonzero(slots >= 0)
        return idx, slots[idx]

    def _slot_of_id(self, oid: str, connected) -> int:
        sid = self._vehicle_station.get(oid)
        if sid is not None:
            return sid - VEHICLE_STATION_BASE
        if not connected.get(oid, False) or oid in self.ego_station:
            return -1
        (slot,) = self.fleet.add(1)
        self._vehicle_station[oid] = VEHICLE_STATION_BASE + int(slot)
        self._vehicle_ids.append(oid)
        return int(slot)

    def _fleet_cams(self, t, snap: WorldSnapshot, connected, ego_xy) -> None:
        """`_vehicle_cams` for all connected vehicles at once (the same CAMs, draws and
        deliveries): the rules by `CamFleet.check`; the channel drawn per CAM in snapshot order,
        as `Channel.deliver` draws, the distances and outcomes as arrays; a CAM built (and
        quantised) only when an ego receives it or a publisher / tap is there to see it."""
        a = snap.actors
        idx, slots = self._fleet_slots(a, connected)
        if not len(idx):
            return
        fleet = self.fleet
        x, y, heading, speed = a.x[idx], a.y[idx], a.heading[idx], a.speed[idx]
        due, low = fleet.check(t, slots, x, y, heading, speed)
        sending = np.flatnonzero(due)
        if len(sending):
            self.stats.sent["cam"] += len(sending)
            receivers = list(ego_xy)
            arrivals = np.zeros((len(sending), 0))
            if receivers:
                arrivals = self._draw(t, x[sending], y[sending], ego_xy, receivers)
            see_all = self.tap is not None or (
                self.publish is not None and getattr(self.publish, "listened", True)
            )
            reached = np.isfinite(arrivals).any(axis=1)
            for m in np.flatnonzero(reached) if not see_all else range(len(sending)):
                j = sending[m]
                i = idx[j]
                cam = quantize_cam(*self._fleet_cam(t, a, int(i), int(slots[j]), bool(low[j])))
                xy = (float(a.x[i]), float(a.y[i]))
                if self.publish is not None:
                    self.publish("cam", cam.station_id, cam)
                if self.tap is not None:
                    self.tap(t, "cam", cam.station_id, cam, *self.project(*xy))
                if reached[m]:
                    for e, t_arr in zip(receivers, arrivals[m].tolist()):
                        if t_arr == t_arr:  # not NaN
                            self.stats.delivered += 1
                            self.mailboxes[e].post(
                                Delivery(
                                    message=cam, sender=cam.station_id, t_sent=t, t_received=t_arr
                                )
                            )
        fleet.record(t, slots, x, y, heading)

    def _draw(
        self, t: float, sx: np.ndarray, sy: np.ndarray, ego_xy: dict, receivers
    ) -> np.ndarray:
        """Arrival times [s] (NaN: lost or out of range) of CAMs sent at t from (sx, sy) at
        each receiver, shape (messages, receivers): `Channel.deliver`'s draws, message after
        message (uniforms, then latencies), so the generator advances exactly as it would."""
        ch = self.channel
        cs = ch.settings
        n = len(receivers)
        pts = np.array([ego_xy[e] for e in receivers], dtype=float)
        m = len(sx)
        rand, gamma = ch.rng.random, ch.rng.gamma
        shape, scale = ch._shape, ch._scale
        lat = None
        if n == 1:  # scalar draws: the variates of size-1 draws, in their order, without arrays
            if shape > 0.0:
                ul = np.array([(rand(), gamma(shape, scale)) for _ in range(m)]).reshape(m, 2)
                u, lat = ul[:, :1], ul[:, 1:]
            else:
                u = np.array([rand() for _ in range(m)]).reshape(m, 1)
        else:
            u = np.empty((m, n))
            lat = np.empty((m, n)) if shape > 0.0 else None
            for q in range(m):
                u[q] = rand(n)
                if lat is not None:
                    lat[q] = gamma(shape, scale, n)
        if lat is None:
            lat = np.full((m, n), cs.latency)
        d = np.hypot(pts[None, :, 0] - sx[:, None], pts[None, :, 1] - sy[:, None])
        in_range = d <= cs.range
        self.stats.attempts += int(in_range.sum())
        ok = in_range & (u >= cs.loss_probability(d))
        return np.where(ok, t + lat, np.nan)

    def _fleet_cam(self, t: float, a, i: int, slot: int, low: bool) -> tuple[Cam, list | None]:
        """The CAM `CamService` generates for actor i (fleet slot `slot`) at t, as `quantize_cam`
        takes it: the CAM, its low-frequency container's path history left empty, and that
        path history as (dx, dy, dt) tuples (None without the container)."""
        x, y = float(a.x[i]), float(a.y[i])
        heading, speed = float(a.heading[i]), float(a.speed[i])
        lat, lon = self.project(x, y)
        lf = path = None
        if low:
            lf = _NO_PATH
            path = self.fleet.path_offsets(slot, t, x, y)
        cam = Cam(
            station_id=VEHICLE_STATION_BASE + slot,
            station_type=StationType.PASSENGER_CAR,
            generation_time=t,
            x=x,
            y=y,
            latitude=lat,
            longitude=lon,
            heading=heading % (2.0 * math.pi),
            speed=abs(speed),
            drive_direction=DriveDirection.BACKWARD if speed < 0.0 else DriveDirection.FORWARD,
            length=float(a.length[i]),
            width=float(a.width[i]),
            longitudinal_acceleration=float(a.accel[i]),
            curvature=0.0,
            yaw_rate=0.0,
            low_frequency=lf,
        )
        return cam, path

    def _ego_cpm(self, ego: str, st: StationState, snap: WorldSnapshot) -> Cpm | None:
        if ego not in self.cpms:
            self.cpms[ego] = CpmService(
                self.ego_station[ego],
                StationType.PASSENGER_CAR,
                (sensor_info(self.sensor, st.x, st.y, st.heading),),
            )
        dets = self.perception[ego].perceive(st.x, st.y, st.heading, snap, self.rng, exclude={ego})
        return self.cpms[ego].update(
            st.t,
            st.x,
            st.y,
            st.latitude,
            st.longitude,
            st.heading,
            dets,
            sensors=self.perception[ego].sensor_infos(st.x, st.y, st.heading),
        )

    def _send(self, msg, sender: int, xy, ego_xy: dict, exclude, t: float) -> None:
        # what goes on the air is the encoded message: receivers get it at ETSI resolution,
        # whether their planner runs in this process or behind Zenoh (same log either way)
        msg = quantize_cam(msg) if isinstance(msg, Cam) and not LEGACY else quantize(msg)
        kind = _kind(msg)
        self.stats.sent[kind] += 1
        if self.publish is not None:
            self.publish(kind, sender, msg)
        if self.tap is not None:
            self.tap(t, kind, sender, msg, *self.project(*xy))
        receivers = [e for e in ego_xy if e != exclude]
        if not receivers:
            return
        pts = np.array([ego_xy[e] for e in receivers], dtype=float)
        arrivals = self.channel.deliver(t, xy, pts)
        in_range = np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1]) <= self.settings.range
        self.stats.attempts += int(in_range.sum())
        for e, t_arr in zip(receivers, arrivals):
            if np.isfinite(t_arr):
                self.stats.delivered += 1
                self.mailboxes[e].post(
                    Delivery(message=msg, sender=sender, t_sent=t, t_received=float(t_arr))
                )

    def summary(self) -> dict:
        """V2X figures for metrics.json."""
        s = self.stats
        return {
            "enabled": self.settings.enabled,
            "sent": dict(s.sent),
            "pairs_in_range": s.attempts,
            "delivered": s.delivered,
            "loss_measured": (1.0 - s.delivered / s.attempts) if s.attempts else None,
            "received": {e: dict(c) for e, c in s.received.items()},
        }


def _on_grid(t: float, period: float) -> bool:
    k = round(t / period)
    return abs(t - k * period) < 1e-6
