"""Versioned HD-map updates (EXP4, D4.2 section 4.2 step 4): lane boundaries that move.

A :class:`MapUpdate` is one new version of the map as the ego's stack believes it: the
boundary polylines that replace part of a lane's edge (the left edge of the drivable road where
a row of bollards closes the right lane), where they came from (the camera pipeline or a
roadworks DENM) and when. :class:`MapState` holds the latest update of each source and applies
them to corridor bounds sampled along a reference path: "discretised consistently with the
reference" (D4.2 section 4.3) means one bound per reference sample, the lateral distance from
that sample to the boundary along the sample's normal.

Reading of the text: the map keeps the prior lane geometry and overlays the boundaries; where
several sources bound the same side the most restrictive one wins (the camera's fitted line is
tighter than a DENM's whole-lane closure on the straight, the DENM is tighter before the camera
has seen the row), so a source can only ever shrink the drivable corridor.

Boundaries are in the net's Cartesian frame [m], ordered in the driving direction; ``side``
says which edge of the drivable area the polyline is: "right" (drivable to its left) or "left".
A bound may come out negative: the reference sample itself lies in the closed area.

Wire form: `to_dict` / `from_dict` (JSON-ready, SI units, ``version`` = :data:`MAP_WIRE_VERSION`
first); `encode` / `decode` give msgpack or JSON bytes for ``events/RUN/map/update``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .errors import MapError
from .polyline import project_on_polyline

MAP_WIRE_VERSION = 1
"""Version of the MapUpdate wire format."""

Side = Literal["left", "right"]
Source = Literal["camera", "denm"]


class MapUpdateError(MapError, ValueError):
    """A map update is malformed (mismatched arrays, unknown side or source, bad payload)."""


def _ro(values, name: str) -> np.ndarray:
    arr = np.array(values, dtype=np.float64, copy=True).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise MapUpdateError(f"LaneBoundary.{name} holds non-finite values")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class LaneBoundary:
    """One boundary polyline of the drivable area."""

    side: Side
    """"right": the drivable area lies to the left of the polyline; "left": to its right."""
    x: np.ndarray
    """[m], in driving order."""
    y: np.ndarray
    """[m]."""

    def __post_init__(self) -> None:
        if self.side not in ("left", "right"):
            raise MapUpdateError(f"LaneBoundary.side must be 'left' or 'right', got {self.side!r}")
        x, y = _ro(self.x, "x"), _ro(self.y, "y")
        if x.size != y.size or x.size < 2:
            raise MapUpdateError(
                f"LaneBoundary needs x and y of equal length >= 2, got {x.size} and {y.size}"
            )
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)


@dataclass(frozen=True, eq=False)
class MapUpdate:
    """A new version of the HD map's lane boundaries."""

    version: int
    """Map version, from 1, increasing over a run (0 is the prior map)."""
    source: Source
    """"camera" (bollard perception) or "denm" (a roadworks DENM)."""
    t: float
    """Simulation time the update was made [s]."""
    boundaries: tuple[LaneBoundary, ...]
    closed_lanes: tuple[str, ...] = ()
    """SUMO lane ids the update (partly) closes."""
    t_first_sight: float | None = None
    """Camera: when the first bollard of the row was detected [s]; DENM: when it was received."""
    wire_version: int = MAP_WIRE_VERSION

    def __post_init__(self) -> None:
        if self.source not in ("camera", "denm"):
            raise MapUpdateError(
                f"MapUpdate.source must be 'camera' or 'denm', got {self.source!r}"
            )
        if self.version < 1:
            raise MapUpdateError(f"MapUpdate.version must be >= 1, got {self.version}")
        object.__setattr__(self, "boundaries", tuple(self.boundaries))
        object.__setattr__(self, "closed_lanes", tuple(self.closed_lanes))

    # -- wire -----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "version": self.wire_version,
            "map_version": self.version,
            "source": self.source,
            "t": self.t,
            "t_first_sight": self.t_first_sight,
            "closed_lanes": list(self.closed_lanes),
            "boundaries": [
                {"side": b.side, "x": b.x.tolist(), "y": b.y.tolist()} for b in self.boundaries
            ],
        }

    @classmethod
    def from_dict(cls, d: dict) -> "MapUpdate":
        try:
            if d["version"] != MAP_WIRE_VERSION:
                raise MapUpdateError(
                    f"map update wire version {d['version']} is not {MAP_WIRE_VERSION}"
                )
            return cls(
                version=int(d["map_version"]),
                source=d["source"],
                t=float(d["t"]),
                t_first_sight=None if d["t_first_sight"] is None else float(d["t_first_sight"]),
                closed_lanes=tuple(d["closed_lanes"]),
                boundaries=tuple(LaneBoundary(b["side"], b["x"], b["y"]) for b in d["boundaries"]),
            )
        except (KeyError, TypeError) as exc:
            raise MapUpdateError(f"malformed map update: missing or bad field {exc}") from None

    def encode(self, codec: Literal["msgpack", "json"] = "msgpack") -> bytes:
        if codec == "json":
            return json.dumps(self.to_dict(), separators=(",", ":")).encode()
        import msgspec

        return msgspec.msgpack.encode(self.to_dict())

    @classmethod
    def decode(cls, payload: bytes, codec: Literal["msgpack", "json"] = "msgpack") -> "MapUpdate":
        try:
            if codec == "json":
                d = json.loads(payload)
            else:
                import msgspec

                d = msgspec.msgpack.decode(payload)
        except Exception as exc:
            raise MapUpdateError(f"map update does not decode as {codec}: {exc}") from None
        if not isinstance(d, dict):
            raise MapUpdateError("map update payload is not a map")
        return cls.from_dict(d)


def boundary_offsets(
    xs: np.ndarray, ys: np.ndarray, ss: np.ndarray, boundary: LaneBoundary
) -> np.ndarray:
    """Signed lateral offset [m] (positive left) of `boundary` at each vertex of the reference
    polyline (xs, ys) with arc lengths `ss`; NaN where the boundary does not reach.

    The boundary's vertices are projected onto the reference and their offsets interpolated
    linearly in s (exact for a boundary sampled finer than the reference's curvature changes).
    """
    sb, db = project_on_polyline(xs, ys, ss, boundary.x, boundary.y)
    inside = (sb > ss[0] + 1e-9) & (sb < ss[-1] - 1e-9)
    if inside.sum() < 2:
        # a boundary that covers the whole window still has its vertices beyond both ends
        if not (sb.min() <= ss[0] + 1e-9 and sb.max() >= ss[-1] - 1e-9):
            return np.full(ss.shape, np.nan)
    order = np.argsort(sb, kind="stable")
    sb, db = sb[order], db[order]
    keep = np.concatenate(([True], np.diff(sb) > 1e-9))
    sb, db = sb[keep], db[keep]
    if sb.size < 2:
        return np.full(ss.shape, np.nan)
    out = np.interp(ss, sb, db)
    out[(ss < sb[0] - 1e-9) | (ss > sb[-1] + 1e-9)] = np.nan
    return out


@dataclass
class MapState:
    """The ego's current map: the latest update of each source over the prior map."""

    version: int = 0
    """Current map version (0: the prior map)."""
    latest: dict[str, MapUpdate] = field(default_factory=dict)
    """Latest update per source."""
    history: list[MapUpdate] = field(default_factory=list)

    def apply(self, update: MapUpdate) -> None:
        if update.version <= self.version:
            raise MapUpdateError(
                f"map update version {update.version} is not newer than {self.version}"
            )
        self.version = update.version
        self.latest[update.source] = update
        self.history.append(update)

    def next_version(self) -> int:
        return self.version + 1

    def corridor(
        self,
        xs: np.ndarray,
        ys: np.ndarray,
        ss: np.ndarray,
        b_left: np.ndarray,
        b_right: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Corridor bounds (b_left, b_right) [m] at the reference samples under this map: the
        prior bounds, tightened by every boundary that reaches the sample."""
        bl = np.array(b_left, dtype=float, copy=True)
        br = np.array(b_right, dtype=float, copy=True)
        for upd in self.latest.values():
            for b in upd.boundaries:
                d = boundary_offsets(xs, ys, ss, b)
                ok = np.isfinite(d)
                if b.side == "right":
                    br[ok] = np.minimum(br[ok], -d[ok])
                else:
                    bl[ok] = np.minimum(bl[ok], d[ok])
        return bl, br


def closure_profile(
    s_row: np.ndarray,
    d_row: np.ndarray,
    d_outer_start: float,
    d_outer_end: float,
    taper_in: float,
    taper_out: float | None,
    ds: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Lateral profile (s, d) [m] of a right-side closure boundary in a road frame: from the
    road's outer edge `d_outer_start` at s_row[0] - taper_in, linearly in to the row's first
    point, along the row (s_row, d_row, increasing s), and out again to `d_outer_end` over
    `taper_out` metres (None: the boundary ends at the row's last point, the row's end not yet
    known), sampled every `ds` metres or finer."""
    s_row = np.asarray(s_row, dtype=float)
    d_row = np.asarray(d_row, dtype=float)
    knots_s = [s_row[0] - taper_in, *s_row]
    knots_d = [d_outer_start, *d_row]
    if taper_out is not None:
        knots_s.append(s_row[-1] + taper_out)
        knots_d.append(d_outer_end)
    ks, kd = np.asarray(knots_s), np.asarray(knots_d)
    n = max(int(math.ceil((ks[-1] - ks[0]) / ds)), 1)
    s = np.union1d(np.linspace(ks[0], ks[-1], n + 1), ks)
    return s, np.interp(s, ks, kd)
