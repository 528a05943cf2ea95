"""Lane geometry from a SUMO network: lanes, boundaries, reference paths, Frenet frames."""

from .errors import MapError, NetLoadError, PathError, RouteError
from .network import Lane, RoadNetwork
from .refpath import LaneSpan, ReferencePath

__all__ = [
    "Lane",
    "LaneSpan",
    "MapError",
    "NetLoadError",
    "PathError",
    "ReferencePath",
    "RoadNetwork",
    "RouteError",
]
