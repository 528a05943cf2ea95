"""Zenoh transport: session configuration, the key-expression scheme, liveliness.

Key expressions (one scheme, defined here and nowhere else), for a run id RUN:

| key | what | who puts |
|---|---|---|
| `events/RUN/v2x/cam/STATION` | CAM of a station | co-simulator |
| `events/RUN/v2x/cpm/STATION` | CPM of a station | co-simulator |
| `events/RUN/v2x/denm/STATION` | DENM of a station | co-simulator |
| `events/RUN/ego/EGO/request` | PlanRequest for an ego | co-simulator |
| `events/RUN/ego/EGO/trajectory` | Trajectory answering a request | planner |
| `events/RUN/planner/EGO` | liveliness token of the ego's planner | planner |
| `events/RUN/map/update` | HD-map update | co-simulator |

Payloads carry their codec in the Zenoh encoding (`application/msgpack`, `application/json`, or
for V2X messages in ETSI UPER `application/octet-stream;etsi-uper`) and the wire version inside
the payload (`v2x.codec`; the ItsPduHeader's protocolVersion for UPER).

Sessions: peer mode on loopback with multicast scouting off by default (hermetic: nothing leaves
the machine, nothing from other runs comes in); `connect` / `listen` endpoints reach routers and
other hosts (`tcp/HOST:PORT`).
"""

from __future__ import annotations

import json
import socket
import threading
import time
from dataclasses import dataclass
from typing import Literal

import zenoh

ROOT = "events"
"""First chunk of every key expression."""

ENCODINGS = {
    "msgpack": "application/msgpack",
    "json": "application/json",
    "etsi-uper": "application/octet-stream;etsi-uper",
}
"""Zenoh encoding announced for each codec ("etsi-uper": V2X messages only, `v2x.codec_uper`)."""


class TransportError(Exception):
    """A Zenoh session could not be opened or an endpoint is malformed."""


@dataclass(frozen=True)
class ZenohSettings:
    """How a process joins the Zenoh network."""

    mode: Literal["peer", "client"] = "peer"
    """Zenoh mode: "peer" (default; no router needed) or "client" (through a router)."""
    listen: tuple[str, ...] = ()
    """Endpoints to listen on, e.g. "tcp/127.0.0.1:7447"."""
    connect: tuple[str, ...] = ()
    """Endpoints to connect to (a router or another peer)."""
    multicast_scouting: bool = False
    """Discover peers by UDP multicast (off: only the configured endpoints are used)."""

    def __post_init__(self) -> None:
        for ep in (*self.listen, *self.connect):
            proto, _, addr = ep.partition("/")
            if (
                not proto
                or not addr
                or proto not in ("tcp", "udp", "tls", "quic", "unixsock-stream")
            ):
                raise TransportError(
                    f"malformed Zenoh endpoint '{ep}' (expected e.g. tcp/127.0.0.1:7447)"
                )


def zenoh_config(settings: ZenohSettings) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(settings.mode))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast_scouting))
    if settings.listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
    if settings.connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
    return conf


def open_session(settings: ZenohSettings) -> zenoh.Session:
    """Open a Zenoh session (close it, or use it as a context manager)."""
    try:
        return zenoh.open(zenoh_config(settings))
    except Exception as exc:  # zenoh.ZError and friends
        raise TransportError(
            f"cannot open a Zenoh session: {str(exc).splitlines()[0] if str(exc) else exc}"
        ) from None


def free_tcp_endpoint(host: str = "127.0.0.1") -> str:
    """A `tcp/HOST:PORT` endpoint on a port that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        port = s.getsockname()[1]
    return f"tcp/{host}:{port}"


def valid_run_id(run: str) -> str:
    """`run` if it is usable as one key-expression chunk, else TransportError."""
    if not run or any(c in run for c in "/*$?#"):
        raise TransportError(f"run id '{run}' cannot be a key-expression chunk (no / * $ ? #)")
    return run


@dataclass(frozen=True)
class Keys:
    """The key expressions of one run."""

    run: str

    def __post_init__(self) -> None:
        valid_run_id(self.run)

    @property
    def base(self) -> str:
        return f"{ROOT}/{self.run}"

    def v2x(self, kind: Literal["cam", "cpm", "denm"], station: int | str) -> str:
        return f"{self.base}/v2x/{kind}/{station}"

    def v2x_all(self) -> str:
        return f"{self.base}/v2x/**"

    def request(self, ego: str) -> str:
        return f"{self.base}/ego/{ego}/request"

    def trajectory(self, ego: str) -> str:
        return f"{self.base}/ego/{ego}/trajectory"

    def planner(self, ego: str) -> str:
        return f"{self.base}/planner/{ego}"

    def planners(self) -> str:
        return f"{self.base}/planner/*"

    def map_update(self) -> str:
        return f"{self.base}/map/update"


class LivelinessMonitor:
    """Which egos' planners are up, from their liveliness tokens (history included).

    A planner killed with SIGKILL is seen to go down within milliseconds (its socket closes);
    a hung one (SIGSTOP) only after the link lease expires (~10 s): that is the trajectory
    deadline's job, not this monitor's.
    """

    def __init__(self, session: zenoh.Session, keys: Keys) -> None:
        self._alive: set[str] = set()
        self._lost: list[tuple[float, str]] = []
        self._cond = threading.Condition()
        self._prefix = keys.planner("")
        self._sub = session.liveliness().declare_subscriber(
            keys.planners(), self._on_sample, history=True
        )

    def _on_sample(self, sample) -> None:
        ego = str(sample.key_expr)[len(self._prefix) :]
        with self._cond:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(ego)
            else:
                if ego in self._alive:
                    self._lost.append((time.monotonic(), ego))
                self._alive.discard(ego)
            self._cond.notify_all()

    def alive(self, ego: str) -> bool:
        with self._cond:
            return ego in self._alive

    def wait_for(self, egos, timeout: float) -> set[str]:
        """Wait until every ego in `egos` has a live planner; return the ones still missing."""
        deadline = time.monotonic() + timeout
        need = set(egos)
        with self._cond:
            while not need <= self._alive:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    break
                self._cond.wait(left)
            return need - self._alive

    def close(self) -> None:
        try:
            self._sub.undeclare()
        except Exception:
            pass
