"""The recording in a process of its own: `ProcessRecorder`, a `RunObserver` whose hooks only
pack what they are shown into plain values -- numpy arrays' bytes, the planner wire's msgpack of
the V2X messages, requests and trajectories (`cosim.recording.encode.WireEncoder`: a message's
bytes are spliced into the requests that deliver it) -- and write one frame per step on a pipe.
The child (`cosim.recording.child`) decodes them and runs the in-thread `RunRecorder` on them:
the JSON and protobuf encoding, the SDK's logging, LZ4, the file and the live Foxglove server
all run on the other core, off the lockstep loop's critical path.

The child starts (a new interpreter: never a fork of a process that runs libsumo) when the
recorder is made, before the simulation: it opens run.mcap and the live server and says whether
it could, so an unwritable path or a port in use is a `RecordingError` / `LiveServerError`
before anything runs. A child that dies, or a recording that fails in it (a full disk), stops the
recording: the unfinished file is removed, the run goes on, `failure` says why (`cosim.runner`
makes it an `artefact-failed` event). `close` waits for the child to finish the file (at most
`close_timeout`), then reaps it; no path leaves a child behind.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
from collections import deque
from pathlib import Path
from time import perf_counter, thread_time

import numpy as np

from v2x.codec import encode

from ..observer import RunObserver
from ..world import actor_heights
from .encode import _without_v2x
from .errors import LiveServerError, RecordingError
from .frames import read_frame_fd, widen, write_frame

log = logging.getLogger("cosim.recording")
MP = "msgpack"
"""The codec of the V2X messages, requests and trajectories on the pipe (the planner wire's)."""

WRITE_EVERY = 10
"""Steps packed into one frame without a live server (0.5 s of a 50 ms step; with one: every
step, so that the viewer sees each step at its end): one write and one wake-up of the child per
ten steps. Measured about the same as a frame a step (the loop's wall time in the writes of a
20 s roundabout-platoon run 0.015 s either way, 0.136 against 0.148 s before the child ran as
SCHED_BATCH: `cosim.recording.child`)."""

START_TIMEOUT = 60.0
"""Longest wait for the child to open the file and the server [s]."""


class ProcessRecorder(RunObserver):
    """Records a run like `RunRecorder` (the same messages, byte for byte), in a child process.

    :param path: the MCAP file (None: live only)
    :param info: JSON-able facts of the run for the `/run` topic
    :param live: (host, port) of a live Foxglove server the child serves, or None
    :param wait: wait here until the child has opened the file and the server (False: the
        caller calls `ready` before the run, and the child starts meanwhile)
    :raises RecordingError: the child cannot write `path` (or cannot start)
    :raises LiveServerError: it cannot serve on `live`
    """

    close_timeout = 60.0
    """Longest wait for the child to finish the file in `close` [s] (then it is killed and the
    unfinished file removed)."""

    def __init__(
        self, path: Path | None, *, info: dict | None = None, live=None, wait: bool = True
    ) -> None:
        from v2x.plan import ObjectClass

        from .encode import WireEncoder

        self.path = None if path is None else Path(path)
        self.failure: str | None = None
        """Why the recording stopped mid-run (None: it did not)."""
        self.counts: dict[str, int] = {}
        """Messages logged per topic (the child's, known after `close`)."""
        self.cpu_time = 0.0
        """CPU time of this process's hooks and `close` [s] (the calling thread's; the V2X,
        request and answer hooks only append to a list and are counted in the step's pack)."""
        self.cpu_parts: dict[str, float] = {}
        self.child_cpu: float | None = None
        """The child's whole CPU time [s] (its start-up included), known after `close`."""
        self.child_parts: dict[str, float] = {}
        """The child's `RunRecorder.cpu_time` and `cpu_parts` (after `close`)."""
        self.write_wall = 0.0
        """Wall time of the step frames' pickling and writing [s]: what the loop waited for the
        pipe (a full pipe blocks) and did there; a figure for the benchmark, never a decision."""
        self.close_wall = 0.0
        """Wall time of `close` [s]: the last frame and the wait for the child to finish."""
        self.port: int | None = None
        """The live server's port (None: no live server)."""
        self.project = None
        """Net x/y -> (lat, lon), set by the runner (the V2X layer's projection)."""
        self._closed = False
        self._queue: list = []
        self._shown: dict[str, object] = {}
        self._ego_index: dict[str, int] = {}
        self._encoder = WireEncoder()
        self._sent: dict[int, tuple] = {}  # id(msg) -> (msg, its number)
        self._sent_order: deque = deque()  # (t, id(msg)) in sending order
        self._sent_count = 0
        self._batch: list = []  # the packed steps not written yet
        self._steps = 0
        self.write_every = 1 if live is not None else WRITE_EVERY
        self._class_index = {c: i for i, c in enumerate(ObjectClass)}
        self._data = self._result = None
        self._proc = None
        data_r, data_w = os.pipe()
        result_r, result_w = os.pipe()
        try:
            widen(data_w)
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "cosim.recording.child", str(data_r), str(result_w)],
                pass_fds=(data_r, result_w),
                stdin=subprocess.DEVNULL,
            )
        except OSError as exc:
            for fd in (data_r, data_w, result_r, result_w):
                os.close(fd)
            raise RecordingError(f"cannot start the recording process: {exc}") from None
        os.close(data_r)
        os.close(result_w)
        self._data, self._result = data_w, result_r
        settings = {
            "path": None if self.path is None else str(self.path),
            "info": dict(info or {}),
            "live": None if live is None else tuple(live),
        }
        try:
            write_frame(self._data, settings)
        except OSError:
            pass  # the child has gone: `ready` says so
        self._ready = False
        if wait:
            self.ready()

    def ready(self) -> None:
        """Wait until the child has opened the file and the server (at most `START_TIMEOUT`).

        :raises RecordingError: it could not write the file (or did not start)
        :raises LiveServerError: it could not serve on the address
        """
        if self._ready:
            return
        answer = read_frame_fd(self._result, START_TIMEOUT) if self._result is not None else None
        if answer is None or not answer.get("ok"):
            self.path = None  # not ours to remove: the child could not make it
            self._end(keep=False, kill=answer is None, timeout=5.0)
            if answer is None:
                raise RecordingError("the recording process did not start")
            cls = LiveServerError if answer["error"] == "LiveServerError" else RecordingError
            raise cls(answer["message"])
        self.port = answer.get("port")
        self._ready = True

    # -- the hooks: pack and queue; one frame a step -------------------------------------------
    def _live(self) -> bool:
        return self.failure is None and not self._closed

    def start(self, network, statics, egos) -> None:
        if not self._live():
            return
        c0 = thread_time()
        if not self._ready:  # nobody called `ready`: a failure now stops the recording
            try:
                self.ready()
            except RecordingError as exc:
                self.failure = f"start: {type(exc).__name__}: {exc}"
                self._account("start", c0)
                return
        try:
            self._ego_index = {e: i for i, e in enumerate(egos)}
            native = getattr(self.project, "_native", None)
            source = getattr(network, "_source", None)  # the net file it was read from
            if isinstance(source, str) and os.path.isfile(source):  # the child reads it too
                self._queue.append(("m", list(egos), native, source, tuple(statics)))
            else:
                from .scene import map_update

                item = ("b", list(egos), native, map_update(network, statics).encode())
                self._queue.append(item)
        except Exception as exc:  # noqa: BLE001 - a recording must not cost the run
            self._fail("start", exc)
        self._account("start", c0)

    def v2x(self, t: float, kind: str, station: int, msg, latitude: float, longitude: float):
        if self.failure is None and not self._closed:
            self._queue.append(("v", t, kind, station, msg))

    def request(self, ego: str, req) -> None:
        if self.failure is None and not self._closed:
            self._queue.append(("q", ego, req))

    def answer(self, ego: str, req, traj) -> None:
        if traj is not None and self.failure is None and not self._closed:
            self._queue.append(("a", ego, req.t, traj))

    def event(self, t: float, ego: str, kind: str, detail: str) -> None:
        if self.failure is None and not self._closed:
            self._queue.append(("e", t, ego, kind, detail))

    def step(self, t: float, snap, active) -> None:
        if not self._live():
            return
        c0 = thread_time()
        try:
            self._step(t, snap, active)
        except BrokenPipeError:
            self._lost()
        except Exception as exc:  # noqa: BLE001 - a recording must not cost the run
            self._fail("step", exc)
        self._account("step", c0)

    def _step(self, t: float, snap, active) -> None:
        index, shown, project = self._ego_index, self._shown, self.project
        rows = []
        for agent in active:
            ego = agent.spec.id
            st, p = agent.plant.state, agent.plant.params
            cx, cy = agent.plant.footprint_centre()
            traj = agent.trajectory
            path = None
            if traj is not None and shown.get(ego) is not traj:
                shown[ego] = traj  # held, so that a new one is never taken for it
                path = (
                    np.asarray(traj.x, dtype=np.float64).tobytes(),
                    np.asarray(traj.y, dtype=np.float64).tobytes(),
                    traj.planner_id,
                    traj.seq,
                )
            lat, lon = project(st.x, st.y)
            rows.append(
                (ego, index.get(ego, 0), cx, cy, st.psi, st.v, p.length, p.width, lat, lon)
                + (path, agent.on_fallback)
            )
        a = snap.actors
        arrays = np.concatenate(
            (a.x, a.y, a.heading, a.speed, a.length, a.width, actor_heights(a)), dtype=np.float64
        ).tobytes()
        cls = bytes(map(self._class_index.__getitem__, a.cls))
        batch = self._batch
        batch += self._packed()
        batch.append(("s", t, a.ids, cls, arrays, rows))
        self._steps += 1
        if self._steps >= self.write_every:
            self._write()

    def _write(self) -> None:
        """The steps packed since the last write, as one frame."""
        batch, self._batch, self._steps = self._batch, [], 0
        w0 = perf_counter()
        write_frame(self._data, batch)
        self.write_wall += perf_counter() - w0

    def _packed(self) -> list:
        """The queued hooks' items with their objects encoded (msgpack, the planner wire's)."""
        queue, self._queue = self._queue, []
        enc = self._encoder
        out = []
        for item in queue:
            what = item[0]
            try:
                if what == "v":
                    _, t, kind, station, msg = item
                    out.append(("v", t, kind, station, self._sent_now(t, msg), encode(msg, MP)))
                elif what == "q":
                    req = item[2]
                    refs = tuple(
                        (self._sent_ref(d.message), d.sender, d.t_sent, d.t_received)
                        for d in req.v2x
                    )
                    out.append(("q", item[1], encode(_without_v2x(req), MP), refs))
                elif what == "a":
                    out.append(("a", item[1], item[2], enc.trajectory(item[3], "msgpack")))
                else:
                    out.append(item)
            except Exception as exc:  # noqa: BLE001 - named after its hook, as RunRecorder does
                hook = {"v": "v2x", "q": "request", "a": "answer"}[what]
                raise _HookFailed(hook, exc) from None
        return out

    def _sent_now(self, t: float, msg) -> int:
        """The number of a V2X message sent at t (the child keeps its decoded message under it,
        for the requests that deliver it; kept here `keep` s, the message held)."""
        order, sent = self._sent_order, self._sent
        while order and order[0][0] < t - self.keep:
            sent.pop(order.popleft()[1], None)
        n = self._sent_count = self._sent_count + 1
        key = id(msg)
        sent[key] = (msg, n)
        order.append((t, key))
        return n

    def _sent_ref(self, msg):
        """A delivered message: its number (sent within `keep`) or its msgpack bytes."""
        entry = self._sent.get(id(msg))
        if entry is not None and entry[0] is msg:
            return entry[1]
        return encode(msg, MP)

    keep = 1.0
    """How long [s of simulation time] a sent V2X message is referred to by its number (as
    `WireEncoder.keep`: a delivery is within its latency and the next planner cycle)."""

    def finish(self, t_end: float) -> None:
        """Nothing: `close` sends what is left."""

    # -- failures ---------------------------------------------------------------------------
    def _account(self, name: str, c0: float) -> None:
        dt = thread_time() - c0
        self.cpu_time += dt
        self.cpu_parts[name] = self.cpu_parts.get(name, 0.0) + dt

    def _fail(self, hook: str, exc: Exception) -> None:
        if isinstance(exc, _HookFailed):
            hook, exc = exc.hook, exc.exc
        first = str(exc).splitlines()[0] if str(exc) else ""
        self.failure = f"{hook}: {type(exc).__name__}: {first}"
        log.warning("recording stopped: %s", self.failure)
        self._queue, self._batch = [], []
        self._end(keep=False, kill=False, timeout=5.0)

    def _lost(self) -> None:
        """The pipe is closed: the child ended (a failure it reports, or its death)."""
        answer = read_frame_fd(self._result, 5.0)
        if answer is not None and answer.get("failure"):
            self.failure = answer["failure"]
        else:
            try:
                code = self._proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                code = "none: it hangs"
            self.failure = f"child: the recording process died (exit status {code})"
        log.warning("recording stopped: %s", self.failure)
        self._queue, self._batch = [], []
        self._end(keep=False, kill=True, timeout=0.0)

    def _end(self, keep: bool, kill: bool, timeout: float) -> dict | None:
        """Tell the child to close (keeping the file or not), read its last answer (at most
        `timeout`), close the pipes and reap it: killed if `kill` or if it outstays the time.
        The file is removed unless kept and finished. The child's last answer, or None."""
        end = time.monotonic() + timeout
        answer = None
        if self._data is not None:
            if not kill:
                try:
                    write_frame(self._data, [("close", keep)])
                except OSError:
                    pass
            os.close(self._data)
            self._data = None
        if self._result is not None:
            while not kill:
                got = read_frame_fd(self._result, max(end - time.monotonic(), 0.0))
                if got is None:
                    break
                if got.get("done"):
                    answer = got
                    break
                self.failure = self.failure or got.get("failure")  # failed before the close
            os.close(self._result)
            self._result = None
        proc, self._proc = self._proc, None
        if proc is not None:
            try:
                proc.wait(timeout=0.0 if kill else max(end - time.monotonic(), 1.0))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        finished = answer is not None and not answer.get("failure")
        if not (keep and finished) and self.path is not None:
            self.path.unlink(missing_ok=True)
        return answer

    # -- the end ----------------------------------------------------------------------------
    def close(self, keep: bool = True) -> None:
        """Send what is left, let the child finish the file (keep=True and no failure) or remove
        it, and reap the child (waiting at most `close_timeout`)."""
        if self._closed:
            return
        self._closed = True
        c0, w0 = thread_time(), perf_counter()
        try:
            if self._data is not None and self.failure is None and keep:
                try:
                    self._batch += self._packed()
                    self._write()
                except BrokenPipeError:
                    self._lost()
                except Exception as exc:  # noqa: BLE001
                    self._fail("close", exc)
            if self._proc is not None:
                keep = keep and self.failure is None
                answer = self._end(keep=keep, kill=False, timeout=self.close_timeout)
                if answer is None:
                    self.failure = self.failure or (
                        f"close: the recording process did not finish the file in "
                        f"{self.close_timeout:.0f} s"
                    )
                else:
                    self.failure = self.failure or answer.get("failure")
                    self.counts = dict(answer.get("counts") or {})
                    self.child_cpu = answer.get("cpu")
                    self.child_parts = dict(answer.get("cpu_parts") or {})
                    self.child_parts["cpu_time"] = answer.get("cpu_time", 0.0)
        finally:
            self._account("close", c0)
            self.close_wall = perf_counter() - w0

    def __enter__(self) -> "ProcessRecorder":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(keep=exc_type is None)

    def __del__(self) -> None:  # a recorder dropped unclosed: no child left behind
        if getattr(self, "_proc", None) is not None:
            self._end(keep=False, kill=True, timeout=0.0)


class _HookFailed(Exception):
    def __init__(self, hook: str, exc: Exception) -> None:
        super().__init__(str(exc))
        self.hook, self.exc = hook, exc
