"""Planner registry: name -> factory. `cosim run` and `cosim planner serve` look planners up here.

A planner takes options that set fields of its settings dataclasses, e.g. `time_gap = 2.0`
for the platoon planners or `solver = "fatrop"` for `ca-mpc`. `check_planner_options` types
raw values (TOML, command-line text) by those fields with `planners.options` and rejects unknown
names and bad values; every factory gets the typed options.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Mapping

from .base import Planner
from .errors import PlannerError, PlannerOptionError, UnknownOptionError, UnknownPlannerError
from .lane_follow import LaneFollowPlanner, LaneFollowSettings
from .mpcc_settings import MpccSettings
from .options import convert_options, settings_instances
from .platoon import PlatoonFollowerPlanner, PlatoonLeaderPlanner, PlatoonSettings
from .roadworks_mpc import DynamicLaneSettings, RoadworksMpcPlanner

__all__ = [
    "PlannerError",
    "PlannerOptionError",
    "UnknownOptionError",
    "UnknownPlannerError",
    "check_planner_options",
    "make_planner",
    "planner_names",
    "planner_options",
]


def _lane_follow(options):
    (lane,), left = settings_instances("lane-follow", options, LaneFollowSettings)
    return LaneFollowPlanner(lane), left


def _roadworks_mpc(options):
    (lane,), left = settings_instances("roadworks-mpc", options, DynamicLaneSettings)
    return RoadworksMpcPlanner(lane), left


def _platoon(name: str, cls):
    def make(options):
        (platoon, lane), left = settings_instances(
            name, options, PlatoonSettings, LaneFollowSettings
        )
        return cls(platoon, lane), left

    return make


def _mpcc(options):
    """EXP8's MPCC (CasADi imported on first use)."""
    from .mpcc import MpccPlanner

    (settings,), left = settings_instances("mpcc", options, MpccSettings)
    return MpccPlanner(settings), left


_REGISTRY: dict[str, tuple[Callable, tuple[type, ...]]] = {
    "mpcc": (_mpcc, (MpccSettings,)),
    "lane-follow": (_lane_follow, (LaneFollowSettings,)),
    "platoon-leader": (
        _platoon("platoon-leader", PlatoonLeaderPlanner),
        (PlatoonSettings, LaneFollowSettings),
    ),
    "platoon-follower": (
        _platoon("platoon-follower", PlatoonFollowerPlanner),
        (PlatoonSettings, LaneFollowSettings),
    ),
    "roadworks-mpc": (_roadworks_mpc, (DynamicLaneSettings,)),
}


def _ca_mpc(options):
    from .ca_mpc.options import ca_mpc_settings
    from .ca_mpc.planner import CaMpcPlanner

    settings, weights, left = ca_mpc_settings(options, "ca-mpc")
    return CaMpcPlanner(settings, weights), left


def _t_mpc(options):
    from .ca_mpc.options import ca_mpc_settings
    from .ca_mpc.settings import TMpcSettings
    from .ca_mpc.tmpc import TMpcPlanner

    (tmpc,), rest = settings_instances("t-mpc", options, TMpcSettings)
    settings, weights, left = ca_mpc_settings(rest, "t-mpc")
    return TMpcPlanner(settings, weights, tmpc), left


def _exp1_classes(tmpc: bool) -> tuple[type, ...]:
    from .ca_mpc.options import FileOptions
    from .ca_mpc.settings import CaMpcSettings, CaMpcWeights, TMpcSettings

    return ((TMpcSettings,) if tmpc else ()) + (CaMpcSettings, FileOptions, CaMpcWeights)


def _generator(name):
    def make(options):
        from .trajgen.catalog import make_generator_planner

        return make_generator_planner(name), options

    return make


def _register_generators() -> None:
    """Every EXP2 trajectory generator (planners.trajgen) as a planner that follows its
    request's reference window at the target speed."""
    from .trajgen.catalog import generator_names

    for name in generator_names():
        _REGISTRY.setdefault(name, (_generator(name), ()))


_register_generators()
_REGISTRY["ca-mpc"] = (_ca_mpc, _exp1_classes(False))
_REGISTRY["t-mpc"] = (_t_mpc, _exp1_classes(True))


def planner_names() -> list[str]:
    return sorted(_REGISTRY)


def planner_options(name: str) -> list[str]:
    """The option names planner `name` takes."""
    _, classes = _entry(name)
    return sorted(f.name for c in classes for f in dataclasses.fields(c))


def _entry(name: str):
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnknownPlannerError(
            f"unknown planner '{name}'; valid planners: {', '.join(planner_names())}"
        ) from None


def check_planner_options(name: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """`options` typed by planner `name`'s settings fields (`planners.options`), after its
    settings classes have accepted them. UnknownPlannerError for an unknown planner,
    UnknownOptionError for an unknown option, PlannerOptionError for a bad value."""
    _, classes = _entry(name)
    typed = convert_options(name, classes, options)
    settings_instances(name, typed, *classes)
    return typed


def make_planner(name: str, options: Mapping[str, Any] | None = None) -> Planner:
    """A new planner registered under `name`, with `options` (raw or typed values) applied to
    its settings."""
    factory, _ = _entry(name)
    planner, _ = factory(check_planner_options(name, options or {}))
    return planner
