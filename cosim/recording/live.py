"""The live view: the recording's channels served over the Foxglove WebSocket protocol
(`foxglove.websocket.v1`) by the SDK's server while the run goes (`cosim run --foxglove`).

The server listens on loopback unless told otherwise; it starts before the simulation, so a
malformed address or a port in use is an error before anything runs.
"""

from __future__ import annotations

import ipaddress
import socket

from .errors import LiveServerError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765


def parse_address(text: str | None) -> tuple[str, int]:
    """`HOST:PORT`, `:PORT`, `PORT` or `HOST` (None or "": the default 127.0.0.1:8765).

    :raises LiveServerError: a port that is no integer in 0..65535 (0: any free port)
    """
    if not text:
        return DEFAULT_HOST, DEFAULT_PORT
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = (text, str(DEFAULT_PORT)) if not text.isdigit() else ("", text)
    host = host.strip("[]") or DEFAULT_HOST
    try:
        number = int(port)
    except ValueError:
        raise LiveServerError(f"--foxglove takes HOST:PORT, got '{text}'") from None
    if not 0 <= number <= 65535:
        raise LiveServerError(f"--foxglove port {number} is outside 0..65535")
    return host, number


def check_free(host: str, port: int) -> None:
    """Bind the address once ourselves: a port in use is refused with its own message."""
    try:
        family = socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET
    except ValueError:
        family = socket.AF_INET  # a host name
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            reason = "in use" if exc.errno == 98 else (exc.strerror or str(exc))
            raise LiveServerError(f"cannot serve Foxglove on {host}:{port}: {reason}") from None


class LiveServer:
    """A running Foxglove WebSocket server with its own SDK context (use as a context manager).

    :param host: address to listen on (default loopback)
    :param port: TCP port (0: a free one; `port` then tells which)
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> None:
        import foxglove
        from foxglove.websocket import ServerListener

        if port:
            check_free(host, port)
        self.context = foxglove.Context()
        self.on_map_subscribe = None
        """Called when a viewer subscribes to the map (the recorder sends it once more)."""
        live = self

        class _Listener(ServerListener):
            def on_subscribe(self, client, channel) -> None:
                from .topics import MAP

                if channel.topic == MAP and live.on_map_subscribe is not None:
                    live.on_map_subscribe()

        try:
            self.server = foxglove.start_server(
                name="events-cosim",
                host=host,
                port=port,
                context=self.context,
                server_listener=_Listener(),
            )
        except Exception as exc:  # the SDK's own error type
            raise LiveServerError(f"cannot serve Foxglove on {host}:{port}: {exc}") from None
        self.host = host
        self.port = self.server.port

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def stop(self) -> None:
        self.server.stop()

    def __enter__(self) -> "LiveServer":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
