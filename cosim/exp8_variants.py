"""Seeded variants of `wet-evasion` (EXP8) in which braking alone cannot stop in time.

A variant sets the ego's speed v and the gap g between its front bumper and the pedestrian's
crossing line at the moment the pedestrian steps onto the road (the step-out time, measured in
SUMO: the first step at which the pedestrian's footprint reaches the carriageway). The ego
departs `lead_time` seconds before the step-out, at speed v, placed so that the gap at step-out
is g; so g / v is when the pedestrian steps out relative to the ego's arrival. Every variant
satisfies the closed form v^2 / (2 mu g_0) > g: at full braking on the road's mu the ego stops
beyond the crossing line.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from planners.vehicle.params import G

from .errors import ScenarioError
from .scenario import Scenario

ROAD_HALF_WIDTH = 3.5
"""Half the wet-evasion carriageway: the pedestrian steps out when it reaches |y| = 3.5 m."""


@dataclass(frozen=True)
class Exp8Variant:
    """One seeded EXP8 variant."""

    speed: float
    """Ego speed at departure and target speed [m/s]."""
    gap: float
    """Front bumper to the pedestrian's crossing line at the step-out time [m]."""
    planner_friction: float | None = None
    """Friction the planner believes (None: the road's)."""

    def stopping_distance(self, friction: float) -> float:
        """v^2 / (2 mu g): braking distance at the friction limit [m]."""
        return self.speed**2 / (2.0 * friction * G)

    def braking_cannot_stop(self, friction: float) -> bool:
        return self.stopping_distance(friction) > self.gap


def step_out(scenario: Scenario, person: str = "PED", horizon: float = 40.0) -> tuple[float, float]:
    """(time [s], x [m]) at which `person` first reaches the carriageway, from a real SUMO run
    of the scenario without egos."""
    from .world import SumoWorld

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
                if abs(float(a.y[i])) - 0.5 * float(a.width[i]) <= ROAD_HALF_WIDTH:
                    return snap.t, float(a.x[i])
            world.step()
    raise ScenarioError(f"'{person}' never steps onto the road within {horizon:g} s")


def seeded_variants(
    n: int,
    rng: np.random.Generator,
    friction: float = 0.5,
    speed: tuple[float, float] = (14.0, 17.0),
    gap_share: tuple[float, float] = (0.75, 0.95),
) -> list[Exp8Variant]:
    """n variants: speed uniform in `speed` [m/s], gap a uniform share of the stopping
    distance at `friction` (below 1, so braking alone cannot stop)."""
    if not gap_share[1] < 1.0:
        raise ValueError("gap_share must stay below 1 for braking alone not to stop")
    out = []
    for _ in range(n):
        v = float(rng.uniform(*speed))
        share = float(rng.uniform(*gap_share))
        out.append(Exp8Variant(speed=v, gap=share * v**2 / (2.0 * friction * G)))
    return out


def variant_scenario(
    base: Scenario,
    variant: Exp8Variant,
    t_step_out: float,
    x_cross: float,
    lead_time: float = 2.5,
    after: float = 4.0,
) -> Scenario:
    """`base` (wet-evasion) with its ego set up for `variant`; the run ends `after` seconds
    past the step-out."""
    if len(base.egos) != 1:
        raise ScenarioError("an EXP8 variant needs a scenario with exactly one ego")
    ego = base.egos[0]
    depart = t_step_out - lead_time
    if depart < 0.0:
        raise ScenarioError(f"lead_time {lead_time:g} s is longer than the step-out time")
    front = base.vehicle.cog_to_front
    pos = x_cross - variant.gap - variant.speed * lead_time - front
    if pos < 0.0:
        raise ScenarioError(f"variant {variant} starts before the route")
    ego = dataclasses.replace(
        ego,
        depart=round(depart / base.sim.step_length) * base.sim.step_length,
        depart_pos=pos,
        depart_speed=variant.speed,
        target_speed=variant.speed,
    )
    info = dataclasses.replace(base.info, duration=t_step_out + after)
    plant = dataclasses.replace(base.plant, planner_friction=variant.planner_friction)
    return dataclasses.replace(base, egos=(ego,), info=info, plant=plant)
