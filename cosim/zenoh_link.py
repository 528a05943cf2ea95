"""The co-simulator's side of a planner that runs in another process, over Zenoh.

`request` publishes the PlanRequest and waits for the Trajectory of the same sequence number,
up to a wall-clock deadline. Stale answers (an older sequence number) and payloads that do not
decode are dropped and counted. No answer in time, or a planner whose liveliness token is gone
(before the request or while it is awaited), gives None: the loop falls back (last valid
trajectory, then a stop).

In lockstep the deadline is a hang guard (`LOCKSTEP_DEADLINE`, 30 s), not a cycle budget: a
planner that lives answers, however loaded the machine, so a run with planner processes gives
the log of the same run in process. A planner that dies is seen within `LIVELINESS_POLL`.
"""

from __future__ import annotations

import logging
import queue
import time
from dataclasses import dataclass

import zenoh

from v2x import codec_uper
from v2x.codec import CodecError, WireVersionError, decode, encode
from v2x.plan import PlanRequest, Trajectory
from v2x.transport import ENCODINGS, Keys, LivelinessMonitor
from v2x.v2x_codec import check_codec, encode_message

from .links import LOCKSTEP_DEADLINE, PlannerLink

log = logging.getLogger("cosim.zenoh_link")

LIVELINESS_POLL = 0.05
"""While waiting, how often the planner's liveliness is checked [s, wall clock]."""


@dataclass
class LinkStats:
    requests: int = 0
    answered: int = 0
    deadline_misses: int = 0
    planner_down: int = 0
    dropped_malformed: int = 0
    rejected_version: int = 0
    stale_answers: int = 0


class ZenohPlannerLink(PlannerLink):
    """One ego's planner over Zenoh.

    :param session: the co-simulator's Zenoh session
    :param keys: the run's keys
    :param ego_id: the ego
    :param monitor: liveliness of the planners
    :param deadline: how long to wait for each trajectory [s, wall clock]
    :param codec: "msgpack" or "json"
    """

    def __init__(
        self,
        session,
        keys: Keys,
        ego_id: str,
        monitor: LivelinessMonitor,
        deadline: float = LOCKSTEP_DEADLINE,
        codec: str = "msgpack",
    ) -> None:
        self.keys, self.ego_id, self.monitor = keys, ego_id, monitor
        self.deadline, self.codec = deadline, codec
        self.stats = LinkStats()
        self.failure_kind = ""
        """Event kind of the last None answer (`cosim.fallback`: missed-answer, planner-down)."""
        self._answers: queue.SimpleQueue = queue.SimpleQueue()  # C: cheaper put and wake-up
        self._submitted: tuple[int, float] = (-1, 0.0)
        # a request is never dropped on a full transmit queue (Zenoh's default for a put): in
        # lockstep a dropped request or answer is a missed answer, a fallback, another log
        self._pub = session.declare_publisher(
            keys.request(ego_id), congestion_control=zenoh.CongestionControl.BLOCK
        )
        self._sub = session.declare_subscriber(
            keys.trajectory(ego_id), lambda s: self._answers.put(s.payload.to_bytes())
        )

    def submit(self, req: PlanRequest) -> None:
        self.stats.requests += 1
        self._submitted = (req.seq, time.monotonic())
        if not self.monitor.alive(self.ego_id):
            return
        self._pub.put(encode(req, self.codec), encoding=ENCODINGS[self.codec])

    def result(self, req: PlanRequest) -> Trajectory | None:
        if not self.monitor.alive(self.ego_id):
            self.stats.planner_down += 1
            self.failure_kind = "planner-down"
            self.last_error = "planner down (liveliness token lost)"
            return None
        seq, sent = self._submitted
        if seq != req.seq:
            raise RuntimeError(f"result({req.seq}) without submit (last submitted {seq})")
        end = sent + self.deadline
        while True:
            left = end - time.monotonic()
            if left <= 0.0:
                self.stats.deadline_misses += 1
                self.failure_kind = "missed-answer"
                self.last_error = f"deadline of {self.deadline:g} s missed"
                return None
            try:
                payload = self._answers.get(timeout=min(left, LIVELINESS_POLL))
            except queue.Empty:
                if not self.monitor.alive(self.ego_id):
                    self.stats.planner_down += 1
                    self.failure_kind = "planner-down"
                    self.last_error = "planner down while its answer was awaited"
                    return None
                continue
            try:
                traj = decode(payload, self.codec, expect=Trajectory)
            except WireVersionError as exc:
                self.stats.rejected_version += 1
                log.warning("rejected a Trajectory of wire version %s", exc.version)
                continue
            except CodecError as exc:
                self.stats.dropped_malformed += 1
                log.warning("dropped a malformed Trajectory for %s: %s", self.ego_id, exc)
                continue
            if traj.seq < req.seq:
                self.stats.stale_answers += 1
                continue
            if traj.seq == req.seq:
                self.stats.answered += 1
                return traj

    def close(self) -> None:
        for ent in (self._sub, self._pub):
            try:
                ent.undeclare()
            except Exception:
                pass


class V2xPublisher:
    """Puts every V2X message the run generates on `events/RUN/v2x/{cam,cpm,denm}/STATION`, in
    a V2X codec (`v2x.v2x_codec`: "etsi-uper", "msgpack" or "json") announced in the sample's
    encoding. A message the codec cannot carry is counted (`encode_errors`) and not sent: a
    run never stops on it.

    Only what someone hears is encoded and put: Zenoh's matching status tells whether any
    subscriber matches a key (`listened`: any of the run's V2X keys, kept by a matching listener
    on `events/RUN/v2x/**`; then each message's own key), so a run nobody monitors spends
    nothing on its messages (`unheard` counts them). What the egos receive does not depend on
    it: their messages go through the V2X layer, not through this publisher."""

    def __init__(self, session, keys: Keys, codec: str = "msgpack") -> None:
        self.session, self.keys, self.codec = session, keys, check_codec(codec)
        self._encoding = ENCODINGS[codec]
        if codec == "etsi-uper":
            codec_uper.spec()  # compiled before the run, not in its first step
        self._pubs: dict[str, object] = {}
        self.published = 0
        self.unheard = 0
        """Messages not encoded: no subscriber matched their key."""
        self.encode_errors = 0
        self._probe = session.declare_publisher(keys.v2x_all())
        self.listened = bool(self._probe.matching_status.matching)
        """Whether any subscriber matches one of the run's V2X keys (kept up to date)."""
        self._listener = self._probe.declare_matching_listener(self._on_matching)
        self.lane_count = None
        """edge id -> number of lanes, for the DENMs' closed lanes in etsi-uper (None: not sent)."""

    def _on_matching(self, status) -> None:
        self.listened = bool(status.matching)

    def __call__(self, kind: str, station: int, message) -> None:
        if not self.listened:
            self.unheard += 1
            return
        key = self.keys.v2x(kind, station)
        pub = self._pubs.get(key)
        if pub is None:
            pub = self._pubs[key] = self.session.declare_publisher(key)
        if not pub.matching_status.matching:
            self.unheard += 1
            return
        try:
            payload = encode_message(message, self.codec, lane_count=self.lane_count)
        except CodecError as exc:
            self.encode_errors += 1
            log.warning("a %s of station %s not published: %s", kind.upper(), station, exc)
            return
        pub.put(payload, encoding=self._encoding)
        self.published += 1

    def close(self) -> None:
        for handle in (self._listener, self._probe, *self._pubs.values()):
            try:
                handle.undeclare()
            except Exception:
                pass
