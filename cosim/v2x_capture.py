"""A pcap of the run's V2X traffic as ITS-G5 would carry it (`cosim run --pcap FILE`).

Every message the V2X layer sends (`V2xLayer` tap) is encoded in ETSI UPER (`v2x.codec_uper`),
wrapped in BTP-B and GeoNetworking (`v2x.geonet`: single-hop broadcast for CAM and CPM,
geo-broadcast to the relevance circle for DENM) inside an Ethernet frame, and written with the
simulation time as its timestamp (`v2x.pcap`). Wireshark and tshark dissect the frames as
GeoNetworking / BTP-B / CAM, DENM and CPM.

The capture is written to ``FILE.part`` and renamed to FILE when the run ends normally; a run
that fails leaves no capture behind. A message the UPER codec cannot carry is counted
(`encode_errors`) and left out of the capture, never raised mid-run.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

from v2x import codec_uper, geonet
from v2x.codec_errors import CodecError
from v2x.messages import Cam, Cpm, Denm
from v2x.pcap import PcapError, PcapWriter

from .errors import CosimError

log = logging.getLogger("cosim.v2x_capture")


class CaptureError(CosimError):
    """The capture file cannot be written."""


class V2xCapture:
    """Writes each V2X message sent to a pcap file (use as a context manager).

    :param path: the capture file
    :param lane_count: edge id -> number of lanes, for the DENMs' closed lanes (None: not sent)
    """

    def __init__(self, path: Path | str, lane_count=None) -> None:
        self.path = Path(path)
        self._part = self.path.with_name(self.path.name + ".part")
        try:
            self._writer = PcapWriter(self._part)
        except PcapError as exc:
            raise CaptureError(str(exc)) from None
        self.lane_count = lane_count
        """edge id -> number of lanes (DrivingLaneStatus counts lanes from the inside)."""
        codec_uper.spec()  # compiled before the run, not in its first step
        self._gbc_sequence: dict[int, int] = {}
        self.frames = 0
        """Frames written."""
        self.encode_errors = 0
        """Messages left out because UPER cannot carry them."""

    def __call__(
        self,
        t: float,
        kind: str,
        station: int,
        msg: Cam | Cpm | Denm,
        latitude: float,
        longitude: float,
    ) -> None:
        try:
            payload = codec_uper.encode(msg, lane_count=self.lane_count)
        except CodecError as exc:
            self.encode_errors += 1
            log.warning(
                "a %s of station %s left out of the capture: %s", kind.upper(), station, exc
            )
            return
        speed = msg.speed if isinstance(msg, Cam) else 0.0
        heading = msg.heading if isinstance(msg, (Cam, Cpm)) else 0.0
        sender = geonet.PositionVector(
            station_id=station,
            station_type=msg.station_type,
            t=t,
            latitude=latitude,
            longitude=longitude,
            speed=speed,
            heading=heading,
            mobile=int(msg.station_type) != 15,
        )
        if isinstance(msg, Denm):
            sn = self._gbc_sequence.get(station, 0)
            self._gbc_sequence[station] = (sn + 1) & 0xFFFF
            packet = geonet.gbc_packet(
                kind, payload, sender, sn, msg.latitude, msg.longitude, msg.relevance_distance
            )
        else:
            packet = geonet.shb_packet(kind, payload, sender)
        self._writer.write(t, geonet.ethernet_frame(station, packet))
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        """Close; keep the capture under its name (True) or delete it (False)."""
        self._writer.close()
        if keep:
            os.replace(self._part, self.path)
        else:
            self._part.unlink(missing_ok=True)

    def __enter__(self) -> "V2xCapture":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(keep=exc_type is None)
