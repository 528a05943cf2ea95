"""A subscriber to a run's V2X keys (`events/RUN/v2x/**`) that decodes what it hears.

Each sample is decoded with the codec its Zenoh encoding announces (`v2x.v2x_codec`); a sample
whose encoding announces none of the V2X codecs is read with the `expected` codec. A payload
that does not decode, or whose message is not of the kind in its key, is dropped and counted in
``stats.dropped_malformed`` (the counter the planner server also counts its malformed requests
in); the others are counted per kind in `received` and per codec in `codecs`, and the newest
message of each (kind, station) is kept in `latest`. Decoding a CAM takes tens of microseconds,
so it is done on Zenoh's receive thread under a lock; the ASN.1 (about 2 s to compile) is
compiled by the constructor.
"""

from __future__ import annotations

import logging
import threading
from collections import Counter
from typing import Any, Callable

from . import codec_uper
from .codec_errors import CodecError
from .messages import Cam, Cpm, Denm
from .transport import Keys
from .v2x_codec import check_codec, codec_of_encoding, decode_message

log = logging.getLogger("v2x.subscriber")

_CLASS = {"cam": Cam, "cpm": Cpm, "denm": Denm}


class _Stats:
    dropped_malformed = 0


class V2xSubscriber:
    """Listens to the V2X messages of one run.

    :param session: an open Zenoh session
    :param keys: the run's keys
    :param expected: the codec for samples that announce none
    :param stats: an object with a ``dropped_malformed`` counter to count undecodable payloads
        in (None: its own)
    :param to_xy: for etsi-uper payloads: latitude, longitude -> net x, y (None: NaN)
    """

    def __init__(
        self,
        session,
        keys: Keys,
        expected: str = "etsi-uper",
        stats: Any = None,
        to_xy: Callable | None = None,
    ) -> None:
        self.expected = check_codec(expected)
        self.stats = stats if stats is not None else _Stats()
        self.to_xy = to_xy
        self.received: Counter = Counter()
        """Messages decoded per kind."""
        self.codecs: Counter = Counter()
        """Messages decoded per codec."""
        self.latest: dict[tuple[str, int], Cam | Cpm | Denm] = {}
        """The newest message of each (kind, station)."""
        self._lock = threading.Lock()
        codec_uper.spec()  # compiled now, not on Zenoh's receive thread at the first sample
        self._prefix = keys.v2x("", "").rstrip("/")
        self._sub = session.declare_subscriber(keys.v2x_all(), self._on_sample)

    def _on_sample(self, sample) -> None:
        key = str(sample.key_expr)
        kind, _, station = key[len(self._prefix) :].strip("/").partition("/")
        self.handle(kind, station, sample.payload.to_bytes(), str(sample.encoding))

    def handle(self, kind: str, station: str, payload: bytes, encoding: str) -> None:
        """One sample: decode, count, keep (or drop and count)."""
        codec = codec_of_encoding(encoding) or self.expected
        cls = _CLASS.get(kind)
        try:
            if cls is None:
                raise CodecError(f"a V2X key of unknown kind '{kind}'")
            msg = decode_message(payload, codec, cls, to_xy=self.to_xy)
        except (CodecError, ValueError) as exc:
            with self._lock:
                self.stats.dropped_malformed += 1
            log.warning("dropped an undecodable %s payload (%s): %s", kind, codec, exc)
            return
        with self._lock:
            self.received[kind] += 1
            self.codecs[codec] += 1
            self.latest[(kind, int(station) if station.isdigit() else -1)] = msg

    def close(self) -> None:
        try:
            self._sub.undeclare()
        except Exception:
            pass
