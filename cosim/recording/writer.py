"""The run's recording: a `RunObserver` that logs what the loop shows it to Foxglove channels,
which an MCAP file (`run.mcap`) and, when asked, a live WebSocket server (`cosim.recording.live`)
receive.

Every message carries its simulation time as log time (nanoseconds from t = 0), so the file's
content is a function of the run; the header names the SDK. The recorder changes nothing in the
run: a hook that fails stops the recording (`failure` says why; `close` then removes the
unfinished file) and the run goes on -- `cosim.runner` turns the failure into an
`artefact-failed` event.
"""

from __future__ import annotations

import json
import logging
import math
from functools import wraps
from pathlib import Path
from time import thread_time

from ..observer import RunObserver
from . import topics
from .errors import RecordingError

log = logging.getLogger("cosim.recording")

EVENT_LEVELS = {
    "collision-sumo": "ERROR",
    "collision-overlap": "ERROR",
    "invalid-trajectory": "WARNING",
    "infeasible-solve": "WARNING",
    "missed-answer": "WARNING",
    "planner-down": "WARNING",
    "no-trajectory": "WARNING",
    "fallback-last-valid": "WARNING",
    "fallback-stop": "WARNING",
    "artefact-failed": "ERROR",
}
"""Log level of an event kind (others: INFO)."""


def _guarded(hook):
    """A hook that never raises into the loop: its first failure stops the recording."""

    name = hook.__name__

    @wraps(hook)
    def run(self, *args):
        if self.failure is not None or self._closed:
            return None
        c0 = thread_time()
        try:
            return hook(self, *args)
        except Exception as exc:  # noqa: BLE001 - a recording must not cost the run
            self._fail(name, exc)
            return None
        finally:
            dt = thread_time() - c0
            self.cpu_time += dt
            parts = self.cpu_parts
            parts[name] = parts.get(name, 0.0) + dt

    return run


def schema_name(kind: str) -> str:
    """The recording's name of the JSON Schema of a wire type ("cam", "plan_request", ...)."""
    return f"events.{kind}"


_SCHEMAS: dict = {}


def schema(kind: str):
    """The SDK Schema of a wire type: the codec's JSON Schema (docs/schemas/KIND.schema.json)."""
    if kind not in _SCHEMAS:
        from foxglove import Schema

        from v2x.codec import json_schema

        data = json.dumps(json_schema(kind), sort_keys=True).encode()
        _SCHEMAS[kind] = Schema(name=schema_name(kind), encoding="jsonschema", data=data)
    return _SCHEMAS[kind]


class RunRecorder(RunObserver):
    """Records a run to `path` (an MCAP file) and to `server` (a live Foxglove server) if given.

    :param path: the MCAP file (None: live only)
    :param info: JSON-able facts of the run for the `/run` topic (scenario, seed, ...)
    :param live: a `cosim.recording.live.LiveServer` serving the same channels, or None
    """

    def __init__(
        self,
        path: Path | None,
        *,
        info: dict | None = None,
        live=None,
    ) -> None:
        try:
            import foxglove
            from foxglove.mcap import MCAPCompression, MCAPWriteOptions
        except ImportError as exc:  # pragma: no cover - a dependency of the package
            raise RecordingError(f"recording needs the foxglove-sdk package: {exc}") from None
        self.path = None if path is None else Path(path)
        self.failure: str | None = None
        """Why the recording stopped mid-run (None: it did not)."""
        self.counts: dict[str, int] = {}
        """Messages logged per topic."""
        self.cpu_time = 0.0
        """CPU time spent in the hooks and in `close` [s] (the calling thread's: the MCAP writer
        compresses and writes in it; `benchmarks/bench_recording.py` reports it). The V2X
        messages, requests and answers are encoded and logged in a flush of `step` (or in
        `close`) and counted there; their own hooks only extend a list (not clocked: a clock
        read costs more than that). Not in it: the loop's calls of those hooks and of
        `ObservedLink` (`benchmarks/bench_recording.py` finds no cost outside `cpu_time` but the
        garbage collector's, within the spread between runs)."""
        self.cpu_parts: dict[str, float] = {}
        """`cpu_time` by hook ("start", "step", "event", "close") and, within those, "flush":
        the flushes' encoding of the queued V2X messages, requests and answers and the SDK's
        logging of everything queued (its chunk compression included) [s]."""
        self._closed = False
        self._pending: list = []  # flat, 5 slots an item: None, channel, bytes, ns, None to
        # log; handler, 4 args to encode (no tuple per item: see `flush_every`)
        self._flushing = False
        self._steps = 0  # steps since the last flush
        self._channels: dict[str, object] = {}
        self._info = dict(info or {})
        self._ego_index: dict[str, int] = {}
        self._shown: dict[str, object] = {}
        self._map = None
        from . import scene
        from .encode import WireEncoder

        self._scene = scene  # looked up per call (a test replaces one of its encoders)
        self._routes: dict = {}  # (hook, key) -> (channel, topic): no topic string per call
        self._encoder = WireEncoder()
        self.context = foxglove.Context() if live is None else live.context
        self._writer = None
        if self.path is not None:
            try:
                # LZ4: a third of zstd's CPU for this data; compressed in the logging thread
                self._writer = foxglove.open_mcap(
                    self.path,
                    context=self.context,
                    writer_options=MCAPWriteOptions(
                        compression=MCAPCompression.Lz4, compression_threads=0
                    ),
                )
            except Exception as exc:  # the SDK raises its own FoxgloveError
                raise RecordingError(f"cannot write the recording {self.path}: {exc}") from None
        self.live = live
        if live is not None:
            live.on_map_subscribe = self._resend_map

    def ready(self) -> None:
        """Nothing to wait for: the file and the server are open (`ProcessRecorder.ready`)."""

    # -- channels ---------------------------------------------------------------------------
    def _channel(self, topic: str, make):
        ch = self._channels.get(topic)
        if ch is None:
            ch = self._channels[topic] = make(topic)
        return ch

    def _typed(self, topic: str, cls_name: str):
        ch = self._channels.get(topic)
        if ch is None:
            from foxglove import channels

            ch = self._channels[topic] = getattr(channels, cls_name)(topic, context=self.context)
        return ch

    def _json(self, topic: str, kind: str | None):
        ch = self._channels.get(topic)
        if ch is not None:
            return ch
        from foxglove import Channel

        def make(t):  # its base channel logs bytes with the least in between
            if kind is None:
                return Channel(t, message_encoding="json", context=self.context).base
            s = schema(kind)
            return Channel(t, message_encoding="json", schema=s, context=self.context).base

        return self._channel(topic, make)

    def _encoded(self, topic: str, message: str = "SceneUpdate"):
        """A channel of a Foxglove message type (`foxglove.messages.MESSAGE`, its schema from the
        SDK) logged as protobuf bytes encoded by `scene` (`*_bytes`)."""
        ch = self._channels.get(topic)
        if ch is None:
            from foxglove import Channel, messages

            ch = self._channels[topic] = Channel(
                topic,
                message_encoding="protobuf",
                schema=getattr(messages, message).get_schema(),
                context=self.context,
            ).base
        return ch

    def _log(self, ch, topic: str, msg, t: float) -> None:
        """Log `msg` on `ch` at t when the step is flushed (`_flush`), or now while flushing."""
        ns = int(round(t * 1e9))  # scene.nanoseconds
        if self._flushing:
            ch.log(msg, log_time=ns)
        else:
            self._pending.extend((None, ch, msg, ns, None))
        counts = self.counts
        counts[topic] = counts.get(topic, 0) + 1

    def _flush(self) -> None:
        """Encode what `v2x`, `request` and `answer` queued and log everything queued, in the
        order it came (the log times of the messages are their own): the SDK's logging then
        runs back to back, in this thread. This happens every `flush_every` steps (and in
        `close`), with a live server at every step (the live view gets a step's messages at
        its end). The first failure of a queued hook's work stops the recording, named after
        that hook."""
        pending, self._pending = self._pending, []
        self._flushing = True
        c0 = thread_time()
        try:
            for i in range(0, len(pending), 5):
                handler = pending[i]
                if handler is None:  # a message to log
                    pending[i + 1].log(pending[i + 2], log_time=pending[i + 3])
                    continue
                try:  # a hook's work: handler(4 args)
                    handler(pending[i + 1], pending[i + 2], pending[i + 3], pending[i + 4])
                except Exception as exc:  # noqa: BLE001 - a recording must not cost the run
                    self._fail(handler.__name__.lstrip("_"), exc)
                    return
        finally:
            self._flushing = False
            parts = self.cpu_parts
            parts["flush"] = parts.get("flush", 0.0) + thread_time() - c0

    def _fail(self, hook: str, exc: Exception) -> None:
        first = str(exc).splitlines()[0] if str(exc) else ""
        self.failure = f"{hook}: {type(exc).__name__}: {first}"
        log.warning("recording stopped: %s", self.failure)

    # -- the hooks --------------------------------------------------------------------------
    @_guarded
    def start(self, network, statics, egos) -> None:
        from .scene import map_update

        native = getattr(self.project, "_native", None)
        self._begin(list(egos), native, map_update(network, statics).encode())

    def _begin(self, egos: list, native, map_bytes: bytes) -> None:
        """`start` with the map encoded (`scene.map_update(...).encode()`: the process recorder's
        child gets it so, `cosim.recording.child`)."""
        self._ego_index = {e: i for i, e in enumerate(egos)}
        info = dict(self._info)
        info.setdefault("egos", list(egos))
        info["projection"] = (
            "the net's own (sumolib)" if native else "equirectangular around the [v2x] origin"
        )
        ch = self._json(topics.RUN_INFO, None)
        self._log(ch, topics.RUN_INFO, json.dumps(info, sort_keys=True, default=str).encode(), 0.0)
        self._map = map_bytes  # on a channel of the SDK's SceneUpdate schema: what its typed
        # channel writes, byte for byte
        self._log(self._encoded(topics.MAP), topics.MAP, self._map, 0.0)

    begin = _guarded(_begin)

    def _resend_map(self) -> None:
        """A live viewer subscribed to the map after it went out: send it once more (the MCAP
        file then holds it once more too, at the current time)."""
        if self._map is not None and not self._closed and self.failure is None:
            self._encoded(topics.MAP).log(self._map, log_time=self._last_ns)

    _last_ns = 0
    flush_every = 10
    """Steps between two flushes without a live server (0.5 s of a 50 ms step). Flushing at
    every step measured 1.4 points of the run dearer (own CPU 10.7 % against 9.4 % of the
    rest, 20 s roundabout-platoon runs alternated in one process), though the garbage
    collector then runs as in a plain run: what the queue holds (the requests and trajectories
    with their objects) outlives young collections and, freed later, no longer takes back its
    count, so that a 30 s recorded run collects 32-38 times young and 3-4 middle (plain:
    6-9 and 0-1; flushing at every step: 6-9 and 1) and fully (about 0.1 s) about every third
    run. `benchmarks/bench_recording.py` prints the collections and their time (0.2-2 % of a
    run). The queue is a flat list: no tuple per item."""

    def _route(self, hook: str, key, topic_of, make) -> tuple:
        """(channel, topic) of a per-ego or per-station topic, made once."""
        route = self._routes.get((hook, key))
        if route is None:
            topic = topic_of(*key) if isinstance(key, tuple) else topic_of(key)
            route = self._routes[(hook, key)] = (make(topic), topic)
        return route

    @_guarded
    def step(self, t: float, snap, active) -> None:
        """Take the step's numbers (the egos' states are replaced, not changed, from step to
        step; the snapshot is the step's own) and queue their scenes for the next flush
        (`_scenes`): the encoders then run back to back, as for the V2X messages."""
        index, shown = self._ego_index, self._shown
        rows = []
        for agent in active:
            ego = agent.spec.id
            st, p = agent.plant.state, agent.plant.params
            cx, cy = agent.plant.footprint_centre()
            traj = agent.trajectory
            if traj is not None and shown.get(ego) is not traj:
                shown[ego] = traj  # held, so that a new one is never taken for it
            else:
                traj = None  # drawn already
            rows.append(
                (ego, index.get(ego, 0), cx, cy, st.psi, st.v, p.length, p.width)
                + (st.x, st.y, traj, agent.on_fallback)
            )
        self._queue_scenes(t, snap.actors, rows)

    def _queue_scenes(self, t: float, actors, rows: list) -> None:
        """Queue a step's scenes (rows as `step` makes them) and flush when it is time."""
        self._last_ns = self._scene.nanoseconds(t)
        self._pending.extend((self._scenes, t, actors, rows, None))
        self._steps += 1
        if self.live is not None or self._steps >= self.flush_every:
            self._steps = 0
            self._flush()

    scenes = _guarded(_queue_scenes)
    """`step` with the rows made (the process recorder's child: `cosim.recording.child`)."""

    def _scenes(self, t: float, actors, rows: list, _unused=None) -> None:
        """A step's road users, location fixes, new planned paths and egos, logged."""
        scene = self._scene
        ru = scene.road_users_update_bytes(t, actors, self._ego_index)
        self._log(self._encoded(topics.ROAD_USERS), topics.ROAD_USERS, ru, t)
        for ego, _, _, _, psi, _, _, _, x, y, traj, fallback in rows:
            self._location(t, ego, x, y, psi)
            if traj is not None:
                ch, topic = self._route("path", ego, topics.ego_planned_path, self._encoded)
                self._log(ch, topic, scene.trajectory_update_bytes(t, ego, traj, fallback), t)
        egos = scene.egos_update_bytes(t, [r[:8] for r in rows])
        self._log(self._encoded(topics.EGOS), topics.EGOS, egos, t)

    def _location(self, t: float, ego: str, x: float, y: float, psi: float) -> None:
        lat, lon = self._project(x, y)
        # LocationFix.heading: degrees clockwise from north (the net's psi is counter-clockwise
        # from east)
        heading = (90.0 - math.degrees(psi)) % 360.0
        fix = self._scene.location_fix_bytes(t, lat, lon, heading)  # covariance: Unknown
        ch, topic = self._route("loc", ego, topics.ego_location, self._location_channel)
        self._log(ch, topic, fix, t)

    def _location_channel(self, topic: str):
        return self._encoded(topic, "LocationFix")

    project = None
    """Net x/y -> (lat, lon), set by the runner (the V2X layer's projection)."""

    def _project(self, x: float, y: float) -> tuple[float, float]:
        return self.project(x, y)

    # V2X messages, requests and answers are queued as they come (a list extended: no clock,
    # no encoding) and encoded in the next flush (`_flush`, in `step` or `close`), in the order
    # they came, inside that hook's measured CPU time: the encoders run back to back (encoding
    # each at its hook measured 1.3 points of the run dearer: 10.7 % against 9.4 %).
    def v2x(self, t: float, kind: str, station: int, msg, latitude: float, longitude: float):
        if self.failure is None and not self._closed:
            self._pending.extend((self._v2x, t, kind, station, msg))

    def request(self, ego: str, req) -> None:
        if self.failure is None and not self._closed:
            self._pending.extend((self._request, ego, req, None, None))

    def answer(self, ego: str, req, traj) -> None:
        if traj is not None and self.failure is None and not self._closed:
            self._pending.extend((self._answer, ego, req, traj, None))

    def _v2x(self, t: float, kind: str, station: int, msg) -> None:
        ch, topic = self._route("v2x", (kind, station), topics.v2x, lambda x: self._json(x, kind))
        self._log(ch, topic, self._encoder.message(t, msg), t)

    def _request(self, ego: str, req, _unused=None, _unused_too=None) -> None:
        ch, topic = self._route("request", ego, topics.plan_request, self._request_channel)
        self._log(ch, topic, self._encoder.request(req, "json"), req.t)
        ch, topic = self._route("reference", ego, topics.ego_reference, self._encoded)
        self._log(ch, topic, self._scene.reference_update_bytes(req.t, ego, req.reference), req.t)

    def _request_channel(self, topic: str):
        return self._json(topic, "plan_request")

    def _trajectory_channel(self, topic: str):
        return self._json(topic, "trajectory")

    def _answer(self, ego: str, req, traj, _unused=None) -> None:
        ch, topic = self._route("trajectory", ego, topics.trajectory, self._trajectory_channel)
        self._log(ch, topic, self._encoder.trajectory(traj, "json"), req.t)

    @_guarded
    def event(self, t: float, ego: str, kind: str, detail: str) -> None:
        from foxglove.messages import Log, LogLevel

        from .scene import stamp

        level = getattr(LogLevel, EVENT_LEVELS.get(kind, "INFO").capitalize())
        text = f"{kind}: {detail}" if detail else kind
        msg = Log(timestamp=stamp(t), level=level, message=text, name=ego or "run")
        self._log(self._typed(topics.EVENTS, "LogChannel"), topics.EVENTS, msg, t)

    # -- the end ----------------------------------------------------------------------------
    def close(self, keep: bool = True) -> None:
        """Finish the file (keep=True and no failure) or remove it; stop nothing live (the live
        server is the caller's)."""
        if self._closed:
            return
        self._closed = True
        c0 = thread_time()
        try:
            self._close(keep)
        finally:
            dt = thread_time() - c0
            self.cpu_time += dt
            self.cpu_parts["close"] = self.cpu_parts.get("close", 0.0) + dt

    def _close(self, keep: bool) -> None:
        if self.failure is None:
            self._flush()
        for ch in self._channels.values():
            try:
                ch.close()
            except Exception:  # noqa: BLE001 - closing a channel of a stopped recording
                pass
        if self._writer is not None:
            try:
                self._writer.close()
            except Exception as exc:  # noqa: BLE001
                if self.failure is None:
                    self.failure = f"close: {type(exc).__name__}: {exc}"
            if (not keep or self.failure is not None) and self.path is not None:
                self.path.unlink(missing_ok=True)

    def __enter__(self) -> "RunRecorder":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(keep=exc_type is None)
