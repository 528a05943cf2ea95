"""The plug-in interface of experiments ("features") in the co-simulator core.

A feature is one experiment's code: its settings table in `scenario.toml`, what it does during a
run, its metrics, its batch columns, its artefacts, its command-line options and its variant
keys. The core (world, loop, ego agents, plants, controllers, planner links, V2X, recorder,
generic metrics, run directory, CLI, batch) knows features only through this class and the
registry (`cosim.features.FEATURES`); it never names one.

A feature is on in a scenario when the scenario has its table (`[<name>]`). Its life in a run:

1. `Feature.load` (class method) maps the table strictly onto `Settings` when the scenario loads,
   checks the egos it names, and may adjust the egos' specs (`prepare_egos`);
2. the run makes one instance with a `FeatureContext` (read-only ego views, the road network,
   static objects once SUMO runs, its own seeded generators, `emit` an event, `reroute` an ego,
   the run's Zenoh session if it has one) -- never the simulation itself;
3. `reference_path` may give an ego another path to plan on, `start` runs once SUMO has started,
   `step` every step before the planners are asked, `shape_request` on each `PlanRequest`,
   `conflict_areas` once, for the PET measurement;
4. `metrics` returns its part of `metrics.json` (`run.<name>`), `frames` its extra tables
   (`<stem>.parquet`), `artefacts` writes its other files (plots, JSON) into the run directory.

Class-level declarations (`metric_units`, `batch_columns`, `variant_keys`) let the batch table,
the regression checks and the variant spaces take every feature's figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, ClassVar

import numpy as np

from ..errors import ScenarioError
from ..settings_io import from_table

if TYPE_CHECKING:
    import argparse

    import pandas as pd

    from hdmap.network import RoadNetwork
    from hdmap.refpath import ReferencePath
    from v2x.plan import PlanRequest

    from ..batch.space import KeySpec, VariantSpace
    from ..scenario import EgoSpec, Scenario


class EgoView:
    """What a feature may read of one ego (read-only: the agent behind it is the loop's)."""

    __slots__ = ("_agent",)

    def __init__(self, agent) -> None:
        self._agent = agent

    @property
    def id(self) -> str:
        return self._agent.spec.id

    @property
    def spec(self) -> EgoSpec:
        return self._agent.spec

    @property
    def status(self) -> str:
        """ "waiting" to depart, "active", or "done"."""
        return self._agent.status

    @property
    def s(self) -> float:
        """Arc length along the reference path [m]."""
        return self._agent.s

    @property
    def d(self) -> float:
        """Lateral offset from the reference path [m]."""
        return self._agent.d

    @property
    def ref(self) -> ReferencePath:
        return self._agent.ref

    @property
    def route(self) -> tuple[str, ...]:
        return self._agent.route

    @property
    def dense(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, x, y) of the reference path every `cosim.loop.TRACK_DS` metres."""
        return self._agent.dense

    @property
    def pose(self) -> tuple[float, float, float]:
        """(x, y, heading) of the plant's reference point [m, m, rad]."""
        st = self._agent.plant.state
        return st.x, st.y, st.psi

    @property
    def speed(self) -> float:
        return self._agent.plant.state.v

    @property
    def params(self):
        """The plant's vehicle parameters (`planners.models.VehicleParams`)."""
        return self._agent.plant.params

    @property
    def t_depart(self) -> float | None:
        return self._agent.t_depart

    @property
    def t_goal(self) -> float | None:
        return self._agent.t_goal

    @property
    def planner_stats(self):
        """The in-process planner's own counters (solver statuses), else None."""
        return getattr(getattr(self._agent.link, "planner", None), "stats", None)


@dataclass(frozen=True)
class ZenohContext:
    """The run's Zenoh session, for features that publish (None in a run without one)."""

    session: Any
    keys: Any
    """`v2x.transport.Keys` of the run."""
    codec: str
    """The planner wire's codec ("msgpack" or "json")."""


class FeatureContext:
    """The narrow view of a run that a feature gets."""

    def __init__(
        self,
        scenario: Scenario,
        network: RoadNetwork,
        agents: dict,
        emit: Callable[[float, str, str, str], None],
        reroute: Callable[[str, tuple[str, ...], float], None],
        zenoh: ZenohContext | None = None,
    ) -> None:
        self.scenario = scenario
        self.network = network
        self._agents = agents
        self._emit = emit
        self._reroute = reroute
        self.zenoh = zenoh
        self.statics: tuple = ()
        """Static objects of the world (bollards, occluders), set once SUMO has started."""

    def egos(self) -> dict[str, EgoView]:
        return {eid: EgoView(a) for eid, a in self._agents.items()}

    def ego(self, ego_id: str) -> EgoView:
        return EgoView(self._agents[ego_id])

    def emit(self, t: float, ego: str, kind: str, detail: str = "") -> None:
        """Record an event (events.json; counted in metrics.json by kind)."""
        self._emit(t, ego, kind, detail)

    def reroute(self, ego: str, edges: tuple[str, ...], t: float) -> None:
        """Give an ego a new route at run time (its driven part must stay the same)."""
        self._reroute(ego, tuple(edges), t)

    def generator(self, *stream: int) -> np.random.Generator:
        """A generator of its own: `default_rng([seed, *stream])` of the run's seed. Streams in
        use: 1 the V2X layer; a feature picks numbers no other feature uses (its docstring says
        which)."""
        return np.random.default_rng([self.scenario.info.seed, *stream])


class Feature:
    """Base class of an experiment plug-in; see the module docstring."""

    name: ClassVar[str]
    """Its table in `scenario.toml`, its key in metrics.json (`run.<name>`), its column prefix."""
    experiment: ClassVar[str] = ""
    """The EVENTS experiment it stands for ("EXP1", ...): `[scenario] experiment` is checked
    against these labels."""
    title: ClassVar[str] = ""
    """One line for `cosim features`."""
    Settings: ClassVar[type]
    """The frozen dataclass its table maps onto (strictly, `settings_io.from_table`)."""
    ego_field: ClassVar[str | None] = None
    """The field of `Settings` that names egos (each must be an ego of the scenario)."""
    metric_units: ClassVar[dict[str, str]] = {}
    """Unit of each figure in its metrics (per ego where `metrics` is per ego)."""
    wall_clock_metrics: ClassVar[frozenset[str]] = frozenset()
    """Its metrics that hold or depend on wall-clock measurements (left out of determinism
    checks and golden files; never batch columns)."""
    batch_columns: ClassVar[dict[str, str]] = {}
    """Its batch-table columns (without the `<name>_` prefix): "meaning [unit]"."""
    smaller_is_worse: ClassVar[frozenset[str]] = frozenset()
    """Batch columns whose worst ego is the one with the smallest value (clearances, recall)."""
    variant_keys: ClassVar[dict[str, KeySpec]] = {}
    """Keys it adds to the `[variants]` vocabulary (applied by `apply_variant`)."""

    # -- loading (no run) -------------------------------------------------------------------
    @classmethod
    def load(cls, table: dict, where: str, egos: tuple[EgoSpec, ...]):
        """The settings of its table; `where` names the file and table for errors."""
        settings = from_table(cls.Settings, table, where)
        if cls.ego_field is not None:
            ids = [e.id for e in egos]
            bad = [e for e in getattr(settings, cls.ego_field) if e not in ids]
            if bad:
                raise ScenarioError(
                    f"{where}: '{bad[0]}' in {cls.ego_field} is not an ego; egos: {', '.join(ids)}"
                )
        cls.check(settings, egos, where)
        return settings

    @classmethod
    def check(cls, settings, egos: tuple[EgoSpec, ...], where: str) -> None:
        """Raise ScenarioError where the settings do not fit the egos."""

    @classmethod
    def prepare_egos(cls, settings, egos: tuple[EgoSpec, ...]) -> tuple[EgoSpec, ...]:
        """The egos' specs as the feature needs them (e.g. shared planner options)."""
        return egos

    @classmethod
    def add_run_options(cls, parser: argparse.ArgumentParser) -> None:
        """Add its `cosim run` options (in an argument group of its own)."""

    @classmethod
    def run_overrides(cls, args: argparse.Namespace) -> dict[str, Any]:
        """Settings fields to override from the parsed `cosim run` options ({} for none)."""
        return {}

    @classmethod
    def add_commands(cls, commands, bench) -> None:
        """Add its own `cosim` sub-commands (to `commands`) and benchmarks (to `bench`, the
        sub-commands of `cosim bench`)."""

    # -- variants ---------------------------------------------------------------------------
    @classmethod
    def check_variant(cls, scenario: Scenario, space: VariantSpace) -> None:
        """Raise VariantSpaceError where `space` uses one of its keys that `scenario` cannot
        vary."""

    @classmethod
    def apply_variant(cls, scenario: Scenario, params: dict, workdir: Path) -> Scenario:
        """`scenario` with its keys of `params` applied (the core keys are applied before)."""
        return scenario

    # -- batch ------------------------------------------------------------------------------
    @classmethod
    def batch_row(cls, section: dict) -> dict[str, float]:
        """Its batch columns from its metrics section (`run.<name>`); default: per-ego metrics
        ({ego: {metric: value}}) of the worst ego (the largest value, the smallest for the
        columns in `smaller_is_worse`; NaN where no ego measured it)."""
        out: dict[str, float] = {}
        for col in cls.batch_columns:
            vals = [_num(m.get(col)) for m in section.values() if isinstance(m, dict)]
            vals = [v for v in vals if math.isfinite(v)]
            worst = min if col in cls.smaller_is_worse else max
            out[col] = worst(vals) if vals else math.nan
        return out

    # -- a run ------------------------------------------------------------------------------
    def __init__(self, settings, ctx: FeatureContext) -> None:
        self.settings = settings
        self.ctx = ctx

    def reference_path(self, spec: EgoSpec) -> ReferencePath | None:
        """The path `spec` plans on, if not the network's path along its route."""
        return None

    def start(self) -> None:
        """Once SUMO has started (`ctx.statics` is set)."""

    def step(self, t: float, snap) -> None:
        """Every step, after the egos departed or arrived and before the planners are asked."""

    def shape_request(self, ego: EgoView, t: float, request: PlanRequest) -> PlanRequest:
        """The request the ego's planner gets (default: unchanged)."""
        return request

    def conflict_areas(self, ctx: FeatureContext) -> list[tuple[str, Any]]:
        """Its conflict areas for PET, (id, shapely polygon) pairs, beside the network's zebra
        crossings and junction conflict zones (`criticality.conflict_areas`); asked once SUMO
        has started (`ctx.statics` is set). Default: none."""
        return []

    def metrics(self, result, egos: dict[str, dict]) -> dict:
        """Its section of metrics.json; `egos` are the run's generic per-ego metrics."""
        return {}

    def frames(self) -> dict[str, pd.DataFrame]:
        """Extra tables of the run directory: {file stem: frame}."""
        return {}

    def artefacts(self, result, metrics: dict, directory: Path) -> list[str]:
        """Write its other files into the run directory; returns their names."""
        return []

    def overlay(self, ax) -> None:
        """Draw its own layer on the run's overview plot (a matplotlib Axes)."""

    @classmethod
    def summary(cls, metrics: dict) -> str | None:
        """A line for the terminal summary, from its metrics section."""
        return None

    def close(self) -> None:
        """At the end of the run, whatever happened."""


def _num(v) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool):
        return 1.0 if v else 0.0
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan
