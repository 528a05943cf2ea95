"""A V2X message as ITS-G5 puts it on the air: Ethernet + GeoNetworking + BTP-B + the payload.

GeoNetworking of EN 302 636-4-1 (V1.3.1 header layout, version 1, no security): the basic
header (4 bytes), the common header (8 bytes) and the extended header of the packet type:

- single-hop broadcast (SHB, header type TSB 5 / sub-type 0) for CAM and CPM: the sender's
  long position vector and 4 bytes of media-dependent data, remaining and maximum hop limit 1;
- geo-broadcast (GBC, header type 4 / sub-type 0: a circle) for DENM: sequence number, the
  sender's long position vector and the destination area, a circle around the event position
  with the DENM's relevance radius; hop limit 10.

Then BTP-B of EN 302 636-5-1: the destination port (2001 CAM, 2002 DENM, 2009 CPM) and a zero
destination-port info. The frame is Ethernet II to the broadcast address with the
GeoNetworking ethertype 0x8947 (what Wireshark dissects as GeoNetworking), the source MAC a
locally administered address made of the station id.

Positions: latitude / longitude in 0.1 microdegree, speed in 0.01 m/s, heading in 0.1 deg
from north (the same conversions as the messages, `v2x.codec_etsi`). The position vector's
timestamp is the simulation time in ms modulo 2^32 (GeoNetworking counts TAI ms since 2004).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from . import codec_etsi as etsi
from .messages import StationType

ETHERTYPE_GEONETWORKING = 0x8947
"""Ethertype of GeoNetworking."""
BTP_PORTS = {"cam": 2001, "denm": 2002, "cpm": 2009}
"""Well-known BTP-B destination ports (EN 302 636-5-1 / TS 103 248)."""
GN_VERSION = 1
"""GeoNetworking protocol version in the basic header."""
_NH_COMMON = 1
"""Basic header next header: common header (not secured)."""
_NH_BTP_B = 2
"""Common header next header: BTP-B."""
_HT_GBC, _HT_TSB = 4, 5
_HST_CIRCLE, _HST_SINGLE_HOP = 0, 0
_BROADCAST = b"\xff" * 6
_TRAFFIC_CLASS = {"cam": 2, "cpm": 2, "denm": 1}
"""Traffic class (TC ID) per message: DENM above CAM and CPM."""


def lifetime_code(seconds: float) -> int:
    """The basic header's lifetime field: 6-bit multiplier, 2-bit base (50 ms, 1 s, 10 s, 100 s)."""
    for base, unit in ((0, 0.05), (1, 1.0), (2, 10.0), (3, 100.0)):
        m = round(seconds / unit)
        if m <= 63:
            return max(m, 1) << 2 | base
    return 63 << 2 | 3


@dataclass(frozen=True)
class PositionVector:
    """The sender's GeoNetworking long position vector."""

    station_id: int
    """Its GN address's MID is made of the station id."""
    station_type: StationType
    t: float
    """Time of the position [s]."""
    latitude: float
    """[deg]."""
    longitude: float
    """[deg]."""
    speed: float = 0.0
    """[m/s] (NaN: 0)."""
    heading: float = 0.0
    """Mathematical yaw [rad] (NaN: north)."""
    mobile: bool = True


def station_mac(station_id: int) -> bytes:
    """A locally administered unicast MAC address made of a station id."""
    return bytes([0x02, 0x00]) + (station_id & 0xFFFF_FFFF).to_bytes(4, "big")


def _lat(deg: float) -> int:
    return etsi.LATITUDE.encode(deg) if deg == deg else 0


def _lon(deg: float) -> int:
    return etsi.LONGITUDE.encode(deg) if deg == deg else 0


def long_position_vector(pv: PositionVector) -> bytes:
    """24 bytes: GN_ADDR (M, ST, reserved, MID), TST, latitude, longitude, PAI + speed, heading."""
    st = int(pv.station_type) & 0x1F
    addr = struct.pack(">H", st << 10) + station_mac(pv.station_id)
    tst = round(pv.t * 1000.0) % (1 << 32) if pv.t == pv.t else 0
    speed = pv.speed if pv.speed == pv.speed else 0.0
    speed_code = max(min(round(speed * 100.0), 16_383), -16_384) & 0x7FFF
    heading = etsi.HEADING.encode(pv.heading)
    heading = 0 if heading == etsi.HEADING.unavailable else heading
    return addr + struct.pack(
        ">IiiHH", tst, _lat(pv.latitude), _lon(pv.longitude), 1 << 15 | speed_code, heading
    )


def _basic_common(
    kind: str,
    header_type: int,
    sub_type: int,
    hops: int,
    lifetime: float,
    payload_length: int,
    mobile: bool,
) -> bytes:
    basic = struct.pack(">BBBB", GN_VERSION << 4 | _NH_COMMON, 0, lifetime_code(lifetime), hops)
    common = struct.pack(
        ">BBBBHBB",
        _NH_BTP_B << 4,
        header_type << 4 | sub_type,
        _TRAFFIC_CLASS[kind],
        0x80 if mobile else 0x00,
        payload_length,
        hops,
        0,
    )
    return basic + common


def btp_b(kind: str, payload: bytes) -> bytes:
    """A BTP-B packet: destination port, zero port info, the payload."""
    return struct.pack(">HH", BTP_PORTS[kind], 0) + payload


def shb_packet(kind: str, payload: bytes, sender: PositionVector, lifetime: float = 1.0) -> bytes:
    """A GeoNetworking single-hop broadcast carrying a BTP-B packet (CAM, CPM)."""
    btp = btp_b(kind, payload)
    return (
        _basic_common(kind, _HT_TSB, _HST_SINGLE_HOP, 1, lifetime, len(btp), sender.mobile)
        + long_position_vector(sender)
        + b"\x00\x00\x00\x00"
        + btp
    )


def gbc_packet(
    kind: str,
    payload: bytes,
    sender: PositionVector,
    sequence_number: int,
    area_latitude: float,
    area_longitude: float,
    radius: float,
    lifetime: float = 60.0,
    hops: int = 10,
) -> bytes:
    """A GeoNetworking geo-broadcast to a circle (DENM).

    :param radius: the circle's radius [m] (distance a; clipped to 1..65535)
    """
    btp = btp_b(kind, payload)
    r = 65_535 if not math.isfinite(radius) else min(max(round(radius), 1), 65_535)
    ext = (
        struct.pack(">HH", sequence_number & 0xFFFF, 0)
        + long_position_vector(sender)
        + struct.pack(">iiHHHH", _lat(area_latitude), _lon(area_longitude), r, 0, 0, 0)
    )
    return (
        _basic_common(kind, _HT_GBC, _HST_CIRCLE, hops, lifetime, len(btp), sender.mobile)
        + ext
        + btp
    )


def ethernet_frame(station_id: int, packet: bytes) -> bytes:
    """Ethernet II to the broadcast address, ethertype GeoNetworking."""
    return (
        _BROADCAST + station_mac(station_id) + struct.pack(">H", ETHERTYPE_GEONETWORKING) + packet
    )
