"""A minimal pcap writer (the classic libpcap format, microsecond timestamps, Ethernet links).

Little-endian file header (magic 0xa1b2c3d4, version 2.4, snaplen 65535, LINKTYPE_ETHERNET 1)
and one record header per frame (seconds, microseconds, captured and original length).
Timestamps are what the caller gives: the co-simulator gives simulation time, so a capture
starts at 1970-01-01 00:00:00 in Wireshark's time columns.
"""

from __future__ import annotations

import struct
from pathlib import Path

LINKTYPE_ETHERNET = 1
SNAPLEN = 65_535
_HEADER = struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, SNAPLEN, LINKTYPE_ETHERNET)


class PcapError(OSError):
    """The capture file could not be written."""


class PcapWriter:
    """Writes frames to a pcap file (use as a context manager, or call `close`).

    :param path: the file (created or truncated)
    """

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        try:
            self._f = open(self.path, "wb")
            self._f.write(_HEADER)
        except OSError as exc:
            raise PcapError(
                f"cannot write the capture file '{self.path}': {exc.strerror or exc}"
            ) from None
        self.frames = 0
        """Frames written."""

    def write(self, t: float, frame: bytes) -> None:
        """One frame at time t [s, >= 0]."""
        if len(frame) > SNAPLEN:
            raise ValueError(f"a frame of {len(frame)} bytes exceeds the snap length {SNAPLEN}")
        us = max(round(t * 1e6), 0)
        sec, usec = divmod(us, 1_000_000)
        self._f.write(struct.pack("<IIII", sec, usec, len(frame), len(frame)))
        self._f.write(frame)
        self.frames += 1

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    def __enter__(self) -> "PcapWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
