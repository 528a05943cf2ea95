"""Seeded variants of the `urban-vru` scenario around the zebra crossing (EXP1's test and
tuning set).

Variant i of seed `seed` draws, from `numpy.random.default_rng([seed, i])`:
- the ego's speed on departure and its target speed, 5.0-8.3 m/s;
- when it departs, 11-17 s into the run, i.e. where the pedestrians of `vru.rou.xml` are on or
  near the west zebra (ped_1 and ped_2 cross at 15-20 s, a stream every 20 s from 21 s on);
- where it departs: 2-4.5 s of driving before the zebra at its departure speed;
- SUMO's seed.
The run lasts until `drive_time` after the departure, which covers passing the crossing; V2X
deliveries include the ego's own perception (`[v2x] self_perception`), as in the scenario.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .scenario import Scenario, load_scenario

ZEBRA_S = 142.8
"""Arc length of the west zebra's near edge along the ego's route [m]."""


def urban_variant(
    base: Scenario,
    i: int,
    seed: int = 0,
    drive_time: float = 7.0,
    planner: str | None = None,
    options: dict | None = None,
) -> Scenario:
    """Variant i of `base` (urban-vru), optionally with another planner and options."""
    rng = np.random.default_rng([seed, i])
    v0 = float(rng.uniform(5.0, 8.3))
    t_dep = float(rng.uniform(11.0, 17.0))
    lead = float(rng.uniform(2.0, 4.5))
    ego = base.egos[0]
    pos = max(ZEBRA_S - ego_front(base) - v0 * lead, 5.0)
    ego = dataclasses.replace(
        ego,
        depart=round(t_dep, 1),
        depart_pos=round(pos, 2),
        depart_speed=round(v0, 2),
        target_speed=round(v0, 2),
        planner=planner or ego.planner,
        planner_options=dict(options if options is not None else ego.planner_options),
    )
    info = dataclasses.replace(
        base.info, duration=round(t_dep + drive_time, 1), seed=int(rng.integers(1, 2**31 - 1))
    )
    return dataclasses.replace(
        base,
        info=info,
        egos=(ego,) + tuple(base.egos[1:]),
        v2x=dataclasses.replace(base.v2x, self_perception=True),
    )


def ego_front(scenario: Scenario) -> float:
    """Reference point to front bumper of the ego vehicle [m]."""
    return scenario.vehicle.cog_to_front


def urban_variants(
    n: int,
    seed: int = 0,
    drive_time: float = 7.0,
    planner: str | None = None,
    options: dict | None = None,
) -> list[Scenario]:
    """Variants 0..n-1 of urban-vru."""
    base = load_scenario("urban-vru")
    return [urban_variant(base, i, seed, drive_time, planner, options) for i in range(n)]
