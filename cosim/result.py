"""What a run leaves: its events and its `RunResult` (logs, egos, features' state)."""

from __future__ import annotations

from dataclasses import dataclass, field

from hdmap.network import RoadNetwork

from .agent import EgoAgent
from .features import Feature
from .scenario import Scenario


@dataclass
class Event:
    """Something that happened to an ego (recorded in events.json, counted in metrics.json)."""

    t: float
    ego: str
    kind: str
    detail: str = ""


@dataclass
class RunResult:
    scenario: Scenario
    log: object
    """pandas DataFrame, one row per ego per step (recorder.LOG_COLUMNS)."""
    traffic: object
    """pandas DataFrame of every road user's track, thinned to `cosim.loop.TRAFFIC_LOG_PERIOD`."""
    events: list[Event]
    egos: dict[str, EgoAgent]
    statics: tuple
    background_collisions: int
    """SUMO collisions between non-ego road users."""
    t_end: float
    network: RoadNetwork
    v2x: dict = field(default_factory=dict)
    """V2X summary (messages sent, delivered, received per ego, measured loss)."""
    links: dict = field(default_factory=dict)
    """Per ego: the planner link's counters (deadline misses, planner down, dropped), if any."""
    features: dict[str, Feature] = field(default_factory=dict)
    """The run's feature instances by name (their state, for metrics and artefacts)."""
    clearance: object = None
    """The run's `cosim.clearance.ClearanceMonitor` (conflict-area occupancy for PET, closest
    approach per VRU); None when SUMO never ran."""
