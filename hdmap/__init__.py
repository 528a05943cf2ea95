"""Lane geometry from a SUMO network: lanes, boundaries, reference paths, Frenet frames.

The names below are imported on first use (PEP 562): `hdmap.errors` alone, which the CLI needs
to turn a map error into a message, then costs nothing of scipy's import (about 1.4 s).
"""

from __future__ import annotations

from importlib import import_module

from .errors import MapError, NetLoadError, PathError, RouteError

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

_LAZY = {
    "Lane": "network",
    "RoadNetwork": "network",
    "LaneSpan": "refpath",
    "ReferencePath": "refpath",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'hdmap' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
