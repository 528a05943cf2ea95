"""The V2X wire: CAM, CPM and DENM in one of three codecs, and how a subscriber tells which.

- ``"etsi-uper"``: the ETSI messages in unaligned PER (`v2x.codec_uper`), what an ITS station
  sends; what ETSI has no element for is not carried (see there);
- ``"msgpack"`` / ``"json"``: the project's own codecs (`v2x.codec`), which also carry the EVENTS
  extensions (net-frame position, full generation time, platoon role, closed lanes as SUMO ids).

The codec is announced in the Zenoh encoding of every sample (`v2x.transport.ENCODINGS`);
`codec_of_encoding` reads it back. `decode_message` raises only `CodecError` for a payload that
is not a message of the announced codec: the subscriber drops and counts it.
"""

from __future__ import annotations

from typing import Callable

from . import codec, codec_uper
from .codec_errors import CodecError
from .messages import Cam, Cpm, Denm
from .transport import ENCODINGS

V2X_CODECS = ("etsi-uper", "msgpack", "json")
"""The codecs the V2X keys can be published in."""

_CODEC_OF_ENCODING = {v: k for k, v in ENCODINGS.items()}


def check_codec(name: str) -> str:
    """`name` if it is a V2X codec, else ValueError naming the choices."""
    if name not in V2X_CODECS:
        raise ValueError(f"unknown V2X codec {name!r}; the V2X codecs are {', '.join(V2X_CODECS)}")
    return name


def encode_message(
    m: Cam | Cpm | Denm, codec_name: str, *, lane_count: Callable[[str], int | None] | None = None
) -> bytes:
    """One V2X message in a V2X codec.

    :param lane_count: for etsi-uper: edge id -> number of lanes (a DENM's closed lanes)
    :raises CodecError: a value that the codec cannot carry
    """
    if check_codec(codec_name) == "etsi-uper":
        return codec_uper.encode(m, lane_count=lane_count)
    if not isinstance(m, (Cam, Cpm, Denm)):
        raise TypeError(f"a V2X message is a Cam, Cpm or Denm, not {m.__class__.__name__}")
    return codec.encode(m, codec_name)


def decode_message(
    data: bytes,
    codec_name: str,
    expect: type | None = None,
    *,
    to_xy: Callable | None = None,
    t_ref: float | None = None,
) -> Cam | Cpm | Denm:
    """One V2X message back.

    :param to_xy: for etsi-uper: latitude, longitude -> net-frame x, y (None: NaN)
    :param t_ref: for etsi-uper: a time near the generation time [s] (see `codec_uper.decode`)
    :raises CodecError: a payload that is not a CAM, CPM or DENM (of type `expect`) in the codec
    """
    if check_codec(codec_name) == "etsi-uper":
        return codec_uper.decode(data, expect, to_xy=to_xy, t_ref=t_ref)
    msg = codec.decode(data, codec_name, expect=expect)
    if not isinstance(msg, (Cam, Cpm, Denm)):
        raise CodecError(f"a {msg.__class__.__name__} payload where a V2X message was expected")
    return msg


def codec_of_encoding(encoding: str) -> str | None:
    """The codec a sample's Zenoh encoding announces, None for an encoding of none of them."""
    return _CODEC_OF_ENCODING.get(str(encoding))
