"""Scenarios: the `scenario.toml` beside each SUMO network, loaded into frozen settings.

A scenario file has the tables

- `[scenario]` (required): description, experiment, net, routes, additional, duration, seed,
  friction -- see `ScenarioInfo`;
- `[[ego]]` (one or more): the externally controlled vehicles -- see `EgoSpec`;
- `[sim]`, `[vehicle]`, `[control]` (optional): `SimSettings`, `planners.models.VehicleParams`,
  `cosim.control.ControlSettings`;
- `[plant]` (optional): the ego's plant model and controller, `cosim.plant_dynamic.PlantSettings`.
- `[variants]` (optional): the variant space of `cosim batch` -- see `cosim.batch.space`;
  `[spaces.NAME]` (optional): named variant spaces of the same form (`cosim batch --space NAME`);
- one table per feature that the scenario turns on (`[<name>]`, see `cosim.features`): an
  experiment's plug-in is on exactly when its table is there.

Every table is mapped strictly (`settings_io.from_table`): an unknown key fails the load with a
message naming the file, the key and the allowed keys; an unknown table names the known tables
and features. `[scenario] experiment` is a checked label: it must name a registered feature's
experiment, and that feature's table must be present.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planners.models import VehicleParams
from sumo_nets import scenario_dir, scenario_names
from v2x.messages import STATION_ROLES

from .batch.space import VariantSpace, parse_variant_space
from .control import ControlSettings
from .errors import ScenarioError
from .plant_dynamic import PlantSettings
from .settings_io import from_table


@dataclass(frozen=True)
class ScenarioInfo:
    """The `[scenario]` table."""

    description: str
    """One line, shown by `cosim scenarios`."""
    net: str
    """SUMO network file, relative to the scenario folder."""
    experiment: str = ""
    """EVENTS experiment the scenario stands for: a registered feature's label (`cosim features`),
    whose table the scenario must have; empty for none."""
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
    planner_options: dict[str, Any] = field(default_factory=dict)
    """Settings handed to the planner, e.g. {time_gap = 2.0} or {solver = "fatrop"} (see
    `cosim planners`)."""
    role: str = "none"
    """The station role its CAMs carry (`v2x.messages.STATION_ROLES`)."""

    def __post_init__(self) -> None:
        if self.role not in STATION_ROLES:
            raise ValueError(
                f"ego '{self.id}': 'role' must be one of {', '.join(map(repr, STATION_ROLES))}, "
                f"got {self.role!r}"
            )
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
    ttc_threshold: float = 1.5
    """metrics.json `ttc_below_time`: the time an ego spends with a TTC under this [s]."""
    vru_conflict_margin: float = 1.5
    """metrics.json `decel_vru_max`: a VRU counts as in conflict when the ego and it are
    predicted to occupy the conflict zone less than this apart in time (a PET) [s]."""

    def __post_init__(self) -> None:
        if not 0.0 < self.step_length <= 1.0:
            raise ValueError(f"step_length must be in (0, 1] s, got {self.step_length}")
        ratio = self.planner_period / self.step_length
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError("planner_period must be a whole multiple of step_length")
        if not self.vru_conflict_margin >= 0.0:
            raise ValueError(f"vru_conflict_margin must be >= 0 s, got {self.vru_conflict_margin}")

    @property
    def steps_per_plan(self) -> int:
        return int(round(self.planner_period / self.step_length))


def _check_height(height: float | None) -> None:
    if height is not None and not (math.isfinite(height) and height > 0.0):
        raise ValueError(f"sensor_height must be a finite height > 0 m, got {height}")


@dataclass(frozen=True)
class V2xSettings:
    """The `[v2x]` table: which services run and the channel between stations."""

    enabled: bool = True
    """Run the V2X services (CAM, CPM, DENM) and deliver their messages to the egos."""
    cam: bool = True
    """Egos and connected SUMO vehicles (vType param v2x=true) send CAMs."""
    cpm: bool = True
    """Egos and roadside units send CPMs of what their sensors perceive."""
    range: float = 300.0
    """Communication range [m]."""
    loss: float = 0.0
    """Message loss probability at zero distance [-]."""
    loss_at_range: float | None = None
    """Loss probability at `range` [-], linear in between (default: the same as `loss`)."""
    latency: float = 0.005
    """Mean one-way latency [s]."""
    latency_jitter: float = 0.002
    """Standard deviation of the latency [s]."""
    sensor_range: float = 80.0
    """Range of each ego's perception sensor [m]."""
    sensor_fov: float = 2.0944
    """Opening angle of each ego's perception sensor [rad] (default 120 deg, facing forward)."""
    sensor_noise: float = 0.2
    """Position noise of the perception sensors, 1 sigma per axis [m]."""
    sensor_height: float | None = None
    """Mounting height of each ego's perception sensor above the road [m]; unset: the 2-D
    occlusion model (heights ignored; `cosim.sensors`)."""
    self_perception: bool = False
    """Each ego's own sensor CPM also reaches its own planner (on board: at once, no channel),
    so that a planner that knows the world only from V2X sees what its car sees."""
    origin_latitude: float = 40.4168
    """Latitude of the net's origin when the net has no geo projection [deg]."""
    origin_longitude: float = -3.7038
    """Longitude of the net's origin when the net has no geo projection [deg]."""

    def __post_init__(self) -> None:
        _check_height(self.sensor_height)


@dataclass(frozen=True)
class RsuSpec:
    """One `[[rsu]]` table: a roadside unit with a perception sensor and optional DENM event."""

    id: int
    """Station id (ItsPduHeader.stationID)."""
    x: float
    """Position [m]."""
    y: float
    """[m]."""
    heading: float = 0.0
    """Sensor boresight [rad]."""
    sensor_range: float = 0.0
    """Perception range [m]; 0 = no sensor."""
    sensor_fov: float = 6.283185307179586
    """Opening angle [rad]."""
    sensor_height: float | None = None
    """Mounting height of the sensor above the road [m] (a pole: the 2.5-D occlusion model sees
    over cars); unset: the 2-D model (heights ignored; `cosim.sensors`)."""
    denm_cause: int = 0
    """DENM cause code to announce (3 = road works); 0 = none."""
    denm_time: float = 0.0
    """When the DENM is triggered [s]."""
    denm_x: float = 0.0
    """Event position [m]."""
    denm_y: float = 0.0
    """[m]."""
    closed_lanes: tuple[str, ...] = ()
    """SUMO lane ids the event closes."""
    event_extent: float = 0.0
    """Length of the event zone along the road [m]."""
    relevance_distance: float = 500.0
    """[m]."""
    validity_duration: float = 600.0
    """[s]."""

    def __post_init__(self) -> None:
        _check_height(self.sensor_height)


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
    v2x: V2xSettings = field(default_factory=V2xSettings)
    rsus: tuple[RsuSpec, ...] = ()
    features: dict[str, Any] = field(default_factory=dict)
    """{feature name: its settings} of every feature the scenario turns on, in table order."""
    variants: VariantSpace = field(default_factory=VariantSpace)
    """The `[variants]` table: what `cosim batch` varies."""
    spaces: dict[str, VariantSpace] = field(default_factory=dict)
    """Named variant spaces (`[spaces.NAME]`)."""
    plant: PlantSettings = field(default_factory=PlantSettings)

    def feature(self, name: str):
        """The settings of feature `name`, or None when the scenario does not turn it on."""
        return self.features.get(name)

    def space(self, name: str | None) -> VariantSpace:
        """The variant space `name` (None: `[variants]`)."""
        if name is None or name == "variants":
            return self.variants
        if name not in self.spaces:
            known = ", ".join(["variants", *self.spaces])
            raise ScenarioError(
                f"scenario '{self.name}' has no variant space '{name}'; its spaces: {known}"
            )
        return self.spaces[name]

    @property
    def planner_friction(self) -> float:
        """The friction the planners are told [-] ([plant] planner_friction, else the road's)."""
        pf = self.plant.planner_friction
        return self.info.friction if pf is None else pf

    @property
    def net_file(self) -> Path:
        return self.folder / self.info.net

    @property
    def route_files(self) -> tuple[Path, ...]:
        return tuple(self.folder / r for r in self.info.routes)

    @property
    def additional_files(self) -> tuple[Path, ...]:
        return tuple(self.folder / a for a in self.info.additional)

    def with_overrides(
        self,
        *,
        duration: float | None = None,
        seed: int | None = None,
        v2x_loss: float | None = None,
        v2x_latency: float | None = None,
        v2x: bool | None = None,
        features: dict[str, dict[str, Any]] | None = None,
    ) -> "Scenario":
        """A copy with the run-time overrides the CLI takes; `features` maps a feature's name to
        fields of its settings (`Feature.run_overrides`)."""
        info, vx = self.info, self.v2x
        if duration is not None:
            info = dataclasses.replace(info, duration=duration)
        if seed is not None:
            info = dataclasses.replace(info, seed=seed)
        if v2x_loss is not None:
            if not 0.0 <= v2x_loss <= 1.0:
                raise ScenarioError(f"--v2x-loss must be in [0, 1], got {v2x_loss}")
            vx = dataclasses.replace(vx, loss=v2x_loss, loss_at_range=None)
        if v2x_latency is not None:
            if v2x_latency < 0.0:
                raise ScenarioError(f"--v2x-latency-ms must be >= 0, got {v2x_latency * 1e3:g}")
            vx = dataclasses.replace(
                vx, latency=v2x_latency, latency_jitter=min(vx.latency_jitter, v2x_latency)
            )
        if v2x is not None:
            vx = dataclasses.replace(vx, enabled=v2x)
        feats = dict(self.features)
        for name, fields in (features or {}).items():
            if not fields:
                continue
            if name not in feats:
                raise ScenarioError(
                    f"scenario '{self.name}' has no [{name}] table: "
                    f"{', '.join(fields)} of the {name} feature do not apply"
                )
            feats[name] = dataclasses.replace(feats[name], **fields)
        return dataclasses.replace(self, info=info, v2x=vx, features=feats)


CORE_TABLES = (
    "scenario",
    "ego",
    "sim",
    "vehicle",
    "control",
    "v2x",
    "rsu",
    "plant",
    "variants",
    "spaces",
)
"""The tables of the core; every other table must be a registered feature's."""


def parse_scenario(data: dict, folder: Path, name: str, where: str) -> Scenario:
    """Build a Scenario from the parsed TOML `data`; `where` names the file in errors."""
    from .features import FEATURES, experiment_labels

    unknown = [k for k in data if k not in CORE_TABLES and k not in FEATURES]
    if unknown:
        raise ScenarioError(
            f"{where}: unknown table [{unknown[0]}]; core tables: {', '.join(CORE_TABLES)}; "
            f"features: {', '.join(FEATURES)}"
        )
    if "scenario" not in data:
        raise ScenarioError(f"{where}: missing table [scenario]")
    info = from_table(ScenarioInfo, data["scenario"], f"{where} [scenario]")
    ego_tables = data.get("ego", [])
    if not isinstance(ego_tables, list) or not ego_tables:
        raise ScenarioError(f"{where}: needs at least one [[ego]] table")
    egos = tuple(
        from_table(EgoSpec, t, f"{where} [[ego]] #{i + 1}") for i, t in enumerate(ego_tables)
    )
    ids = [e.id for e in egos]
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    if dupes:
        raise ScenarioError(f"{where}: ego id '{dupes[0]}' is used twice")
    sim = from_table(SimSettings, data.get("sim", {}), f"{where} [sim]")
    vehicle = from_table(VehicleParams, data.get("vehicle", {}), f"{where} [vehicle]")
    control = from_table(ControlSettings, data.get("control", {}), f"{where} [control]")
    v2x = from_table(V2xSettings, data.get("v2x", {}), f"{where} [v2x]")
    plant = from_table(PlantSettings, data.get("plant", {}), f"{where} [plant]")
    rsu_tables = data.get("rsu", [])
    if not isinstance(rsu_tables, list):
        raise ScenarioError(f"{where}: 'rsu' must be an array of tables ([[rsu]])")
    rsus = tuple(
        from_table(RsuSpec, r, f"{where} [[rsu]] #{i + 1}") for i, r in enumerate(rsu_tables)
    )
    features: dict[str, Any] = {}
    for key in data:
        if key in FEATURES:
            table = data[key]
            if not isinstance(table, dict):
                raise ScenarioError(f"{where}: [{key}] must be a table")
            features[key] = FEATURES[key].load(table, f"{where} [{key}]", egos)
            egos = FEATURES[key].prepare_egos(features[key], egos)
    labels = experiment_labels()
    if info.experiment:
        if info.experiment not in labels:
            raise ScenarioError(
                f"{where} [scenario]: experiment '{info.experiment}' is not a registered "
                f"experiment; known: {', '.join(labels)}"
            )
        if labels[info.experiment] not in features:
            raise ScenarioError(
                f"{where} [scenario]: experiment '{info.experiment}' needs its feature's table "
                f"[{labels[info.experiment]}] (without it, its metrics would not be computed)"
            )
    from planners.errors import PlannerError
    from planners.registry import check_planner_options

    typed = []
    for e in egos:  # options typed once, by the planner's settings fields
        try:
            opts = check_planner_options(e.planner, e.planner_options)
        except PlannerError as exc:
            raise ScenarioError(f"{where} [[ego]] '{e.id}': {exc}") from None
        typed.append(dataclasses.replace(e, planner_options=opts))
    egos = tuple(typed)
    variants = parse_variant_space(data.get("variants", {}), where)
    spaces_table = data.get("spaces", {})
    if not isinstance(spaces_table, dict) or not all(
        isinstance(v, dict) for v in spaces_table.values()
    ):
        raise ScenarioError(f"{where}: [spaces] must hold tables [spaces.NAME]")
    spaces = {k: parse_variant_space(v, where, f"[spaces.{k}]") for k, v in spaces_table.items()}
    scen = Scenario(
        name=name,
        folder=folder,
        info=info,
        egos=egos,
        sim=sim,
        vehicle=vehicle,
        control=control,
        v2x=v2x,
        rsus=rsus,
        features=features,
        plant=plant,
        variants=variants,
        spaces=spaces,
    )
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


def custom_scenario(
    net_file: Path,
    route: tuple[str, ...],
    traffic: tuple[Path, ...] = (),
    duration: float = 60.0,
    seed: int = 42,
    target_speed: float = 8.3,
    planner: str = "lane-follow",
    net: Any = None,
) -> Scenario:
    """A one-ego scenario on a user's own network, with the network's own traffic files.

    The net is read (plain or .gz) and the route checked edge by edge for passenger cars before
    anything runs, so bad input is one line (`cosim.routes.RouteInputError`, a ScenarioError)
    and never a run directory.

    :param net_file: the .net.xml or .net.xml.gz
    :param route: normal edge ids in driving order
    :param net: the same net already read by sumolib (`cosim.routes.read_sumo_net`), to not
        read a large net twice
    """
    from .routes import check_route, read_sumo_net

    net_file = Path(net_file).resolve()
    if net is None:
        net = read_sumo_net(net_file)
    if not route:
        raise ScenarioError("the route needs at least one edge id")
    check_route(net, route, "passenger")
    for t in traffic:
        if not Path(t).is_file():
            raise ScenarioError(f"route file '{t}' does not exist")
    info = ScenarioInfo(
        description=f"user network {net_file.name}",
        net=str(net_file),
        routes=tuple(str(Path(t).resolve()) for t in traffic),
        duration=duration,
        seed=seed,
    )
    ego = EgoSpec(
        id="EGO", route=tuple(route), target_speed=target_speed, depart_speed=0.0, planner=planner
    )
    return Scenario(
        name=net_file.name.split(".")[0], folder=net_file.parent, info=info, egos=(ego,)
    )
