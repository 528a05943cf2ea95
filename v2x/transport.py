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
other hosts (`tcp/HOST:PORT`, `tls/HOST:PORT`). A session listens only on the endpoints it is
given (Zenoh's own default, a peer listening on every interface, is never used). Authentication
(user/password, TLS, mTLS) and Zenoh's access control come from `ZenohSecurity`
(`v2x.security` makes them: per-run credentials, ACLs, certificates).
"""

from __future__ import annotations

import json
import os
import re
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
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
class ZenohSecurity:
    """Authentication and access control of one Zenoh session (Zenoh's own, nothing home-made).

    Connecting side: `user` / `password` (usrpwd) and, for TLS, `root_ca` (+ `cert` / `key`
    for mTLS). Listening side: `dictionary_file` (lines `user:password` it accepts), `cert` /
    `key` for TLS, `mtls` to require client certificates signed by `root_ca`, and
    `access_control`, the JSON5 text of Zenoh's `access_control` section, enforced by this
    session on what its remote peers send and receive (subjects: usernames, certificate
    common names).
    """

    user: str | None = None
    password: str | None = field(default=None, repr=False)
    dictionary_file: Path | None = None
    root_ca: Path | None = None
    cert: Path | None = None
    key: Path | None = None
    mtls: bool = False
    access_control: str | None = field(default=None, repr=False)
    access_control_source: str = "the generated ACL"
    """What `access_control` came from, for error messages (a file name)."""
    acl_file: Path | None = None
    """Co-simulator: Zenoh `access_control` JSON5 to use instead of the generated ACL."""
    monitors: tuple[str, ...] = ()
    """Co-simulator: read-only identities (usernames / common names) in the generated ACL."""
    config_file: Path | None = None
    """The `--secure` file these came from (passed on to spawned planners)."""

    @property
    def authenticates(self) -> bool:
        """Does a listener with these settings refuse unauthenticated peers?"""
        return self.dictionary_file is not None or self.mtls

    def files(self) -> dict[str, Path]:
        named = {
            "user/password dictionary": self.dictionary_file,
            "CA certificate": self.root_ca,
            "certificate": self.cert,
            "private key": self.key,
        }
        return {what: Path(p) for what, p in named.items() if p is not None}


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
    security: ZenohSecurity | None = None
    """Authentication and access control (None: plain, unauthenticated)."""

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


def _first_line(exc: Exception) -> str:
    """One readable line of a Zenoh error (no Rust source locations, JSON5 errors unwrapped)."""
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    text = re.sub(r" at /\S+\.rs:\d+\.?", "", text)
    m = re.search(r'msg: "(.*?)", location: Some\(Location \{ line: (\d+), column: (\d+)', text)
    if m:
        what = m.group(1).split("= ")[-1].replace("\\n", " ").strip()
        text = f"{what} (line {m.group(2)}, column {m.group(3)})"
    return text


def check_files(sec: ZenohSecurity) -> None:
    """TransportError naming the first certificate, key or dictionary that cannot be read."""
    for what, path in sec.files().items():
        try:
            text = path.read_bytes()
        except OSError as exc:
            raise TransportError(f"cannot read the {what} '{path}': {exc.strerror}") from None
        if what != "user/password dictionary" and b"-----BEGIN" not in text:
            raise TransportError(f"the {what} '{path}' is not a PEM file")


def zenoh_config(settings: ZenohSettings) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(settings.mode))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast_scouting))
    # always set: Zenoh's default makes a peer listen on every interface
    conf.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
    if settings.connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
    sec = settings.security
    if sec is None:
        return conf
    items: dict[str, object] = {}
    if sec.user is not None:
        items["transport/auth/usrpwd/user"] = sec.user
        items["transport/auth/usrpwd/password"] = sec.password or ""
    if sec.dictionary_file is not None:
        items["transport/auth/usrpwd/dictionary_file"] = str(sec.dictionary_file)
    tls = "transport/link/tls/"
    if sec.root_ca is not None:
        items[tls + "root_ca_certificate"] = str(sec.root_ca)
    if sec.cert is not None and sec.key is not None:
        for side in ("listen", "connect"):
            items[f"{tls}{side}_certificate"] = str(sec.cert)
            items[f"{tls}{side}_private_key"] = str(sec.key)
    if sec.mtls or (sec.cert is not None and not settings.listen):
        items[tls + "enable_mtls"] = True  # a connecting side presents its certificate only so
    for key, value in items.items():
        conf.insert_json5(key, json.dumps(value))
    if sec.access_control is not None:
        try:
            conf.insert_json5("access_control", sec.access_control)
        except Exception as exc:
            raise TransportError(
                f"malformed ACL in {sec.access_control_source}: {_first_line(exc)}"
            ) from None
    return conf


def open_session(settings: ZenohSettings) -> zenoh.Session:
    """Open a Zenoh session (close it, or use it as a context manager).

    Unreadable certificates, keys or dictionaries and a malformed ACL are TransportErrors that
    name the file; a listener that cannot start names its endpoint."""
    if settings.security is not None:
        check_files(settings.security)
    conf = zenoh_config(settings)
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh.ZError and friends
        msg = _first_line(exc)
        if settings.security is not None and settings.security.access_control is not None:
            if "acl" in msg.lower() or "access" in msg.lower() or "policy" in msg.lower():
                raise TransportError(
                    f"malformed ACL in {settings.security.access_control_source}: {msg}"
                ) from None
        eps = ", ".join((*settings.listen, *settings.connect)) or "no endpoint"
        raise TransportError(f"cannot open a Zenoh session ({eps}): {msg}") from None


def wait_connected(session: zenoh.Session, settings: ZenohSettings, timeout: float = 10.0) -> None:
    """Wait until a session that only connects (no listener) has a peer or a router.

    A peer whose credentials or certificate the other side refuses still opens its session,
    alone: this turns that into a TransportError naming the endpoints."""
    if not settings.connect or settings.listen:
        return
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if list(session.info.peers_zid()) or list(session.info.routers_zid()):
            return
        time.sleep(0.05)
    raise TransportError(
        f"no Zenoh node at {', '.join(settings.connect)} accepted this session within "
        f"{timeout:g} s (credentials or certificate refused, or nothing listening there)"
    )


def is_loopback_endpoint(endpoint: str) -> bool:
    """Is `endpoint` (`proto/HOST:PORT`) bound to a loopback address only?"""
    addr = endpoint.partition("/")[2].split("#")[0]
    host = addr.rsplit(":", 1)[0].strip("[]")
    return host in ("localhost", "::1") or host.startswith("127.") or endpoint.startswith("unix")


def private_file(path: Path, text: str) -> Path:
    """Write `text` to `path`, readable and writable by this user only (mode 0600)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(path, 0o600)
    return path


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
