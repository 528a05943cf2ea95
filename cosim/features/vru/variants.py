"""The VRU feature's variant key `zebra_lead_time`: each ego departs this many seconds of
driving (at its departure speed) before the near edge of a crossing on its route.

The crossing's position comes from the SUMO net (`hdmap.crossings.route_crossings` along the
ego's route; which one by `[vru] zebra`), never from a constant. The ego's departure position is
s_zebra - (reference point to front bumper) - v0 * lead, but at least `MIN_DEPART_POS`.
EXP1's seeded test and tuning set is urban-vru's `[spaces.zebra]`, which draws the departure
time, the speed and this lead time (`cosim batch urban-vru --space zebra`).
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from pathlib import Path

from ...batch.errors import VariantSpaceError
from ...scenario import Scenario

MIN_DEPART_POS = 5.0
"""The ego departs at least this far along its route [m]."""


@lru_cache(maxsize=16)
def crossing_edges(net_file: str, route: tuple[str, ...]) -> tuple[tuple[float, float], ...]:
    """(s_in, s_out) of every crossing on `route` of the net `net_file`, in route order [m]."""
    from hdmap.crossings import route_crossings
    from hdmap.network import RoadNetwork

    network = RoadNetwork.from_file(Path(net_file))
    return tuple((c.s_in, c.s_out) for c in route_crossings(network, network.reference_path(route)))


def zebra_s(scenario: Scenario, route: tuple[str, ...], index: int) -> float:
    """Arc length of the near edge of crossing `index` on `route` [m]."""
    edges = crossing_edges(str(scenario.net_file), tuple(route))
    if index >= len(edges):
        raise VariantSpaceError(
            f"'zebra_lead_time': the route {' '.join(route)} passes over {len(edges)} "
            f"crossing(s); [vru] zebra = {index} is not one of them"
        )
    return edges[index][0]


def apply_zebra_lead(scenario: Scenario, lead: float, index: int) -> Scenario:
    """Every ego placed `lead` seconds of driving before crossing `index` of its route."""
    front = scenario.vehicle.cog_to_front
    egos = []
    for e in scenario.egos:
        pos = max(zebra_s(scenario, e.route, index) - front - e.depart_speed * lead, MIN_DEPART_POS)
        egos.append(dataclasses.replace(e, depart_pos=pos))
    return dataclasses.replace(scenario, egos=tuple(egos))


def zebra_variants(
    n: int,
    seed: int = 0,
    drive_time: float | None = None,
    planner: str | None = None,
    options: dict | None = None,
    scenario: str = "urban-vru",
    workdir: Path | None = None,
) -> list[Scenario]:
    """Variants 0 .. n-1 of `scenario`'s `[spaces.zebra]` (EXP1's test and tuning set), with
    `drive_time` fixed if given and, if given, another planner (and its options) for every ego."""
    import tempfile

    from ...batch.apply import variant_scenarios
    from ...scenario import load_scenario

    base = load_scenario(scenario)
    if planner is not None:
        egos = tuple(
            dataclasses.replace(e, planner=planner, planner_options=dict(options or {}))
            for e in base.egos
        )
        base = dataclasses.replace(base, egos=egos)
    space = base.space("zebra")
    if drive_time is not None:
        space = space.with_fixed(drive_time=drive_time)
    work = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="zebra-"))
    return [scen for _, scen in variant_scenarios(base, space, n, seed, work)]
