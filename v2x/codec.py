"""Wire codecs for the V2X messages and the planning seam: ``encode`` / ``decode`` one object.

Two codecs, one API:

- ``"msgpack"``: compact binary (msgspec.msgpack), positional arrays; what the co-simulator and
  the planners speak by default;
- ``"json"``: for inspection and for planners in other languages: JSON objects with named
  fields, described by `json_schema`.

Payloads (the layout is in `v2x.codec_wire`) are tagged: ``["cam", 1, ...]`` in msgpack,
``{"type": "cam", "version": 1, ...}`` in JSON, the type tag first ("cam", "cpm", "denm",
"plan_request", "trajectory") and the wire version (`v2x.plan.WIRE_VERSION`) second. `decode`
checks both: a version it does not know raises `WireVersionError`, a tag other than ``expect``'s
raises `CodecError`, and so does every malformed, truncated, oversized (> `MAX_PAYLOAD`) or
mistyped payload: no other exception escapes `decode`.

V2X messages travel in ETSI units and conventions (integers; `v2x.codec_etsi` has each data
element, its unit, range and outOfRange / unavailable codes; `v2x.codec_convert` the mapping and
the layout choices), so ``decode(encode(m))`` is `m` within each field's resolution: exactly
``quantize(m)``. PlanRequest and Trajectory keep every float64 exactly (arrays as raw
little-endian bytes in msgpack, lists in JSON) and come back with read-only float64 arrays.

Encoders and decoders are built once, at import. A CAM encodes and decodes in a few
microseconds (``benchmarks/bench_codec.py``).
"""

from __future__ import annotations

import reprlib
from functools import partial
from typing import Any, Union

import msgspec

from . import codec_convert as conv
from . import codec_wire as wire
from .codec_errors import CodecError, WireVersionError
from .codec_fast import _Family
from .messages import Cam, Cpm, Denm
from .plan import WIRE_VERSION, PlanRequest, Trajectory

__all__ = [
    "CODECS",
    "MAX_PAYLOAD",
    "CodecError",
    "WireVersionError",
    "encode",
    "decode",
    "quantize",
    "json_schema",
]

CODECS = ("msgpack", "json")
"""The codec names."""
MAX_PAYLOAD = 1 << 20
"""Largest payload `decode` accepts and `encode` produces [bytes]."""

Payload = Union[Cam, Cpm, Denm, PlanRequest, Trajectory]
"""What the codecs carry."""

_TAG_OF: dict[type, str] = {
    Cam: "cam",
    Cpm: "cpm",
    Denm: "denm",
    PlanRequest: "plan_request",
    Trajectory: "trajectory",
}
"""Payload class -> type tag."""
_TEMPLATE_OF_TAG = {
    "cam": "Cam",
    "cpm": "Cpm",
    "denm": "Denm",
    "plan_request": "PlanRequest",
    "trajectory": "Trajectory",
}
"""Type tag -> wire struct name."""


class _Codec:
    """One codec: its wire family, leaves, and the encoder and decoders built once."""

    def __init__(
        self, name: str, family: Any, leaves: conv.Leaves, encoder: Any, decoder: Any, peek: type
    ) -> None:
        self.name, self.W, self.L = name, family, leaves
        self.encoder = encoder
        structs = {tag: getattr(family, tname) for tag, tname in _TEMPLATE_OF_TAG.items()}
        self.decoders: dict[type | None, Any] = {
            cls: decoder(structs[tag]) for cls, tag in _TAG_OF.items()
        }
        self.decoders[None] = decoder(Union[tuple(structs.values())])
        self.peek = decoder(peek)
        self.fast = _Family(family, leaves, json=name == "json")
        self.reference_from_wire = {
            family.Cam: conv.cam_from_wire,
            family.Cpm: conv.cpm_from_wire,
            family.Denm: conv.denm_from_wire,
            family.PlanRequest: partial(conv.plan_request_from_wire, L=leaves),
            family.Trajectory: partial(conv.trajectory_from_wire, L=leaves),
        }
        self.fast_from_wire = {
            **self.reference_from_wire,
            family.PlanRequest: self.fast.plan_request_from_wire,
            family.Trajectory: self.fast.trajectory_from_wire,
        }
        self.from_wire = self.fast_from_wire


class _PeekArray(msgspec.Struct, array_like=True):
    """The head of a msgpack payload of any version: [type, version, ...]."""

    type: Any
    version: Any


class _PeekObject(msgspec.Struct):
    """The head of a JSON payload of any version: {"type": ..., "version": ..., ...}."""

    type: Any = None
    version: Any = None


_CODECS = {
    "msgpack": _Codec(
        "msgpack",
        wire.MSGPACK,
        conv.MSGPACK_LEAVES,
        msgspec.msgpack.Encoder(),
        msgspec.msgpack.Decoder,
        _PeekArray,
    ),
    "json": _Codec(
        "json",
        wire.JSON,
        conv.JSON_LEAVES,
        msgspec.json.Encoder(),
        msgspec.json.Decoder,
        _PeekObject,
    ),
}


def _codec(name: str) -> _Codec:
    try:
        return _CODECS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown codec {name!r}; the codecs are {', '.join(CODECS)}") from None


_REFERENCE = False
"""Convert PlanRequests and Trajectories with `v2x.codec_convert`'s reference converters
(`use_reference_converters`) instead of `v2x.codec_fast`'s."""


def use_reference_converters(on: bool) -> None:
    """Switch the PlanRequest / Trajectory converters: `v2x.codec_convert`'s reference ones
    (on=True; what the codec used before `v2x.codec_fast`) or the fast ones (the default). Both
    give the same bytes and the same objects; `benchmarks/bench_transport.py` times both."""
    global _REFERENCE
    _REFERENCE = bool(on)
    for c in _CODECS.values():
        c.from_wire = c.reference_from_wire if _REFERENCE else c.fast_from_wire


def _to_wire(obj: Any, c: _Codec) -> Any:
    cls = obj.__class__
    if cls is PlanRequest:
        if _REFERENCE:
            return conv.plan_request_to_wire(obj, c.W, c.L)
        return c.fast.plan_request_to_wire(obj)
    if cls is Trajectory:
        if _REFERENCE:
            return conv.trajectory_to_wire(obj, c.W, c.L)
        return c.fast.trajectory_to_wire(obj)
    if cls is Cam:
        return conv.cam_to_wire(obj, c.W)
    if cls is Cpm:
        return conv.cpm_to_wire(obj, c.W)
    if cls is Denm:
        return conv.denm_to_wire(obj, c.W)
    raise TypeError(
        f"the codecs carry Cam, Cpm, Denm, PlanRequest and Trajectory, not {cls.__name__}"
    )


def encode(obj: Payload, codec: str = "msgpack") -> bytes:
    """One payload.

    :param obj: a Cam, Cpm, Denm, PlanRequest or Trajectory
    :param codec: "msgpack" or "json"
    :raises TypeError: for any other object
    :raises CodecError: for a value the wire cannot carry (an identifier outside its ETSI range,
        NaN where the ETSI element has no ``unavailable``, more than 40 path points, ...) or a
        payload larger than `MAX_PAYLOAD`
    """
    c = _codec(codec)
    try:
        data = c.encoder.encode(_to_wire(obj, c))
    except CodecError as exc:
        raise CodecError(f"cannot encode a {obj.__class__.__name__}: {exc}") from None
    if len(data) > MAX_PAYLOAD:
        raise CodecError(
            f"a {obj.__class__.__name__} of {len(data)} bytes exceeds MAX_PAYLOAD "
            f"({MAX_PAYLOAD} bytes)"
        )
    return data


def decode(data: bytes, codec: str = "msgpack", expect: type | None = None) -> Payload:
    """One payload back.

    :param data: the payload (bytes, bytearray or memoryview)
    :param codec: "msgpack" or "json"
    :param expect: the class the payload must be of (Cam, Cpm, Denm, PlanRequest, Trajectory);
        None: any of them
    :raises WireVersionError: a payload of a wire version this codec does not know
    :raises CodecError: anything else that is not a valid payload (of type `expect`)
    """
    c = _codec(codec)
    try:
        decoder = c.decoders[expect]
    except (KeyError, TypeError):
        raise TypeError(
            f"expect must be None or one of "
            f"{', '.join(t.__name__ for t in _TAG_OF)}, not {expect!r}"
        ) from None
    if data.__class__ is bytes or isinstance(data, bytearray):
        size = len(data)
    elif isinstance(data, memoryview):
        size = data.nbytes
    else:
        raise CodecError(f"a payload is bytes, not {data.__class__.__name__}")
    if size > MAX_PAYLOAD:
        raise CodecError(f"payload of {size} bytes exceeds MAX_PAYLOAD ({MAX_PAYLOAD} bytes)")
    try:
        w = decoder.decode(data)
    except msgspec.DecodeError as exc:
        raise _diagnose(c, data, expect, exc) from None
    except Exception as exc:  # e.g. RecursionError on absurdly nested input
        raise CodecError(f"undecodable {c.name} payload: {exc!r}") from exc
    if w.version != WIRE_VERSION:
        raise WireVersionError(w.version)
    try:
        return c.from_wire[w.__class__](w)
    except CodecError:
        raise
    except Exception as exc:  # the contract: nothing but CodecError escapes
        raise CodecError(f"invalid {w.__struct_config__.tag} payload: {exc!r}") from exc


def _diagnose(c: _Codec, data: Any, expect: type | None, exc: Exception) -> CodecError:
    """The error for a payload the typed decoder refused: which version / type it claims to be."""
    try:
        head = c.peek.decode(data)
    except Exception:
        return CodecError(f"malformed {c.name} payload: {exc}")
    version, tag = head.version, head.type
    if version.__class__ is int and version != WIRE_VERSION:
        return WireVersionError(version)
    if tag.__class__ is not str or tag not in _TEMPLATE_OF_TAG:
        return CodecError(f"{c.name} payload of unknown type {reprlib.repr(tag)}: {exc}")
    if expect is not None and tag != _TAG_OF[expect]:
        return CodecError(f"expected a {_TAG_OF[expect]} payload, got a {tag}")
    return CodecError(f"malformed {tag} payload: {exc}")


def quantize(obj: Payload) -> Payload:
    """`obj` as the codecs reproduce it: ``decode(encode(obj, codec)) == quantize(obj)`` for
    either codec. V2X messages come back on their ETSI resolution (saturated where a value is
    beyond an element's range); PlanRequest floats and arrays are unchanged (its deliveries'
    messages are quantized); a Trajectory is reproduced exactly."""
    c = _CODECS["msgpack"]
    w = _to_wire(obj, c)
    return c.from_wire[w.__class__](w)


def json_schema(kind: str) -> dict:
    """The JSON Schema (draft 2020-12) of the JSON codec's payload of one type.

    :param kind: "plan_request", "trajectory", "cam", "cpm" or "denm"
    """
    try:
        struct = getattr(wire.JSON, _TEMPLATE_OF_TAG[kind])
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown payload type {kind!r}; the types are {', '.join(_TEMPLATE_OF_TAG)}"
        ) from None
    schema = msgspec.json.schema(struct)
    for definition in schema.get("$defs", {}).values():
        props = definition.get("properties", {})
        if "version" in props:
            props["version"] = {
                "const": WIRE_VERSION,
                "description": "wire version (v2x.plan.WIRE_VERSION)",
            }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": f"EVENTS {kind} payload, JSON codec, wire version {WIRE_VERSION}",
        **schema,
    }
