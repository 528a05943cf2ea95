"""Scenarios: the `scenario.toml` beside each SUMO network, loaded into frozen settings.

A scenario file has the tables

- `[scenario]` (required): description, experiment, net, routes, additional, duration, seed,
  friction -- see `ScenarioInfo`;
- `[[ego]]` (one or more): the externally controlled vehicles -- see `EgoSpec`;
- `[sim]`, `[vehicle]`, `[control]` (optional): `SimSettings`, `planners.models.VehicleParams`,
  `cosim.control.ControlSettings`.

Every table is mapped strictly (`settings_io.from_table`): an unknown key fails the load with a
message naming the file, the key and the allowed keys.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from planners.models import VehicleParams
from sumo_nets import scenario_dir, scenario_names

from .control import ControlSettings
from .errors import ScenarioError
from .settings_io import from_table

Role = Literal["platoon-leader", "platoon-follower", "none"]


@dataclass(frozen=True)
class ScenarioInfo:
    """The `[scenario]` table."""

    description: str
    """One line, shown by `cosim scenarios`."""
    net: str
    """SUMO network file, relative to the scenario folder."""
    experiment: str = ""
    """EVENTS experiment the scenario stands for (EXP1, EXP2, EXP4, EXP8)."""
    routes: tuple[str, ...] = ()
    """SUMO route files (vehicle types, background traffic, persons)."""
    additional: tuple[str, ...] = ()
    """SUMO additional files (POIs of type "bollard", polygons of type "occluder")."""
    duration: float = 60.0
    """Simulated time at most [s]."""
    seed: int = 42
    """SUMO's --seed and the seed of the run's numpy Generator."""
    friction: float = 1.0
    """Tyre-road friction coefficient mu [-]."""

    def __post_init__(self) -> None:
        if not self.duration > 0.0:
            raise ValueError(f"duration must be > 0 s, got {self.duration}")
        if not 0.0 < self.friction <= 1.5:
            raise ValueError(f"friction must be in (0, 1.5], got {self.friction}")


@dataclass(frozen=True)
class EgoSpec:
    """One `[[ego]]` table: a vehicle driven by a planner through the co-simulator."""

    id: str
    route: tuple[str, ...]
    """Edge ids of the route, consecutive edges connected."""
    depart: float = 0.0
    """Departure time [s]."""
    depart_pos: float = 0.0
    """Start position along the route [m]."""
    depart_speed: float = 0.0
    """[m/s]."""
    target_speed: float = 8.3
    """Desired cruise speed [m/s]."""
    planner: str = "lane-follow"
    """Planner registry name."""
    role: Role = "none"

    def __post_init__(self) -> None:
        if not self.route:
            raise ValueError(f"ego '{self.id}' has an empty route")
        if self.depart < 0.0 or self.depart_pos < 0.0 or self.depart_speed < 0.0:
            raise ValueError(f"ego '{self.id}': depart, depart_pos and depart_speed must be >= 0")
        if not self.target_speed > 0.0:
            raise ValueError(f"ego '{self.id}': target_speed must be > 0 m/s")


@dataclass(frozen=True)
class SimSettings:
    """The `[sim]` table: how the co-simulation steps."""

    step_length: float = 0.05
    """SUMO step [s]."""
    planner_period: float = 0.1
    """Time between two plan requests per ego [s]; a multiple of step_length."""
    plant_substeps: int = 4
    """RK4 sub-steps of the ego plant per SUMO step."""
    end_when_egos_done: bool = True
    """End the run once every ego has reached the end of its route."""
    goal_tolerance: float = 5.0
    """An ego has reached its goal when its front bumper is within this distance of its
    route's end [m] (SUMO lets a vehicle arrive a little before the lane's geometric end)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.step_length <= 1.0:
            raise ValueError(f"step_length must be in (0, 1] s, got {self.step_length}")
        ratio = self.planner_period / self.step_length
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError("planner_period must be a whole multiple of step_length")

    @property
    def steps_per_plan(self) -> int:
        return int(round(self.planner_period / self.step_length))


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario; paths are absolute."""

    name: str
    folder: Path
    info: ScenarioInfo
    egos: tuple[EgoSpec, ...]
    sim: SimSettings = field(default_factory=SimSettings)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    control: ControlSettings = field(default_factory=ControlSettings)

    @property
    def net_file(self) -> Path:
        return self.folder / self.info.net

    @property
    def route_files(self) -> tuple[Path, ...]:
        return tuple(self.folder / r for r in self.info.routes)

    @property
    def additional_files(self) -> tuple[Path, ...]:
        return tuple(self.folder / a for a in self.info.additional)

    def with_overrides(self, *, duration: float | None = None, seed: int | None = None) -> "Scenario":
        """A copy with the run-time overrides the CLI takes."""
        info = self.info
        if duration is not None:
            info = dataclasses.replace(info, duration=duration)
        if seed is not None:
            info = dataclasses.replace(info, seed=seed)
        return dataclasses.replace(self, info=info)


_TABLES = ("scenario", "ego", "sim", "vehicle", "control")


def parse_scenario(data: dict, folder: Path, name: str, where: str) -> Scenario:
    """Build a Scenario from the parsed TOML `data`; `where` names the file in errors."""
    unknown = [k for k in data if k not in _TABLES]
    if unknown:
        raise ScenarioError(f"{where}: unknown table '{unknown[0]}'; allowed tables: {', '.join(_TABLES)}")
    if "scenario" not in data:
        raise ScenarioError(f"{where}: missing table [scenario]")
    info = from_table(ScenarioInfo, data["scenario"], f"{where} [scenario]")
    ego_tables = data.get("ego", [])
    if not isinstance(ego_tables, list) or not ego_tables:
        raise ScenarioError(f"{where}: needs at least one [[ego]] table")
    egos = tuple(from_table(EgoSpec, t, f"{where} [[ego]] #{i + 1}") for i, t in enumerate(ego_tables))
    ids = [e.id for e in egos]
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    if dupes:
        raise ScenarioError(f"{where}: ego id '{dupes[0]}' is used twice")
    sim = from_table(SimSettings, data.get("sim", {}), f"{where} [sim]")
    vehicle = from_table(VehicleParams, data.get("vehicle", {}), f"{where} [vehicle]")
    control = from_table(ControlSettings, data.get("control", {}), f"{where} [control]")
    scen = Scenario(name=name, folder=folder, info=info, egos=egos, sim=sim, vehicle=vehicle,
                    control=control)
    for path in (scen.net_file, *scen.route_files, *scen.additional_files):
        if not path.is_file():
            raise ScenarioError(f"{where}: file '{path.name}' does not exist in {folder}")
    return scen


def load_scenario_file(path: Path, name: str | None = None) -> Scenario:
    """Load a `scenario.toml` at `path`."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file '{path}' does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: malformed TOML: {exc}") from None
    return parse_scenario(data, path.parent.resolve(), name or path.parent.name, str(path))


def load_scenario(name: str) -> Scenario:
    """Load a built-in scenario by name, or a scenario folder / scenario.toml by path."""
    names = scenario_names()
    if name in names:
        return load_scenario_file(scenario_dir(name) / "scenario.toml", name)
    p = Path(name)
    if p.is_dir() and (p / "scenario.toml").is_file():
        return load_scenario_file(p / "scenario.toml")
    if p.is_file() and p.suffix == ".toml":
        return load_scenario_file(p)
    raise ScenarioError(f"unknown scenario '{name}'; valid scenarios: {', '.join(names)}")


def custom_scenario(net: Path, route: tuple[str, ...], traffic: tuple[Path, ...] = (),
                    duration: float = 60.0, seed: int = 42, target_speed: float = 8.3,
                    planner: str = "lane-follow") -> Scenario:
    """A one-ego scenario on a user's own network, with the network's own traffic files."""
    net = Path(net).resolve()
    if not net.is_file():
        raise ScenarioError(f"net file '{net}' does not exist")
    for t in traffic:
        if not Path(t).is_file():
            raise ScenarioError(f"route file '{t}' does not exist")
    info = ScenarioInfo(description=f"user network {net.name}", net=str(net),
                        routes=tuple(str(Path(t).resolve()) for t in traffic),
                        duration=duration, seed=seed)
    ego = EgoSpec(id="EGO", route=tuple(route), target_speed=target_speed,
                  depart_speed=0.0, planner=planner)
    return Scenario(name=net.name.split(".")[0], folder=net.parent, info=info, egos=(ego,))
