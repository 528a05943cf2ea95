"""Planner registry: name -> factory. `cosim run` and `cosim planner serve` look planners up here."""

from __future__ import annotations

from typing import Callable

from .base import Planner
from .lane_follow import LaneFollowPlanner
from .platoon import PlatoonFollowerPlanner, PlatoonLeaderPlanner


class UnknownPlannerError(KeyError):
    """No planner is registered under that name."""

    def __str__(self) -> str:
        return self.args[0]


_REGISTRY: dict[str, Callable[[], Planner]] = {
    "lane-follow": LaneFollowPlanner,
    "platoon-leader": PlatoonLeaderPlanner,
    "platoon-follower": PlatoonFollowerPlanner,
}


def planner_names() -> list[str]:
    return sorted(_REGISTRY)


def make_planner(name: str) -> Planner:
    """A new planner instance registered under `name`."""
    try:
        factory = _REGISTRY[name]
    except KeyError:
        raise UnknownPlannerError(
            f"unknown planner '{name}'; valid planners: {', '.join(planner_names())}") from None
    return factory()
