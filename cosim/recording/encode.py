"""The recording's encoder of the planning seam: the same bytes as `v2x.codec.encode`, at a
fraction of its CPU time.

`v2x.codec.encode` converts a PlanRequest's every delivered V2X message again, each time it is
delivered, and checks each float array's finiteness with numpy. The recording encodes each V2X
message once, when it is sent (the `/v2x` topics need it anyway), and splices those bytes into
the requests that deliver it (`msgspec.Raw`); float arrays are checked with one Python `sum`
(finite sum: every value finite; otherwise the codec's own per-value path). The output is
byte-for-byte that of `v2x.codec.encode` (tests/test_recording.py checks it on a run's every
request and trajectory, both codecs).
"""

from __future__ import annotations

from collections import deque

import msgspec
import numpy as np

from v2x import codec_convert as conv
from v2x.codec import _CODECS, MAX_PAYLOAD, CodecError, encode
from v2x.plan import PlanRequest, Trajectory

__all__ = ["WireEncoder"]

_json_float = conv._json_float


def _json_array(arr) -> list:
    values = np.asarray(arr, dtype=np.float64).tolist()
    total = sum(values)
    if total - total == 0.0:  # a finite sum: no inf, no nan among the values
        return values
    return [_json_float(v) for v in values]


def _json_scalar(x):
    if x.__class__ is float and x - x == 0.0:  # a finite float: itself, without the calls
        return x
    return _json_float(x)


_LEAVES = {
    "json": conv.JSON_LEAVES._replace(f=_json_scalar, a=_json_array),
    "msgpack": conv.MSGPACK_LEAVES,
}


def _without_v2x(req: PlanRequest) -> PlanRequest:
    """The PlanRequest without its deliveries (they are spliced in as bytes): its fields copied
    (no ``__init__``: they are the request's own, checked already), v2x empty."""
    out = object.__new__(PlanRequest)
    out.__dict__.update(req.__dict__)
    out.__dict__["v2x"] = ()
    return out


class WireEncoder:
    """Encodes V2X messages, PlanRequests and Trajectories as `v2x.codec.encode` does, keeping
    each V2X message's bytes (per codec) for the requests that deliver it.

    :param keep: how long [s of simulation time] a sent message's bytes are kept (a delivery
        older than this is encoded afresh: same bytes, more time). A message is delivered
        within its latency and the next planner cycle (no miss at 0.5 s on roundabout-platoon);
        kept longer, the messages and their entries outlive the garbage collector's young
        generations and make it collect more often (10 s: 42-43 young collections in a 30 s
        recorded run instead of 34-39)
    """

    def __init__(self, keep: float = 1.0) -> None:
        self.keep = keep
        self._sent: dict[int, list] = {}  # id(msg) -> [msg, {codec: bytes}]
        self._order: deque = deque()  # (t, id(msg)) in sending order

    def message(self, t: float, msg, codec: str = "json") -> bytes:
        """A V2X message sent at t, encoded (and kept for the requests that deliver it)."""
        while self._order and self._order[0][0] < t - self.keep:
            self._sent.pop(self._order.popleft()[1], None)
        data = encode(msg, codec)
        key = id(msg)
        entry = self._sent.get(key)
        if entry is None or entry[0] is not msg:
            self._sent[key] = [msg, {codec: data}]
            self._order.append((t, key))
        else:
            entry[1][codec] = data
        return data

    def _message_raw(self, msg, codec: str) -> msgspec.Raw:
        entry = self._sent.get(id(msg))
        if entry is None or entry[0] is not msg:
            return msgspec.Raw(encode(msg, codec))
        data = entry[1].get(codec)
        if data is None:
            data = entry[1][codec] = encode(msg, codec)
        return msgspec.Raw(data)

    def request(self, req: PlanRequest, codec: str) -> bytes:
        """`v2x.codec.encode(req, codec)`."""
        c = _CODECS[codec]
        W, L = c.W, _LEAVES[codec]
        try:
            if req.__class__ is PlanRequest:
                wire = c.fast.plan_request_to_wire(_without_v2x(req))
            else:
                wire = conv.plan_request_to_wire(req, W, L)
            if req.v2x:
                f = L.f
                wire.v2x = [
                    W.Delivery(
                        conv._check_ident(d.sender, conv._SID, "Delivery.sender"),
                        f(d.t_sent),
                        f(d.t_received),
                        self._message_raw(d.message, codec),
                    )
                    for d in req.v2x
                ]
            data = c.encoder.encode(wire)
        except CodecError as exc:
            raise CodecError(f"cannot encode a PlanRequest: {exc}") from None
        return _checked(data, "PlanRequest")

    def trajectory(self, traj: Trajectory, codec: str) -> bytes:
        """`v2x.codec.encode(traj, codec)`."""
        c = _CODECS[codec]
        try:
            data = c.encoder.encode(c.fast.trajectory_to_wire(traj))
        except CodecError as exc:
            raise CodecError(f"cannot encode a Trajectory: {exc}") from None
        return _checked(data, "Trajectory")


def _checked(data: bytes, what: str) -> bytes:
    if len(data) > MAX_PAYLOAD:
        raise CodecError(f"a {what} of {len(data)} bytes exceeds MAX_PAYLOAD ({MAX_PAYLOAD} bytes)")
    return data
