"""Typed errors of the map layer. The CLI turns them into one-line messages."""


class MapError(Exception):
    """Base class of every error the map layer raises."""


class NetLoadError(MapError):
    """A SUMO network file does not exist or does not parse."""


class RouteError(MapError):
    """A route names an unknown edge, or two consecutive edges are not connected."""


class PathError(MapError, ValueError):
    """A polyline or an argument cannot make or query a reference path.

    Raised for too few distinct points, non-finite coordinates, per-point arrays whose length
    does not match the points, or a non-positive sample spacing. It is also a ``ValueError``.
    """
