"""The codec's exceptions (re-exported by `v2x.codec`; apart, so that all its parts share them)."""

from __future__ import annotations

from .plan import WIRE_VERSION


class CodecError(ValueError):
    """A payload that does not decode (malformed, truncated, oversized, of the wrong type), or a
    value that the wire cannot carry on encode (an identifier out of its ETSI range, ...)."""


class WireVersionError(CodecError):
    """A well-formed payload of a wire version this codec does not speak."""

    def __init__(self, version: int) -> None:
        super().__init__(
            f"wire version {version} is not supported "
            f"(this codec reads and writes version {WIRE_VERSION})"
        )
        self.version = version
        """The version the payload carries."""
