"""Planner registry: name -> factory. `cosim run` and `cosim planner serve` look planners up here.

A planner takes options that set fields of its settings dataclasses, e.g. `time_gap = 2.0`
for the platoon planners or `solver = "fatrop"` for `ca-mpc`; unknown options are rejected by
name.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Mapping

from .base import Planner
from .lane_follow import LaneFollowPlanner, LaneFollowSettings
from .mpcc_settings import MpccSettings
from .platoon import PlatoonFollowerPlanner, PlatoonLeaderPlanner, PlatoonSettings
from .roadworks_mpc import DynamicLaneSettings, RoadworksMpcPlanner


class UnknownPlannerError(KeyError):
    """No planner is registered under that name, or it has no such option."""

    def __str__(self) -> str:
        return self.args[0]


def _split(options: Mapping[str, float], *classes):
    """Options spread over settings dataclasses: one instance of each."""
    out = []
    left = dict(options)
    for cls in classes:
        names = {f.name for f in dataclasses.fields(cls)}
        mine = {k: float(v) for k, v in left.items() if k in names}
        out.append(cls(**mine))
        for k in mine:
            del left[k]
    return out, left


def _lane_follow(options):
    (lane,), left = _split(options, LaneFollowSettings)
    return LaneFollowPlanner(lane), left


def _roadworks_mpc(options):
    (lane,), left = _split(options, DynamicLaneSettings)
    return RoadworksMpcPlanner(lane), left


def _platoon(cls):
    def make(options):
        (platoon, lane), left = _split(options, PlatoonSettings, LaneFollowSettings)
        return cls(platoon, lane), left

    return make


def _mpcc(options):
    """EXP8's MPCC; integer settings (horizon, sub-steps, ...) are taken as integers."""
    from .mpcc import MpccPlanner

    kinds = {f.name: f.type for f in dataclasses.fields(MpccSettings)}
    mine = {
        k: (int(v) if kinds[k] in (int, "int") else float(v))
        for k, v in options.items()
        if k in kinds
    }
    return MpccPlanner(MpccSettings(**mine)), {k: v for k, v in options.items() if k not in mine}


_REGISTRY: dict[str, tuple[Callable, tuple[type, ...]]] = {
    "mpcc": (_mpcc, (MpccSettings,)),
    "lane-follow": (_lane_follow, (LaneFollowSettings,)),
    "platoon-leader": (_platoon(PlatoonLeaderPlanner), (PlatoonSettings, LaneFollowSettings)),
    "platoon-follower": (_platoon(PlatoonFollowerPlanner), (PlatoonSettings, LaneFollowSettings)),
    "roadworks-mpc": (_roadworks_mpc, (DynamicLaneSettings,)),
}


def _ca_mpc(options):
    from .ca_mpc.options import PlannerOptionError, ca_mpc_settings
    from .ca_mpc.planner import CaMpcPlanner
    from .ca_mpc.settings import WeightsFileError

    try:
        settings, weights, left = ca_mpc_settings(options)
    except (PlannerOptionError, WeightsFileError) as exc:
        raise UnknownPlannerError(f"planner 'ca-mpc': {exc}") from None
    return CaMpcPlanner(settings, weights), left


def _t_mpc(options):
    from .ca_mpc.options import PlannerOptionError, ca_mpc_settings, split_options
    from .ca_mpc.settings import TMpcSettings, WeightsFileError
    from .ca_mpc.tmpc import TMpcPlanner

    try:
        (tmpc,), rest = split_options(options, TMpcSettings)
        settings, weights, left = ca_mpc_settings(rest)
    except (PlannerOptionError, WeightsFileError) as exc:
        raise UnknownPlannerError(f"planner 't-mpc': {exc}") from None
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


def check_planner_options(name: str, options: Mapping[str, float]) -> None:
    """Raise UnknownPlannerError for an unknown planner or option."""
    allowed = planner_options(name)
    bad = [k for k in options if k not in allowed]
    if bad:
        raise UnknownPlannerError(
            f"planner '{name}' has no option '{bad[0]}'; options: {', '.join(allowed)}"
        )


def make_planner(name: str, options: Mapping[str, float] | None = None) -> Planner:
    """A new planner registered under `name`, with `options` applied to its settings."""
    factory, _ = _entry(name)
    check_planner_options(name, options or {})
    planner, _ = factory(options or {})
    return planner
