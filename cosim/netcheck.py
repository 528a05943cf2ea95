"""`cosim nets check NET`: what the co-simulator will use of a SUMO network and what is wrong
with it, read the way a run reads it (sumolib, then `hdmap.RoadNetwork`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .routes import RouteInputError, read_sumo_net


@dataclass
class NetReport:
    """The figures `cosim nets check` prints; `problems` make the net unusable, `warnings`
    do not."""

    path: str
    edges: int = 0
    """Normal edges."""
    passenger_edges: int = 0
    passenger_lanes: int = 0
    pedestrian_edges: int = 0
    pedestrian_lanes: int = 0
    sidewalk_edges: int = 0
    """Normal edges with a pedestrian-only lane next to lanes for vehicles."""
    crossings: int = 0
    walking_areas: int = 0
    internal_lanes: int = 0
    traffic_lights: int = 0
    roundabouts: int = 0
    projection: str = "none"
    lefthand: bool = False
    passenger_length: float = 0.0
    """Total length of the passenger edges [m]."""
    connected_edges: int = 0
    """Passenger edges in the largest set that passenger cars can drive between both ways."""
    lane_surfaces: dict[str, int] = field(default_factory=dict)
    """Lane surfaces by geometry type as hdmap builds them (Polygon, MultiPolygon, empty)."""
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def usable(self) -> bool:
        """Whether one ego can run on the net."""
        return not self.problems

    def lines(self) -> list[str]:
        """The report as text lines."""
        surf = ", ".join(f"{n} {k}" for k, n in sorted(self.lane_surfaces.items()))
        out = [
            f"net: {self.path}",
            f"edges: {self.edges} normal, {self.internal_lanes} junction-internal lanes",
            f"passenger cars: {self.passenger_edges} edges, {self.passenger_lanes} lanes, "
            f"{self.passenger_length / 1000:.2f} km ({self.connected_edges} in the largest set "
            "that can all reach each other)",
            f"pedestrians: {self.pedestrian_edges} edges, {self.pedestrian_lanes} lanes "
            f"({self.sidewalk_edges} with sidewalks), {self.crossings} crossings, "
            f"{self.walking_areas} walking areas",
            f"traffic lights: {self.traffic_lights}; roundabouts: {self.roundabouts}",
            f"projection: {self.projection}; {'left' if self.lefthand else 'right'}-hand traffic",
            f"lane surfaces: {surf or '-'}",
        ]
        out += [f"warning: {w}" for w in self.warnings]
        out += [f"problem: {p}" for p in self.problems]
        out.append("usable: yes" if self.usable else "usable: no")
        return out


def check_net(path: Path) -> NetReport:
    """Read `path` and report on it.

    :raises RouteInputError: the file is missing or does not parse
    """
    from hdmap.errors import MapError
    from hdmap.network import RoadNetwork

    net = read_sumo_net(Path(path))
    rep = NetReport(path=str(path))
    normal = [e for e in net.getEdges() if e.getFunction() == ""]
    rep.edges = len(normal)
    for e in normal:
        lanes = e.getLanes()
        car = [ln for ln in lanes if ln.allows("passenger")]
        ped = [ln for ln in lanes if ln.allows("pedestrian")]
        if car:
            rep.passenger_edges += 1
            rep.passenger_lanes += len(car)
            rep.passenger_length += e.getLength()
        if ped:
            rep.pedestrian_edges += 1
            rep.pedestrian_lanes += len(ped)
            if any(not ln.allows("passenger") for ln in ped) and len(lanes) > len(ped):
                rep.sidewalk_edges += 1
    rep.traffic_lights = len(net.getTrafficLights())
    rep.roundabouts = len(net.getRoundabouts())
    rep.lefthand = bool(getattr(net, "_lefthand", False)) or _lefthand_flag(Path(path))
    proj = str(getattr(net, "_location", {}).get("projParameter", "!"))
    rep.projection = proj if net.hasGeoProj() else "none (plain x/y)"
    if rep.passenger_edges == 0:
        rep.problems.append("no edge that passenger cars may use: no ego can drive here")
    else:
        # information, not a fault: one-way entries and exits are outside the largest set
        rep.connected_edges = _largest_strong_component(net, "passenger")
    try:
        road = RoadNetwork.from_file(path)
    except MapError as exc:
        rep.problems.append(str(exc))
        return rep
    for lane in road.lanes.values():
        kind = "empty" if lane.polygon.is_empty else lane.polygon.geom_type
        rep.lane_surfaces[kind] = rep.lane_surfaces.get(kind, 0) + 1
        if lane.internal:
            rep.internal_lanes += 1
        if lane.function == "crossing":
            rep.crossings += 1
        elif lane.function == "walkingarea":
            rep.walking_areas += 1
    odd = {k: n for k, n in rep.lane_surfaces.items() if k != "Polygon"}
    if odd:
        rep.warnings.append(
            "lane shapes that are not one polygon ("
            + ", ".join(f"{n} {k}" for k, n in sorted(odd.items()))
            + "): drawn part by part, used as they are for clearances"
        )
    if rep.passenger_edges and not net.getTrafficLights() and rep.edges > 50:
        rep.warnings.append("no traffic lights on a large net (intended?)")
    return rep


def _largest_strong_component(net, vclass: str) -> int:
    """Size of the largest strongly connected set of the normal edges `vclass` may use, over
    the connections it may use (Kosaraju, iterative)."""
    edges = [
        e
        for e in net.getEdges()
        if e.getFunction() == "" and any(ln.allows(vclass) for ln in e.getLanes())
    ]
    ids = {e.getID() for e in edges}
    succ: dict[str, list[str]] = {e.getID(): [] for e in edges}
    pred: dict[str, list[str]] = {e.getID(): [] for e in edges}
    for e in edges:
        for to, conns in e.getOutgoing().items():
            tid = to.getID()
            if tid in ids and any(
                c.getFromLane().allows(vclass) and c.getToLane().allows(vclass) for c in conns
            ):
                succ[e.getID()].append(tid)
                pred[tid].append(e.getID())
    order: list[str] = []
    seen: set[str] = set()
    for root in succ:
        if root in seen:
            continue
        seen.add(root)
        stack = [(root, iter(succ[root]))]
        while stack:
            node, it = stack[-1]
            nxt = next((n for n in it if n not in seen), None)
            if nxt is None:
                stack.pop()
                order.append(node)
            else:
                seen.add(nxt)
                stack.append((nxt, iter(succ[nxt])))
    best, done = 0, set()
    for root in reversed(order):
        if root in done:
            continue
        size, todo = 0, [root]
        done.add(root)
        while todo:
            node = todo.pop()
            size += 1
            for n in pred[node]:
                if n not in done:
                    done.add(n)
                    todo.append(n)
        best = max(best, size)
    return best


def _lefthand_flag(path: Path) -> bool:
    """Whether the net's root element says lefthand="true" (read from its first kilobytes)."""
    import gzip

    opener = gzip.open if path.suffix == ".gz" else open
    try:
        with opener(path, "rb") as fh:
            head = fh.read(4096).decode("utf-8", "replace")
    except OSError:
        return False
    return 'lefthand="true"' in head or 'lefthand="1"' in head


__all__ = ["NetReport", "RouteInputError", "check_net"]
