"""Routes a user can give for an ego on their own network: an edge list, a route file, a
shortest path from A to B (via C), or a seeded random route; each checked against the net for
the ego's vehicle class, with one-line errors that name what is wrong."""

from __future__ import annotations

import difflib
import gzip
import math
import random
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Sequence

import sumolib

from .errors import ScenarioError


class RouteInputError(ScenarioError):
    """A user's net or route is unusable: missing or unparsable net or route file, unknown
    edge, edge the ego's vClass may not use, disconnected route (the CLI: one line, exit 2)."""


ROUTE_FILE_SUFFIXES = (".xml", ".xml.gz")


def read_sumo_net(path: Path) -> Any:
    """The sumolib net of `path` (.net.xml or .net.xml.gz), normal edges and connections only.

    :raises RouteInputError: missing or unparsable file (one line naming it and the cause)
    """
    p = Path(path)
    if not p.is_file():
        raise RouteInputError(f"net file '{p}' does not exist")
    try:
        net = sumolib.net.readNet(str(p), withInternal=False)
    except Exception as exc:  # noqa: BLE001 - sumolib raises whatever its SAX parser raises
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise RouteInputError(f"net file '{p}' does not parse: {text}") from None
    net._cosim_name = f"net '{p.name}'"  # for messages (net_name)
    return net


def looks_like_file(text: str) -> bool:
    """Whether a `--route` value names a route file rather than an edge list (an edge list
    with commas is never tried as a file name: OSM routes exceed the OS's name limit)."""
    if text.endswith(ROUTE_FILE_SUFFIXES):
        return True
    if "," in text:
        return False
    try:
        return Path(text).is_file()
    except OSError:  # e.g. ENAMETOOLONG
        return False


def _open_xml(path: Path):
    return gzip.open(path, "rb") if path.suffix == ".gz" else path.open("rb")


def route_from_file(path: Path) -> tuple[str, ...] | tuple[str, str, tuple[str, ...]]:
    """The first `<route edges=...>` of a SUMO route file (plain or .gz) as edge ids, or the
    first `<trip from= to= [via=]>` as ("from", "to", via) for :func:`shortest_route`.

    :raises RouteInputError: missing, unparsable, or neither a route nor a trip in it
    """
    p = Path(path)
    if not p.is_file():
        raise RouteInputError(f"route file '{p}' does not exist")
    try:
        with _open_xml(p) as fh:
            root = ET.parse(fh).getroot()
    except (ET.ParseError, OSError, EOFError) as exc:
        raise RouteInputError(f"route file '{p}' does not parse: {exc}") from None
    for el in root.iter("route"):
        if el.get("edges", "").strip():
            return tuple(el.get("edges").split())
    for el in root.iter("trip"):
        if el.get("from") and el.get("to"):
            return (el.get("from"), el.get("to"), tuple(el.get("via", "").split()))
    raise RouteInputError(f"route file '{p}' holds no <route edges=...> and no <trip from= to=>")


def parse_edge_list(text: str) -> tuple[str, ...]:
    """`EDGE,EDGE,...` (spaces also separate) as edge ids.

    :raises RouteInputError: no edge id in it
    """
    edges = tuple(e for e in text.replace(",", " ").split() if e)
    if not edges:
        raise RouteInputError("--route needs at least one edge id")
    return edges


def _closest(net: Any, edge: str) -> str:
    ids = [e.getID() for e in net.getEdges()]
    near = difflib.get_close_matches(edge, ids, n=3, cutoff=0.5)
    return f" (closest: {', '.join(near)})" if near else ""


def _edge(net: Any, edge: str) -> Any:
    if not net.hasEdge(edge):
        raise RouteInputError(f"unknown edge '{edge}' in {net_name(net)}{_closest(net, edge)}")
    return net.getEdge(edge)


def net_name(net: Any) -> str:
    """A short label of a sumolib net for messages."""
    return getattr(net, "_cosim_name", "the net")


def _allows(edge: Any, vclass: str) -> bool:
    return any(ln.allows(vclass) for ln in edge.getLanes())


def _connected(a: Any, b: Any, vclass: str) -> bool:
    return any(
        c.getFromLane().allows(vclass) and c.getToLane().allows(vclass)
        for c in a.getOutgoing().get(b, ())
    )


def check_route(net: Any, edges: Sequence[str], vclass: str = "passenger") -> None:
    """Check a route edge by edge for `vclass`.

    :raises RouteInputError: the first unknown edge (with the closest ids), the first edge with
        no lane for `vclass`, or the first pair of consecutive edges with no connection for it
    """
    objs = [_edge(net, e) for e in edges]
    for e in objs:
        if not _allows(e, vclass):
            raise RouteInputError(f"edge '{e.getID()}' has no lane that vClass '{vclass}' may use")
    for i, (a, b) in enumerate(zip(objs, objs[1:])):
        if not _connected(a, b, vclass):
            raise RouteInputError(
                f"route is not connected: no connection for vClass '{vclass}' from edge "
                f"'{a.getID()}' to edge '{b.getID()}' (route edges {i + 1} and {i + 2})"
            )


def shortest_route(
    net: Any, start: str, end: str, via: Sequence[str] = (), vclass: str = "passenger"
) -> tuple[str, ...]:
    """Shortest path (by travel time, sumolib's Dijkstra) for `vclass` from `start` through each
    `via` to `end`, as normal edge ids.

    :raises RouteInputError: an unknown or forbidden edge, or no path between two of them
    """
    stops = [_edge(net, e) for e in (start, *via, end)]
    for e in stops:
        if not _allows(e, vclass):
            raise RouteInputError(f"edge '{e.getID()}' has no lane that vClass '{vclass}' may use")
    route: list[str] = [stops[0].getID()]
    for a, b in zip(stops, stops[1:]):
        if a is b:
            continue
        path, _cost = net.getShortestPath(a, b, vClass=vclass)
        if not path:
            raise RouteInputError(
                f"no path for vClass '{vclass}' from edge '{a.getID()}' to edge '{b.getID()}'"
            )
        route.extend(e.getID() for e in path[1:])
    return tuple(route)


def _has_turnaround(path: Sequence[Any]) -> bool:
    """Whether the path turns back onto the edge it came along (A -> -A)."""
    return any(
        b.getFromNode() is a.getToNode() and b.getToNode() is a.getFromNode()
        for a, b in zip(path, path[1:])
    )


def route_length(net: Any, edges: Sequence[str]) -> float:
    """Sum of the edges' lengths [m] (junctions left out)."""
    return float(sum(net.getEdge(e).getLength() for e in edges))


def random_route(
    net: Any,
    seed: int,
    length: float = 500.0,
    vclass: str = "passenger",
    tries: int = 400,
) -> tuple[str, ...]:
    """A seeded route for `vclass` at least `length` [m] long (or the longest found in `tries`
    draws when the net has none that long), between edges drawn uniformly from those `vclass`
    may use, shortest path, no U-turn; a pure function of (net, seed, length, vclass).

    :raises RouteInputError: the net has no edge for `vclass`, or no two connected ones
    """
    if not (math.isfinite(length) and length > 0):
        raise RouteInputError(f"--random-route length must be > 0 m, got {length}")
    edges = sorted(
        (e for e in net.getEdges() if e.getFunction() == "" and _allows(e, vclass)),
        key=lambda e: e.getID(),
    )
    if not edges:
        raise RouteInputError(f"{net_name(net)} has no edge that vClass '{vclass}' may use")
    rng = random.Random(seed)
    best: tuple[float, tuple[str, ...]] = (-1.0, ())
    for _ in range(tries):
        a, b = rng.choice(edges), rng.choice(edges)
        if a is b:
            continue
        path, _cost = net.getShortestPath(a, b, vClass=vclass)
        if not path or _has_turnaround(path):
            continue
        ids = tuple(e.getID() for e in path)
        total = route_length(net, ids)
        if total >= length:
            return ids
        if total > best[0]:
            best = (total, ids)
    if not best[1]:
        raise RouteInputError(f"{net_name(net)} has no two connected edges for vClass '{vclass}'")
    return best[1]
