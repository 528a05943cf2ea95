"""The VRU feature's variant key `zebra_lead_time`: each ego departs this many seconds of
driving (at its departure speed) before the near edge of a crossing on its route.

The crossing's position comes from the SUMO net (`hdmap.crossings.route_crossings` along the
ego's route; which one by `[vru] zebra`), never from a constant. The ego's departure position is
s_zebra - (reference point to front bumper) - v0 * lead, but at least `MIN_DEPART_POS`.
EXP1's seeded test and tuning set is urban-vru's `[spaces.zebra]`, which draws the departure
time, the speed and this lead time (`cosim batch urban-vru --space zebra`).

The key `step_out_time` adds a pedestrian who steps out: a person (`STEP_OUT_ID`, walking at
`STEP_OUT_SPEED`, ignoring approaching vehicles) who departs at that time `STEP_OUT_KERB`
metres before the kerb of a crossing of the ego's route that no other walker of the scenario
uses (`[vru] step_out_zebra`, default 1: urban-vru's east arm, 15 m past the zebra the streams
cross) and walks straight over it without pausing. It is written into the variant's own route
file (`step-out.rou.xml`), so the core keys (`traffic_scale`, `vru_speed_factor`) leave it as
it is. (urban-vru's net has no mid-block crossing, and SUMO walkers cross only on crossings, so
this is the nearest SUMO offers to a walker stepping out between parked cars.)
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from pathlib import Path

from ...batch.errors import VariantSpaceError
from ...scenario import Scenario

MIN_DEPART_POS = 5.0
"""The ego departs at least this far along its route [m]."""
STEP_OUT_ID = "step_out"
"""SUMO id of the pedestrian of `step_out_time`."""
STEP_OUT_SPEED = 1.8
"""... who hurries at this speed [m/s] ..."""
STEP_OUT_KERB = 2.0
"""... from this far before the crossing along the pavement [m]."""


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


def _crossing_arms(net_file: str, route: tuple[str, ...], index: int) -> tuple[str, str]:
    """(edge the walker departs on, edge it arrives on): the two edges crossing `index` of
    `route` spans, the route's own edge first."""
    from hdmap.crossings import route_crossings
    from hdmap.network import RoadNetwork

    network = RoadNetwork.from_file(Path(net_file))
    found = route_crossings(network, network.reference_path(route))
    if index >= len(found):
        raise VariantSpaceError(
            f"'step_out_time': the route {' '.join(route)} passes over {len(found)} "
            f"crossing(s); [vru] step_out_zebra = {index} is not one of them"
        )
    import xml.etree.ElementTree as ET

    edge_id = found[index].lane_id.rsplit("_", 1)[0]
    spans: tuple = ()
    for el in ET.parse(net_file).getroot().iter("edge"):
        if el.get("id") == edge_id:
            spans = tuple((el.get("crossingEdges") or "").split())
            break
    mine = [e for e in route if e in spans]
    other = [e for e in spans if e not in route]
    if not mine or not other:
        raise VariantSpaceError(
            f"'step_out_time': crossing {index} of the route spans {list(spans)}; "
            "need one edge of the route and its opposite"
        )
    return mine[0], other[0]


def step_out_routes(scenario: Scenario, t_step: float, index: int, workdir: Path) -> Path:
    """Write the variant's `step-out.rou.xml` (see the module docstring); its path."""
    ego = scenario.egos[0]
    start, end = _crossing_arms(str(scenario.net_file), tuple(ego.route), index)
    import xml.etree.ElementTree as ET

    lengths = {
        el.get("id"): float(el.find("lane").get("length"))
        for el in ET.parse(scenario.net_file).getroot().iter("edge")
        if el.find("lane") is not None
    }
    # the walker's pavement runs along `start` from the junction: it departs STEP_OUT_KERB
    # metres from the crossing, and arrives as far beyond it on the opposite pavement
    depart = STEP_OUT_KERB if start != ego.route[0] else lengths[start] - STEP_OUT_KERB
    arrive = lengths[end] - STEP_OUT_KERB if start != ego.route[0] else STEP_OUT_KERB
    text = f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- cosim batch: the pedestrian of step_out_time, who steps out without pausing -->
<routes>
    <vType id="{STEP_OUT_ID}_walker" vClass="pedestrian" length="0.30" width="0.60"
           maxSpeed="{STEP_OUT_SPEED:g}" desiredMaxSpeed="{STEP_OUT_SPEED:g}" speedFactor="1.0"
           speedDev="0.0" jmIgnoreFoeProb="1" jmIgnoreFoeSpeed="50">
        <param key="v2x" value="false"/>
    </vType>
    <person id="{STEP_OUT_ID}" type="{STEP_OUT_ID}_walker" depart="{t_step:.2f}" departPos="{depart:.2f}">
        <walk from="{start}" to="{end}" arrivalPos="{arrive:.2f}"/>
    </person>
</routes>
"""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    path = workdir / "step-out.rou.xml"
    path.write_text(text, encoding="utf-8")
    return path


def apply_step_out(scenario: Scenario, t_step: float, index: int, workdir: Path) -> Scenario:
    """The scenario with the step-out pedestrian's route file added."""
    path = step_out_routes(scenario, t_step, index, workdir)
    info = dataclasses.replace(scenario.info, routes=(*scenario.info.routes, str(path.resolve())))
    return dataclasses.replace(scenario, info=info)
