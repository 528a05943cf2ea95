"""A SUMO road network as immutable lane geometry, a spatial index and a route-to-path builder.

:class:`RoadNetwork` reads a ``.net.xml`` once with sumolib (internal lanes and pedestrian
connections included), turns every lane into a frozen :class:`Lane` with shapely geometry, and
builds one ``STRtree`` over the lane polygons. :meth:`RoadNetwork.reference_path` turns a route
(a sequence of normal edge ids) into a :class:`~hdmap.refpath.ReferencePath` along lane
centrelines, with lane changes blended in where a connection leaves from another lane.

Lane choice along a route, for a vehicle class ``vclass``:

* start on the rightmost lane of the first edge that allows ``vclass``;
* for each pair of consecutive edges take the connection whose lanes (and the connection itself)
  allow ``vclass``, whose from-lane lies in the same run of adjacent allowed lanes as the current
  lane, and whose from-lane index is closest to the current lane's; ties go to the connection
  whose to-lane starts nearest to the from-lane's end (the straightest), then to the rightmost;
* if the from-lane is not the current lane, change lanes over the last
  ``min(lane_change_length, 0.8 * lane length)`` of the current edge, blending the two
  centrelines at equal fractions of their length with the smoothstep weight ``3u^2 - 2u^3``;
* follow the connection's internal (via) lanes through the junction, then the to-lane.

Corridor bounds per point: on a normal edge, the distances to the outer edges of the run of
adjacent lanes that allow ``vclass`` and contain the current lane (lane centres offset by
half-width sums, as SUMO lays lanes out); on junction-internal lanes half the lane width each side.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, Sequence

import numpy as np
import shapely
import sumolib
from numpy.typing import ArrayLike, NDArray
from shapely import LineString, Point, Polygon, STRtree
from sumolib.net.lane import SUMO_VEHICLE_CLASSES

from .errors import MapError, NetLoadError, PathError, RouteError
from .geometry import smoothstep
from .refpath import DEFAULT_MAX_CURVATURE, DEFAULT_SMOOTHING, ReferencePath

__all__ = ["Lane", "RoadNetwork"]

_BLEND_SPACING_FACTOR = 0.5
"""Lane-change blends are sampled every ``_BLEND_SPACING_FACTOR * ds`` [m]."""


@dataclass(frozen=True)
class Lane:
    """One SUMO lane (normal or junction-internal) with its geometry in net coordinates.

    Equality and hashing use the scalar fields only (not the geometry).
    """

    id: str
    """SUMO lane id, e.g. ``"e1_0"`` or ``":J3_2_0"``."""
    edge_id: str
    """Id of the lane's edge."""
    index: int
    """Lane index on its edge, 0 = rightmost."""
    width: float
    """Lane width [m]."""
    speed: float
    """Speed limit [m/s]."""
    allowed: frozenset[str]
    """SUMO vehicle classes allowed on the lane (empty for a closed lane)."""
    centerline: LineString = field(compare=False, repr=False)
    """Lane centreline [m], net coordinates, in driving direction."""
    polygon: Polygon = field(compare=False, repr=False)
    """Lane surface [m]: the centreline buffered by ``width / 2`` with flat caps (for a
    walking area, the area's outline)."""
    internal: bool
    """True for junction-internal lanes (internal, crossing and walking-area edges)."""
    function: str = "normal"
    """SUMO edge function: ``normal``, ``internal``, ``crossing`` or ``walkingarea``."""

    def allows(self, vclass: str) -> bool:
        """Whether vehicles of SUMO class ``vclass`` (e.g. ``"passenger"``) may use the lane."""
        return vclass in self.allowed

    @property
    def length(self) -> float:
        """Length of the centreline [m]."""
        return float(self.centerline.length)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return f"{type(exc).__name__}: {text}" if str(exc) else text


def _lane_from_sumo(lane: Any) -> Lane:
    edge = lane.getEdge()
    function = edge.getFunction() or "normal"
    shape = [(float(p[0]), float(p[1])) for p in lane.getShape()]
    if len(shape) == 1:
        shape = shape * 2
    line = LineString(shape)
    width = float(lane.getWidth())
    if function == "walkingarea" and len(shape) >= 3:
        polygon = shapely.make_valid(Polygon(shape))
        if not isinstance(polygon, Polygon):
            polygon = line.buffer(width / 2.0, cap_style="flat")
    else:
        polygon = line.buffer(width / 2.0, cap_style="flat")
    return Lane(
        id=lane.getID(),
        edge_id=edge.getID(),
        index=int(lane.getIndex()),
        width=width,
        speed=float(lane.getSpeed()),
        allowed=frozenset(lane.getPermissions()),
        centerline=line,
        polygon=polygon,
        internal=edge.getID().startswith(":"),
        function=function,
    )


# ---------------------------------------------------------------------- polyline helpers


def _cumlen(xy: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))))


def _interp_polyline(
    xy: NDArray[np.float64], cum: NDArray[np.float64], stations: NDArray[np.float64]
) -> NDArray[np.float64]:
    return np.column_stack((np.interp(stations, cum, xy[:, 0]), np.interp(stations, cum, xy[:, 1])))


# ---------------------------------------------------------------------- UTM fallback


_UTM_RE = re.compile(r"\+proj=utm\b")


def _utm_inverse(
    proj: str, x: NDArray[np.float64], y: NDArray[np.float64]
) -> tuple[NDArray, NDArray]:
    """Longitude, latitude [deg] of UTM coordinates [m] (WGS84 / GRS80), Krueger's n^3 series
    (about 1 mm within 3000 km of the central meridian). Used when pyproj is missing."""
    zone_m = re.search(r"\+zone=(\d+)", proj)
    if zone_m is None:
        raise MapError(f"UTM projection '{proj}' names no zone")
    zone = int(zone_m.group(1))
    south = "+south" in proj
    a, f = 6378137.0, 1.0 / 298.257223563
    if "GRS80" in proj:
        f = 1.0 / 298.257222101
    k0, e0, n0 = 0.9996, 500000.0, 10000000.0 if south else 0.0
    n = f / (2.0 - f)
    big_a = a / (1.0 + n) * (1.0 + n**2 / 4.0 + n**4 / 64.0)
    beta = (
        n / 2.0 - 2.0 * n**2 / 3.0 + 37.0 * n**3 / 96.0,
        n**2 / 48.0 + n**3 / 15.0,
        17.0 * n**3 / 480.0,
    )
    delta = (
        2.0 * n - 2.0 * n**2 / 3.0 - 2.0 * n**3,
        7.0 * n**2 / 3.0 - 8.0 * n**3 / 5.0,
        56.0 * n**3 / 15.0,
    )
    xi = (y - n0) / (k0 * big_a)
    eta = (x - e0) / (k0 * big_a)
    xi_p, eta_p = xi.copy(), eta.copy()
    for j, b in enumerate(beta, start=1):
        xi_p -= b * np.sin(2 * j * xi) * np.cosh(2 * j * eta)
        eta_p -= b * np.cos(2 * j * xi) * np.sinh(2 * j * eta)
    chi = np.arcsin(np.sin(xi_p) / np.cosh(eta_p))
    lat = chi.copy()
    for j, d in enumerate(delta, start=1):
        lat += d * np.sin(2 * j * chi)
    lon0 = math.radians(zone * 6.0 - 183.0)
    lon = lon0 + np.arctan2(np.sinh(eta_p), np.cos(xi_p))
    return np.degrees(lon), np.degrees(lat)


# ---------------------------------------------------------------------- the network


class RoadNetwork:
    """Immutable lane geometry of one SUMO network, with a spatial index built once.

    Build it with :meth:`from_file`. All coordinates are SUMO net coordinates [m].
    """

    def __init__(self, net: Any, source: str = "<memory>") -> None:
        """Wrap a sumolib ``Net`` read with ``withInternal=True``; prefer :meth:`from_file`.

        :param net: the sumolib network
        :param source: where it came from, for messages
        """
        self._net = net
        self._source = source
        lanes: dict[str, Lane] = {}
        for edge in net.getEdges(withInternal=True):
            for lane in edge.getLanes():
                lanes[lane.getID()] = _lane_from_sumo(lane)
        if not lanes:
            raise NetLoadError(f"cannot load SUMO network {source}: it holds no lanes")
        self._lanes = MappingProxyType(lanes)
        self._lane_list = tuple(lanes.values())
        self._tree = STRtree([ln.polygon for ln in self._lane_list])
        try:
            xmin, ymin, xmax, ymax = (float(v) for v in net.getBoundary())
        except (KeyError, ValueError, TypeError):  # no <location>: the lanes' extent
            xmin, ymin, xmax, ymax = (float(v) for v in shapely.total_bounds(self._tree.geometries))
        self._bounds = (xmin, ymin, xmax, ymax)

    def roundabouts(self) -> list[list[str]]:
        """Each roundabout of the net as its ring edge ids in driving order."""
        rings = []
        for rb in self._net.getRoundabouts():
            edges = set(rb.getEdges())
            start = sorted(edges)[0]
            order, cur = [start], start
            while True:
                nxt = [
                    e.getID() for e in self._net.getEdge(cur).getOutgoing() if e.getID() in edges
                ]
                if not nxt or nxt[0] == start or nxt[0] in order:
                    break
                order.append(nxt[0])
                cur = nxt[0]
            rings.append(order)
        return rings

    @classmethod
    def from_file(cls, path: str | Path) -> "RoadNetwork":
        """Read a SUMO ``.net.xml`` (or ``.net.xml.gz``).

        :param path: the network file
        :raises NetLoadError: the file is missing or does not parse (one-line message naming the
            path and the cause)
        """
        p = Path(path)
        if not p.is_file():
            cause = "no such file" if not p.exists() else "not a regular file"
            raise NetLoadError(f"cannot load SUMO network {p}: {cause}")
        try:
            net = sumolib.net.readNet(str(p), withInternal=True, withPedestrianConnections=True)
        except Exception as exc:  # sumolib raises whatever its parser raises
            raise NetLoadError(f"cannot load SUMO network {p}: {_one_line(exc)}") from exc
        return cls(net, str(p))

    # ------------------------------------------------------------------ queries

    @property
    def lanes(self) -> Mapping[str, Lane]:
        """Every lane by id, normal and junction-internal (read-only mapping)."""
        return self._lanes

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """xmin, ymin, xmax, ymax of the network [m] (SUMO's ``convBoundary``)."""
        return self._bounds

    @property
    def source(self) -> str:
        """The file the network was read from."""
        return self._source

    def edge_lanes(self, edge_id: str) -> tuple[Lane, ...]:
        """The lanes of an edge, rightmost first.

        :raises RouteError: unknown edge
        """
        if not self._net.hasEdge(edge_id):
            raise RouteError(f"unknown edge '{edge_id}'")
        return tuple(self._lanes[ln.getID()] for ln in self._net.getEdge(edge_id).getLanes())

    def route_outline(self, edges: Sequence[str]) -> shapely.Geometry:
        """The surface a vehicle on the route `edges` drives over: the surfaces of the edges'
        lanes, and at both ends of each edge the junction (SUMO's junction shape, where it has
        three or more points) with its internal lanes. One shapely geometry, net coordinates.

        :raises RouteError: an unknown edge
        """
        parts: list = []
        nodes: dict[str, Any] = {}
        for edge_id in edges:
            parts += [ln.polygon for ln in self.edge_lanes(edge_id)]
            edge = self._net.getEdge(edge_id)
            for node in (edge.getFromNode(), edge.getToNode()):
                nodes[node.getID()] = node
        for node_id in sorted(nodes):
            node = nodes[node_id]
            shape = node.getShape()
            if len(shape) >= 3:
                parts.append(Polygon([(float(p[0]), float(p[1])) for p in shape]).buffer(0))
            parts += [self._lanes[i].polygon for i in node.getInternal() if i in self._lanes]
        return shapely.union_all(parts)

    def lanes_near(self, x: float, y: float, radius: float) -> list[Lane]:
        """Lanes whose surface comes within ``radius`` of a point, nearest first.

        :param x: x [m]
        :param y: y [m]
        :param radius: search radius [m], >= 0 (0: the lanes under the point)
        """
        if not radius >= 0:
            raise ValueError(f"radius must be a non-negative length [m], got {radius}")
        pt = Point(float(x), float(y))
        idx = self._tree.query(pt, predicate="dwithin", distance=float(radius))
        if idx.size == 0:
            return []
        dist = shapely.distance(self._tree.geometries.take(idx), pt)
        order = sorted(range(idx.size), key=lambda k: (dist[k], self._lane_list[idx[k]].id))
        return [self._lane_list[idx[k]] for k in order]

    def lonlat(self, x: ArrayLike, y: ArrayLike) -> tuple[Any, Any]:
        """Geographic coordinates of net coordinates, by the network's projection.

        Uses sumolib's ``convertXY2LonLat`` (pyproj) when pyproj is installed; without it, UTM
        projections are inverted here (Krueger series, ~1 mm) and any other raises.

        :param x: x [m], scalar or array
        :param y: y [m]
        :return: longitude, latitude [deg] (floats for scalar input, else arrays)
        :raises MapError: the network has no projection, or pyproj is needed and missing
        """
        if not self._net.hasGeoProj():
            raise MapError(f"network {self._source} has no geo-projection (projParameter '!')")
        scalar = np.ndim(x) == 0 and np.ndim(y) == 0
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if getattr(sumolib.net, "HAVE_PYPROJ", False):
            lon, lat = self._net.convertXY2LonLat(np.array(xa), np.array(ya))  # it shifts in place
            lon, lat = np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)
        else:
            proj = str(getattr(self._net, "_location", {}).get("projParameter", ""))
            if not _UTM_RE.search(proj):
                raise MapError(
                    f"network {self._source} uses projection '{proj}', which needs "
                    "pyproj (not installed)"
                )
            x_off, y_off = self._net.getLocationOffset()
            lon, lat = _utm_inverse(proj, xa - x_off, ya - y_off)
        if scalar:
            return float(lon), float(lat)
        return lon, lat

    # ------------------------------------------------------------------ routes

    def reference_path(
        self,
        edges: Sequence[str],
        vclass: str = "passenger",
        ds: float = 0.5,
        lane_change_length: float = 40.0,
        smoothing: float = DEFAULT_SMOOTHING,
        max_curvature: float | None = DEFAULT_MAX_CURVATURE,
    ) -> ReferencePath:
        """Reference path along a route, on lanes that allow ``vclass`` (see the module
        docstring for the lane choice and the corridor bounds).

        :param edges: normal edge ids in driving order
        :param vclass: SUMO vehicle class
        :param ds: spline knot spacing [m]
        :param lane_change_length: length of a lane change [m], at most 0.8 of the lane
        :param smoothing: smoothing length scale [m] (:meth:`ReferencePath.from_points`)
        :param max_curvature: the sharpest curvature the vehicle can drive [1/m] (its minimum
            turning radius inverted; default: the default passenger car's); where the route
            bends more sharply (tight junction turns of OSM nets), the path is smoothed harder
            there, within the corridor; None: no cap
        :raises RouteError: empty route, unknown or junction-internal edge, unknown vClass, an
            edge with no lane for ``vclass``, consecutive edges without a connection for it
        """
        route = [str(e) for e in edges]
        if not route:
            raise RouteError("empty route: give at least one edge")
        if vclass not in SUMO_VEHICLE_CLASSES:
            raise RouteError(f"unknown vClass '{vclass}'")
        if not (math.isfinite(ds) and ds > 0):
            raise PathError(f"ds must be a positive length [m], got {ds}")
        if not (math.isfinite(lane_change_length) and lane_change_length >= 0):
            raise PathError(
                f"lane_change_length must be a non-negative length [m], got {lane_change_length}"
            )
        sumo_edges = []
        for e in route:
            if not self._net.hasEdge(e):
                raise RouteError(f"unknown edge '{e}'")
            if e.startswith(":"):
                raise RouteError(f"edge '{e}' is junction-internal; give normal edges only")
            sumo_edges.append(self._net.getEdge(e))
        conns = []
        for a, b in zip(sumo_edges, sumo_edges[1:]):
            usable = [
                c
                for c in a.getOutgoing().get(b, ())
                if c.allows(vclass)
                and c.getFromLane().allows(vclass)
                and c.getToLane().allows(vclass)
            ]
            if not usable:
                raise RouteError(
                    f"edge '{a.getID()}' has no connection to edge '{b.getID()}' "
                    f"for vClass '{vclass}'"
                )
            conns.append(usable)

        first = [ln for ln in sumo_edges[0].getLanes() if ln.allows(vclass)]
        if not first:
            raise RouteError(f"edge '{route[0]}' has no lane that allows vClass '{vclass}'")
        cur = first[0]
        builder = _PathBuilder(vclass, ds, lane_change_length)
        for i, edge in enumerate(sumo_edges):
            if i == len(sumo_edges) - 1:
                builder.add_lane(cur)
                break
            conn = _choose_connection(conns[i], cur, vclass)
            if conn is None:
                raise RouteError(
                    f"edge '{edge.getID()}' has no connection to edge "
                    f"'{sumo_edges[i + 1].getID()}' for vClass '{vclass}' that can "
                    f"be reached from lane '{cur.getID()}'"
                )
            target = conn.getFromLane()
            if target is cur:
                builder.add_lane(cur)
            else:
                builder.add_lane_change(cur, target)
            via = conn.getViaLaneID()
            while via:
                via_lane = self._net.getLane(via)
                builder.add_internal(via_lane)
                out = via_lane.getOutgoing()
                via = out[0].getViaLaneID() if out else ""
            cur = conn.getToLane()
        return builder.build(tuple(route), smoothing, max_curvature)

    def __repr__(self) -> str:
        return f"RoadNetwork({self._source!r}, lanes={len(self._lanes)})"


def _allowed_run(lane: Any, vclass: str) -> tuple[int, int]:
    """Index range [lo, hi] of the adjacent lanes that allow ``vclass`` around ``lane``."""
    lanes = lane.getEdge().getLanes()
    lo = hi = lane.getIndex()
    while lo - 1 >= 0 and lanes[lo - 1].allows(vclass):
        lo -= 1
    while hi + 1 < len(lanes) and lanes[hi + 1].allows(vclass):
        hi += 1
    return lo, hi


def _choose_connection(candidates: Sequence[Any], cur: Any, vclass: str) -> Any | None:
    lo, hi = _allowed_run(cur, vclass)
    reachable = [c for c in candidates if lo <= c.getFromLane().getIndex() <= hi]
    if not reachable:
        return None

    def key(c: Any) -> tuple[int, float, int]:
        end = c.getFromLane().getShape()[-1]
        start = c.getToLane().getShape()[0]
        gap = math.hypot(end[0] - start[0], end[1] - start[1])
        return (
            abs(c.getFromLane().getIndex() - cur.getIndex()),
            round(gap, 3),
            c.getToLane().getIndex(),
        )

    return min(reachable, key=key)


def _lane_offsets(edge: Any) -> NDArray[np.float64]:
    """Lateral offset of each lane centre from lane 0's centre [m], left positive."""
    widths = np.array([ln.getWidth() for ln in edge.getLanes()], dtype=float)
    return np.concatenate(([0.0], np.cumsum(0.5 * (widths[:-1] + widths[1:]))))


class _PathBuilder:
    """Collects route points with their per-point attributes, then fits the path."""

    def __init__(self, vclass: str, ds: float, lc_length: float) -> None:
        self._vclass = vclass
        self._ds = ds
        self._lc_length = lc_length
        self._xy: list[NDArray[np.float64]] = []
        self._bl: list[NDArray[np.float64]] = []
        self._br: list[NDArray[np.float64]] = []
        self._v: list[NDArray[np.float64]] = []
        self._lane_ids: list[str] = []
        self._edge_ids: list[str] = []
        self._pieces: list[NDArray[np.intp]] = []

    def _corridor(self, lane: Any) -> tuple[float, float]:
        """Distances [m] from ``lane``'s centre to the left and right corridor edges."""
        edge = lane.getEdge()
        widths = [ln.getWidth() for ln in edge.getLanes()]
        off = _lane_offsets(edge)
        lo, hi = _allowed_run(lane, self._vclass)
        c = lane.getIndex()
        left = off[hi] + 0.5 * widths[hi] - off[c]
        right = off[c] - (off[lo] - 0.5 * widths[lo])
        return float(left), float(right)

    def _append(
        self,
        xy: NDArray[np.float64],
        bl: ArrayLike,
        br: ArrayLike,
        v: ArrayLike,
        lane_ids: Sequence[str],
        edge_ids: Sequence[str],
    ) -> None:
        n = xy.shape[0]
        self._xy.append(xy)
        self._bl.append(np.broadcast_to(np.asarray(bl, dtype=float), (n,)))
        self._br.append(np.broadcast_to(np.asarray(br, dtype=float), (n,)))
        self._v.append(np.broadcast_to(np.asarray(v, dtype=float), (n,)))
        self._lane_ids.extend(lane_ids)
        self._edge_ids.extend(edge_ids)
        self._pieces.append(np.full(n, len(self._pieces), dtype=np.intp))

    def add_lane(self, lane: Any) -> None:
        xy = np.asarray(lane.getShape(), dtype=float)[:, :2]
        left, right = self._corridor(lane)
        n = xy.shape[0]
        self._append(
            xy, left, right, lane.getSpeed(), [lane.getID()] * n, [lane.getEdge().getID()] * n
        )

    def add_internal(self, lane: Any) -> None:
        xy = np.asarray(lane.getShape(), dtype=float)[:, :2]
        half = 0.5 * lane.getWidth()
        n = xy.shape[0]
        self._append(
            xy, half, half, lane.getSpeed(), [lane.getID()] * n, [lane.getEdge().getID()] * n
        )

    def add_lane_change(self, cur: Any, tgt: Any) -> None:
        """Follow ``cur``, then blend onto ``tgt`` over the end of the edge (smoothstep)."""
        a = np.asarray(cur.getShape(), dtype=float)[:, :2]
        b = np.asarray(tgt.getShape(), dtype=float)[:, :2]
        ca, cb = _cumlen(a), _cumlen(b)
        la, lb = float(ca[-1]), float(cb[-1])
        blend = min(self._lc_length, 0.8 * la)
        f0 = 1.0 - blend / la if la > 0 else 0.0
        # current lane up to the blend start (its vertices), then the blend, densely
        pre = a[ca < f0 * la]
        n_b = max(int(math.ceil(blend / (_BLEND_SPACING_FACTOR * self._ds))), 8)
        frac = np.linspace(f0, 1.0, n_b + 1)
        w = smoothstep((frac - f0) / (1.0 - f0)) if f0 < 1.0 else np.ones_like(frac)
        pa = _interp_polyline(a, ca, frac * la)
        pb = _interp_polyline(b, cb, frac * lb)
        mix = (1.0 - w)[:, None] * pa + w[:, None] * pb
        xy = np.concatenate((pre, mix))
        w_all = np.concatenate((np.zeros(pre.shape[0]), w))

        left, right = self._corridor(cur)
        off = _lane_offsets(cur.getEdge())
        shift = w_all * (off[tgt.getIndex()] - off[cur.getIndex()])
        on_tgt = w_all >= 0.5
        speed = np.where(on_tgt, tgt.getSpeed(), cur.getSpeed())
        lane_ids = [tgt.getID() if t else cur.getID() for t in on_tgt]
        self._append(
            xy, left - shift, right + shift, speed, lane_ids, [cur.getEdge().getID()] * xy.shape[0]
        )

    def build(
        self, route: tuple[str, ...], smoothing: float, max_curvature: float | None = None
    ) -> ReferencePath:
        xy = np.concatenate(self._xy)
        return ReferencePath._fit(
            xy[:, 0],
            xy[:, 1],
            np.concatenate(self._bl),
            np.concatenate(self._br),
            np.concatenate(self._v),
            self._lane_ids,
            self._edge_ids,
            np.concatenate(self._pieces),
            route,
            smoothing,
            self._ds,
            max_curvature,
        )
