"""The process recorder's child: `python -m cosim.recording.child DATA_FD RESULT_FD`.

It reads its settings (the file, the run's facts, the live server's address) as the first frame
of DATA_FD, opens run.mcap and the live server with the in-thread `RunRecorder`, and answers on
RESULT_FD: {"ok": True, "port": ...} or {"ok": False, "error": class name, "message": ...}. Then it
reads one frame per step of the run (`cosim.recording.process` packs them), rebuilds what the
hooks were shown -- the V2X messages, requests and trajectories decoded from the planner wire's
msgpack, the road users from their arrays -- and hands it to the recorder's own methods, so the
file holds the very messages the in-thread recorder writes. A ("close", keep) item ends it: the
recorder closes (keeps or removes the file) and the child answers {"done": True, "failure": ...,
"counts": ..., "cpu": ...}. A recording that fails on the way answers so at once and ends (the
parent's next write then finds the pipe closed).
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections import deque
from pathlib import Path

import numpy as np

from .frames import read_frame, write_frame

KEEP = 2.0
"""How long [s of simulation time] a sent V2X message is kept for the requests that name it by
its number (the parent names it so for `ProcessRecorder.keep`, 1 s)."""


class _Given:
    """The child's projection: the parent sends each ego's lat/lon (its `project`'s), so the
    rows' x, y are lat, lon already."""

    def __call__(self, lat: float, lon: float) -> tuple[float, float]:
        return lat, lon


class _Actors:
    """The road users of a step as `scene.road_users_update_bytes` reads them."""

    __slots__ = ("ids", "cls", "x", "y", "heading", "speed", "length", "width", "height")

    def __init__(self, ids, cls, arrays) -> None:
        self.ids, self.cls = ids, cls
        self.x, self.y, self.heading, self.speed, self.length, self.width, self.height = arrays


class _Path:
    """A followed trajectory as `scene.trajectory_update_bytes` reads it."""

    __slots__ = ("x", "y", "planner_id", "seq")

    def __init__(self, x, y, planner_id, seq) -> None:
        self.x, self.y, self.planner_id, self.seq = x, y, planner_id, seq


class _At:
    """A request as `RunRecorder._answer` reads it: its time."""

    __slots__ = ("t",)

    def __init__(self, t: float) -> None:
        self.t = t


def _open(settings: dict):
    from .live import LiveServer
    from .writer import RunRecorder

    live = None
    if settings.get("live") is not None:
        live = LiveServer(*settings["live"])
    path = settings.get("path")
    try:
        rec = RunRecorder(
            None if path is None else Path(path), info=settings.get("info"), live=live
        )
    except BaseException:
        if live is not None:
            live.stop()
        raise
    rec.project = _Given()
    return rec, live


def serve(data_fd: int, result_fd: int) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent's Ctrl-C is the parent's
    if hasattr(os, "SCHED_BATCH"):  # woken by a frame, it does not preempt the loop: the
        # loop's wall time in its pipe writes went from 0.14 to 0.015 s in a 20 s run
        try:
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        except OSError:
            pass
    if hasattr(signal, "SIGXFSZ"):  # a file size limit: an error of the write, not a death
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    data = os.fdopen(data_fd, "rb", buffering=1 << 20)
    settings = read_frame(data)
    if settings is None:
        return 1
    try:
        rec, live = _open(settings)
        # what the frames need, imported before the answer: while the run sets up, not in it
        import hdmap.network  # noqa: F401 - the map's net file
        import v2x.codec  # noqa: F401
        import v2x.messages  # noqa: F401

        from . import scene  # noqa: F401
        from .writer import schema

        for kind in ("cam", "cpm", "denm", "plan_request", "trajectory"):
            schema(kind)  # the JSON Schemas, made once
    except Exception as exc:  # noqa: BLE001 - told to the parent, which raises it
        first = str(exc).splitlines()[0] if str(exc) else ""
        write_frame(result_fd, {"ok": False, "error": type(exc).__name__, "message": first})
        return 0
    write_frame(result_fd, {"ok": True, "port": None if live is None else live.port})
    from v2x.codec import decode
    from v2x.messages import Delivery
    from v2x.plan import ObjectClass, PlanRequest, Trajectory

    classes = tuple(ObjectClass)
    sent: dict[int, object] = {}  # number -> a sent V2X message, decoded
    sent_order: deque = deque()
    keep, reported = True, False
    last_t = 0.0
    try:
        while True:
            batch = read_frame(data)
            if batch is None:  # the parent has gone without a close
                keep = False
                break
            done = False
            for item in batch:
                what = item[0]
                if what == "s":
                    _, t, ids, cls, arrays, rows = item
                    n = len(ids)
                    a = np.frombuffer(arrays, dtype=np.float64).reshape(7, n)
                    actors = _Actors(ids, tuple(classes[i] for i in cls), a)
                    out = []
                    for row in rows:
                        path = row[10]
                        if path is not None:
                            x = np.frombuffer(path[0], dtype=np.float64)
                            y = np.frombuffer(path[1], dtype=np.float64)
                            path = _Path(x, y, path[2], path[3])
                        out.append(row[:10] + (path,) + row[11:])
                    rec.scenes(t, actors, out)
                    last_t = t
                elif what == "v":
                    _, t, kind, station, n, wire = item
                    msg = decode(wire, "msgpack")
                    while sent_order and sent_order[0][0] < t - KEEP:
                        sent.pop(sent_order.popleft()[1], None)
                    sent[n] = msg
                    sent_order.append((t, n))
                    rec.v2x(t, kind, station, msg, 0.0, 0.0)
                elif what == "q":
                    _, ego, wire, refs = item
                    req = decode(wire, "msgpack", expect=PlanRequest)
                    if refs:  # the very messages the V2X topics got: their JSON spliced in
                        req.__dict__["v2x"] = tuple(
                            Delivery(
                                sent[m] if m.__class__ is int else decode(m, "msgpack"), s, ts, tr
                            )
                            for m, s, ts, tr in refs
                        )
                    rec.request(ego, req)
                elif what == "a":
                    _, ego, t, wire = item
                    rec.answer(ego, _At(t), decode(wire, "msgpack", expect=Trajectory))
                elif what == "e":
                    rec.event(*item[1:])
                elif what == "m":  # the map from the net file the run read
                    _, egos, native, source, statics = item
                    try:
                        from hdmap.network import RoadNetwork

                        from .scene import map_update

                        net = RoadNetwork.from_file(source)
                        map_bytes = map_update(net, statics).encode()
                    except Exception as exc:  # noqa: BLE001 - stops the recording, as a hook
                        rec._fail("start", exc)
                    else:
                        rec.begin(egos, native, map_bytes)
                elif what == "b":
                    rec.begin(*item[1:])
                elif what == "close":
                    keep, done = item[1], True
            if rec.failure is not None and not reported:
                write_frame(result_fd, {"failure": rec.failure, "t": last_t})
                reported = True
                keep = False
                break
            if done:
                break
    finally:
        rec.close(keep=keep)
        if live is not None:
            live.stop()
        try:
            write_frame(
                result_fd,
                {
                    "done": True,
                    "failure": rec.failure,
                    "counts": rec.counts,
                    "cpu": time.process_time(),
                    "cpu_time": rec.cpu_time,
                    "cpu_parts": rec.cpu_parts,
                },
            )
        except OSError:
            pass
    return 0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    return serve(int(argv[0]), int(argv[1]))


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # the file is finished and told: no interpreter teardown to wait for
