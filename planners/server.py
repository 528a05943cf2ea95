"""Serve any `Planner` over Zenoh for one ego.

The server declares the ego's liveliness token, subscribes to its PlanRequests and answers each
with a Trajectory on the ego's trajectory key. Zenoh callbacks run on Zenoh's receive threads,
so the callback only queues the payload; planning happens on the serving thread, newest request
first (a request that waited while a newer one arrived is answered no more: the co-simulator has
moved on). A malformed, truncated or oversized payload is dropped and counted; a payload of an
unknown wire version is rejected with a log line naming the version; a planner exception is
answered with a FAILED trajectory so the co-simulator falls back at once instead of at its deadline.

Every answer's `solve_time` is the planner time (`cosim.links`): the wall time from decoding the
request to the trajectory returned by `plan()`, measured here, whatever the planner put there.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from dataclasses import dataclass, replace

import zenoh

from v2x.codec import CodecError, WireVersionError, decode, encode
from v2x.plan import PlanRequest, Trajectory, TrajectoryStatus
from v2x.transport import ENCODINGS, Keys
from v2x.v2x_subscriber import V2xSubscriber

from .base import Planner, cycle_mark, cycle_of

log = logging.getLogger("planners.server")


@dataclass
class ServerStats:
    requests: int = 0
    answered: int = 0
    dropped_malformed: int = 0
    rejected_version: int = 0
    skipped_stale: int = 0
    planner_errors: int = 0
    v2x_received: int = 0
    """V2X messages decoded from the run's V2X keys (with `v2x_codec`)."""


def answered(traj: Trajectory, req: PlanRequest, solve_time: float, cycle) -> Trajectory:
    """`traj` as the answer to `req`: its seq and ego_id, the planner time and the cycle's
    counters. A `Trajectory` is copied without its ``__post_init__`` (its arrays are checked and
    read-only already: a copy of each would cost more than the rest of the answer); anything else
    goes through `dataclasses.replace`."""
    changes = dict(seq=req.seq, ego_id=req.ego_id, solve_time=solve_time, cycle=cycle)
    if traj.__class__ is not Trajectory:
        return replace(traj, **changes)
    out = object.__new__(Trajectory)
    out.__dict__.update(traj.__dict__)
    out.__dict__.update(changes)
    return out


def failed_trajectory(req: PlanRequest, planner_id: str) -> Trajectory:
    """A FAILED answer: two samples at the ego, so it is well-formed but never followed."""
    e = req.ego
    return Trajectory(
        t=[req.t, req.t + 0.1],
        x=[e.x, e.x],
        y=[e.y, e.y],
        heading=[e.heading, e.heading],
        speed=[e.speed, e.speed],
        accel=[0.0, 0.0],
        curvature=[0.0, 0.0],
        planner_id=planner_id,
        status=TrajectoryStatus.FAILED,
        ego_id=req.ego_id,
        seq=req.seq,
    )


class PlannerServer:
    """Answers the PlanRequests of one ego with `planner` (use as a context manager).

    :param session: an open Zenoh session
    :param keys: the run's key expressions
    :param ego_id: the ego this planner drives
    :param planner: the planner
    :param codec: "msgpack" or "json" (answers use the codec of each request)
    :param v2x_codec: also listen to the run's V2X keys, expecting this codec ("etsi-uper",
        "msgpack", "json"; a sample announcing another is read in that one); undecodable V2X
        payloads count in ``stats.dropped_malformed`` (None: do not listen)
    """

    def __init__(
        self,
        session,
        keys: Keys,
        ego_id: str,
        planner: Planner,
        codec: str = "msgpack",
        v2x_codec: str | None = None,
    ) -> None:
        self.session, self.keys, self.ego_id, self.planner = session, keys, ego_id, planner
        self.codec = codec
        self.stats = ServerStats()
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()  # C: cheaper put and wake-up
        self._stop = threading.Event()
        # an answer is never dropped on a full transmit queue (`cosim.zenoh_link`)
        self._pub = session.declare_publisher(
            keys.trajectory(ego_id), congestion_control=zenoh.CongestionControl.BLOCK
        )
        self._sub = session.declare_subscriber(keys.request(ego_id), self._on_request)
        # the V2X subscriber (which compiles the ASN.1 first) before the token: once the
        # co-simulator sees the planner up, it hears the V2X keys too
        self.v2x = (
            None if v2x_codec is None else V2xSubscriber(session, keys, v2x_codec, stats=self.stats)
        )
        """The V2X subscriber (None without `v2x_codec`)."""
        self._token = session.liveliness().declare_token(keys.planner(ego_id))

    def _on_request(self, sample) -> None:
        enc = str(sample.encoding)
        codec = "json" if "json" in enc else "msgpack"
        self._inbox.put((sample.payload.to_bytes(), codec))

    def stop(self) -> None:
        self._stop.set()

    def serve(self, parent_pid: int | None = None, poll: float = 0.2) -> None:
        """Serve until `stop()` is called, or until process `parent_pid` is gone."""
        while not self._stop.is_set():
            try:
                items = [self._inbox.get(timeout=poll)]
            except queue.Empty:
                if parent_pid is not None and not _pid_alive(parent_pid):
                    log.info("parent %d is gone; stopping", parent_pid)
                    return
                continue
            while True:  # everything that queued up meanwhile
                try:
                    items.append(self._inbox.get_nowait())
                except queue.Empty:
                    break
            requests = []
            for i in items:
                t0 = time.perf_counter()
                got = self._decode(*i)
                if got is not None:
                    requests.append((*got, t0))
            if requests:
                newest = max(requests, key=lambda r: r[0].seq)
                self.stats.skipped_stale += len(requests) - 1
                self.answer(*newest)

    def handle(self, payload: bytes, codec: str) -> Trajectory | None:
        """Decode one request payload, plan, publish the answer."""
        t0 = time.perf_counter()
        got = self._decode(payload, codec)
        return None if got is None else self.answer(*got, received=t0)

    def _decode(self, payload: bytes, codec: str) -> tuple[PlanRequest, str] | None:
        self.stats.requests += 1
        try:
            return decode(payload, codec, expect=PlanRequest), codec
        except (
            WireVersionError
        ) as exc:  # logged before counted: a watcher of the count sees the log
            log.warning("rejected a PlanRequest of wire version %s", exc.version)
            self.stats.rejected_version += 1
        except CodecError as exc:
            log.warning("dropped a malformed PlanRequest: %s", exc)
            self.stats.dropped_malformed += 1
        return None

    def answer(self, req: PlanRequest, codec: str, received: float | None = None) -> Trajectory:
        """Plan for `req` and publish the trajectory; `received`: `time.perf_counter()` when
        its payload was taken up (its decoding), the start of the planner time (default: now)."""
        t0 = time.perf_counter() if received is None else received
        mark = cycle_mark(self.planner)
        try:
            traj = self.planner.plan(req)
            cycle = cycle_of(self.planner, mark)
        except Exception as exc:
            self.stats.planner_errors += 1
            log.error("planner %s failed on request %d: %s", self.planner.name, req.seq, exc)
            traj, cycle = failed_trajectory(req, self.planner.name), None
        traj = answered(traj, req, time.perf_counter() - t0, cycle)
        payload = encode(traj, codec)
        self.stats.answered += 1  # counted before it leaves: the answer can beat the counter
        self._pub.put(payload, encoding=ENCODINGS[codec])
        return traj

    def close(self) -> None:
        if self.v2x is not None:
            self.stats.v2x_received = sum(self.v2x.received.values())
            self.v2x.close()
        for ent in (self._token, self._sub, self._pub):
            try:
                ent.undeclare()
            except Exception:
                pass

    def __enter__(self) -> "PlannerServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
