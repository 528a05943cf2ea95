"""The evasion feature's variant key `step_out_gap_share`: the ego meets a pedestrian stepping
out so close that braking alone cannot stop in time.

A variant with ego speed v (the core key `ego_speed`, else the ego's own) and share r sets the
gap g between the ego's front bumper and the pedestrian's crossing line at the moment the
pedestrian steps onto the road to r times the stopping distance v^2 / (2 mu g_0) at the road's
friction mu: with r < 1, braking at the friction limit stops beyond the line. The step-out time
and line are measured in SUMO (`step_out`: a run of the scenario without egos, the first step
at which the pedestrian's footprint reaches the carriageway, read from the net). The ego departs
`[evasion] step_out_lead` seconds before the step-out, at speed v, placed so that the gap at
step-out is g; the run ends `step_out_after` seconds past the step-out. EXP8's seeded test set is
wet-evasion's `[spaces.step-out]`.
"""

from __future__ import annotations

import dataclasses

import shapely

from planners.vehicle.params import G

from ...batch.errors import VariantSpaceError
from ...scenario import Scenario


def stopping_distance(speed: float, friction: float) -> float:
    """v^2 / (2 mu g): braking distance at the friction limit [m]."""
    return speed**2 / (2.0 * friction * G)


def step_out(scenario: Scenario, person: str, horizon: float) -> tuple[float, float]:
    """(time [s], x [m]) at which `person` first reaches the carriageway, from a real SUMO run
    of the scenario without egos (kept per net, route and additional files, seed and step)."""
    files = tuple(
        (str(p), p.stat().st_mtime_ns)
        for p in (scenario.net_file, *scenario.route_files, *scenario.additional_files)
    )
    key = (files, scenario.info.seed, scenario.sim.step_length, scenario.info.friction)
    return _step_out(key, scenario, person, horizon)


_STEP_OUTS: dict = {}
"""Measured step-outs of this process, by scenario files, seed, step, friction, person, horizon."""


def _step_out(key, scenario: Scenario, person: str, horizon: float) -> tuple[float, float]:
    if (key, person, horizon) in _STEP_OUTS:
        return _STEP_OUTS[(key, person, horizon)]
    _STEP_OUTS[(key, person, horizon)] = got = _measure_step_out(scenario, person, horizon)
    return got


def _measure_step_out(scenario: Scenario, person: str, horizon: float) -> tuple[float, float]:
    from hdmap.network import RoadNetwork

    from ...world import SumoWorld
    from .metrics import carriageway

    road = carriageway(RoadNetwork.from_file(scenario.net_file))
    with SumoWorld(
        scenario.net_file,
        scenario.route_files,
        scenario.additional_files,
        step_length=scenario.sim.step_length,
        seed=scenario.info.seed,
        friction=scenario.info.friction,
    ) as world:
        while world.time <= horizon:
            snap = world.snapshot()
            a = snap.actors
            if person in a.ids:
                i = a.ids.index(person)
                p = shapely.Point(float(a.x[i]), float(a.y[i]))
                if shapely.distance(road, p) <= 0.5 * float(a.width[i]):
                    return snap.t, float(a.x[i])
            world.step()
    raise VariantSpaceError(f"'{person}' never steps onto the road within {horizon:g} s")


def apply_step_out(scenario: Scenario, share: float, settings) -> Scenario:
    """`scenario` with its one ego set up for a gap of `share` of the stopping distance."""
    if len(scenario.egos) != 1:
        raise VariantSpaceError("'step_out_gap_share' needs a scenario with exactly one ego")
    ego = scenario.egos[0]
    t_out, x_cross = step_out(scenario, settings.person, settings.step_out_horizon)
    v = ego.depart_speed
    gap = share * stopping_distance(v, scenario.info.friction)
    depart = t_out - settings.step_out_lead
    if depart < 0.0:
        raise VariantSpaceError(
            f"step_out_lead {settings.step_out_lead:g} s is longer than the step-out time "
            f"{t_out:g} s"
        )
    pos = x_cross - gap - v * settings.step_out_lead - scenario.vehicle.cog_to_front
    if pos < 0.0:
        raise VariantSpaceError(
            f"'step_out_gap_share' {share:g} at {v:g} m/s starts the ego before its route"
        )
    dt = scenario.sim.step_length
    ego = dataclasses.replace(ego, depart=round(depart / dt) * dt, depart_pos=pos, target_speed=v)
    info = dataclasses.replace(scenario.info, duration=t_out + settings.step_out_after)
    return dataclasses.replace(scenario, egos=(ego,), info=info)
