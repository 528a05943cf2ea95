"""A drawn variant applied to a loaded scenario: a new `Scenario`, plus rewritten SUMO files.

Scenario settings change through `dataclasses.replace` / `Scenario.with_overrides` (friction,
seed, V2X loss and latency, sensor noise). Traffic changes are made where SUMO reads them: the
route and additional files are parsed, changed and written into the variant's work directory, and
the variant scenario points at those copies (files a variant does not touch stay where they are):

- `traffic_scale`: every `<flow>` / `<personFlow>`: `period` / s, `vehsPerHour`,
  `personsPerHour` and `number` * s, `probability` * s (at most 1), `period="exp(r)"` rate * s.
  Single vehicles and persons (the scripted actors of a scenario, e.g. the cut-in car) keep
  their timing: SUMO's own `--scale` would thin or duplicate them at random.
- `cut_in_time`: `depart` of the vehicles / persons named in `actors`.
- `vru_delay`: `depart` of persons and of vehicles whose vType is a pedestrian or bicycle, and
  `begin` / `end` of their flows (or only the elements named in `actors`).
- `vru_speed_factor`: `maxSpeed` and `desiredMaxSpeed` of pedestrian and bicycle vTypes and any
  `speed` of a walk.
- `bollard_dx`, `bollard_dy`: `x`, `y` of every POI of type "bollard".
- `ego_speed`, `ego_depart`: every ego's departure (and target) speed, its departure time;
  `planner_friction`: `[plant] planner_friction`; then each feature applies its own keys
  (`Feature.apply_variant`), and `drive_time` last sets the duration from the last departure.

Departures are re-sorted by time in every rewritten route file, as SUMO expects. A key the
scenario has nothing for (no flows, no such actor, no VRU, no bollards, V2X switched off) is a
`VariantSpaceError` from `check_space`, raised before a batch starts.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ..scenario import Scenario
from .errors import VariantSpaceError
from .space import VariantSpace

_DEPART_TAGS = ("vehicle", "trip", "person", "container")
_FLOW_TAGS = ("flow", "personFlow", "containerFlow")
_VRU_CLASSES = ("pedestrian", "bicycle")
_ROUTE_KEYS = ("traffic_scale", "cut_in_time", "vru_delay", "vru_speed_factor")
_BOLLARD_KEYS = ("bollard_dx", "bollard_dy")


@dataclass
class _Files:
    """The scenario's route / additional files, parsed."""

    routes: list[tuple[Path, ET.ElementTree]]
    additional: list[tuple[Path, ET.ElementTree]]

    @classmethod
    def read(cls, scenario: Scenario, routes: bool, additional: bool) -> "_Files":
        def parse(paths):
            out = []
            for p in paths:
                try:
                    out.append((p, ET.parse(p)))
                except ET.ParseError as exc:
                    raise VariantSpaceError(f"{p}: does not parse: {exc}") from None
            return out

        return cls(
            parse(scenario.route_files) if routes else [],
            parse(scenario.additional_files) if additional else [],
        )

    def vtypes(self) -> dict[str, ET.Element]:
        return {t.get("id"): t for _, tree in self.routes for t in tree.getroot().iter("vType")}

    def departures(self):
        """Every (element) that departs: vehicles, persons, flows, at the top level."""
        for _, tree in self.routes:
            for el in tree.getroot():
                if el.tag in _DEPART_TAGS or el.tag in _FLOW_TAGS:
                    yield el

    def bollards(self):
        for _, tree in self.additional:
            for el in tree.getroot().iter("poi"):
                if el.get("type") == "bollard":
                    yield el


def _is_vru(el: ET.Element, vtypes: dict[str, ET.Element]) -> bool:
    if el.tag in ("person", "personFlow"):
        return True
    vt = vtypes.get(el.get("type", "DEFAULT_VEHTYPE"))
    return vt is not None and vt.get("vClass") in _VRU_CLASSES


def _time(el: ET.Element) -> float:
    attr = "begin" if el.tag in _FLOW_TAGS else "depart"
    text = el.get(attr, "0")
    try:
        return float(text)
    except ValueError:
        return math.nan  # "triggered", "now", ...: left untouched


def _vru_targets(files: _Files, actors: tuple[str, ...]) -> list[ET.Element]:
    vtypes = files.vtypes()
    if actors:
        return _named(files, actors, "vru_delay")
    return [el for el in files.departures() if _is_vru(el, vtypes)]


def _named(files: _Files, actors: tuple[str, ...], key: str) -> list[ET.Element]:
    by_id = {el.get("id"): el for el in files.departures()}
    missing = [a for a in actors if a not in by_id]
    if missing:
        raise VariantSpaceError(
            f"'{key}': the route files have no vehicle or person "
            f"'{missing[0]}'; departing ids: {', '.join(sorted(by_id))}"
        )
    return [by_id[a] for a in actors]


def check_space(scenario: Scenario, space: VariantSpace | None = None) -> None:
    """Raise VariantSpaceError for a key that `scenario` has nothing to vary with, or a range
    that would make a departure time negative."""
    space = scenario.variants if space is None else space
    where = f"scenario '{scenario.name}' [variants]"
    keys = set(space.keys)
    files = _Files.read(scenario, bool(keys & set(_ROUTE_KEYS)), bool(keys & set(_BOLLARD_KEYS)))
    try:
        if "traffic_scale" in keys and not any(el.tag in _FLOW_TAGS for el in files.departures()):
            raise VariantSpaceError("'traffic_scale': the route files hold no flow or personFlow")
        if "cut_in_time" in keys:
            for el in _named(files, space.entry("cut_in_time").actors, "cut_in_time"):
                if el.tag in _FLOW_TAGS:
                    raise VariantSpaceError(
                        f"'cut_in_time': '{el.get('id')}' is a {el.tag}; it "
                        f"times single vehicles or persons"
                    )
        if "vru_delay" in keys:
            d = space.entry("vru_delay")
            targets = _vru_targets(files, d.actors)
            if not targets:
                raise VariantSpaceError("'vru_delay': the scenario has no pedestrians or cyclists")
            earliest = min((_time(el) for el in targets if math.isfinite(_time(el))), default=0.0)
            lo = d.bounds()[0]
            if earliest + lo < 0.0:
                raise VariantSpaceError(
                    f"'vru_delay' down to {lo:g} s is an impossible range: the "
                    f"first VRU departs at {earliest:g} s"
                )
        if "vru_speed_factor" in keys:
            vts = [t for t in files.vtypes().values() if t.get("vClass") in _VRU_CLASSES]
            if not vts:
                raise VariantSpaceError(
                    "'vru_speed_factor': the route files define no pedestrian or bicycle vType"
                )
            bare = [
                t.get("id")
                for t in vts
                if t.get("maxSpeed") is None and t.get("desiredMaxSpeed") is None
            ]
            if bare:
                raise VariantSpaceError(
                    f"'vru_speed_factor': vType '{bare[0]}' declares no "
                    f"maxSpeed or desiredMaxSpeed to scale"
                )
        if keys & set(_BOLLARD_KEYS):
            bollards = list(files.bollards())
            if not bollards:
                raise VariantSpaceError(
                    f"'{sorted(keys & set(_BOLLARD_KEYS))[0]}': the scenario "
                    f'has no bollards (POIs of type "bollard")'
                )
            if any(b.get("x") is None or b.get("y") is None for b in bollards):
                raise VariantSpaceError(
                    "bollards placed by lane position cannot be shifted; give them x and y"
                )
        from ..features import FEATURES

        for name, f in FEATURES.items():
            mine = sorted(keys & set(f.variant_keys))
            if mine and scenario.feature(name) is None:
                raise VariantSpaceError(
                    f"'{mine[0]}' is a key of the {name} feature; the scenario has no [{name}] table"
                )
            if mine:
                f.check_variant(scenario, space)
        if keys & {"v2x_loss", "v2x_latency"} and not scenario.v2x.enabled:
            raise VariantSpaceError(
                f"'{sorted(keys & {'v2x_loss', 'v2x_latency'})[0]}': the "
                f"scenario runs without V2X ([v2x] enabled = false)"
            )
    except VariantSpaceError as exc:
        raise VariantSpaceError(f"{where}: {exc}") from None


def _fmt(v: float) -> str:
    return f"{v:.6f}".rstrip("0").rstrip(".") if math.isfinite(v) else str(v)


def _scale_flow(el: ET.Element, s: float) -> None:
    period = el.get("period")
    if period is not None:
        if period.startswith("exp(") and period.endswith(")"):
            el.set("period", f"exp({_fmt(float(period[4:-1]) * s)})")
        else:
            el.set("period", _fmt(float(period) / s))
    for attr in ("vehsPerHour", "personsPerHour", "containersPerHour"):
        if el.get(attr) is not None:
            el.set(attr, _fmt(float(el.get(attr)) * s))
    if el.get("probability") is not None:
        el.set("probability", _fmt(min(1.0, float(el.get("probability")) * s)))
    if el.get("number") is not None:
        el.set("number", str(max(0, round(int(el.get("number")) * s))))


def _shift(el: ET.Element, d: float) -> None:
    attrs = ("begin", "end") if el.tag in _FLOW_TAGS else ("depart",)
    for attr in attrs:
        text = el.get(attr)
        if text is None:
            continue
        try:
            t = float(text)
        except ValueError:
            continue
        if t + d < 0.0:
            raise VariantSpaceError(f"vru_delay {d:g} s moves '{el.get('id')}' before t = 0")
        el.set(attr, _fmt(t + d))


def _sort_departures(root: ET.Element) -> None:
    """Stable sort of the departing elements by time; everything else stays first, in order."""
    kids = list(root)
    dep = [k for k in kids if k.tag in _DEPART_TAGS or k.tag in _FLOW_TAGS]
    rest = [k for k in kids if k not in dep]
    dep.sort(key=lambda k: _time(k) if math.isfinite(_time(k)) else math.inf)
    for k in kids:
        root.remove(k)
    root.extend(rest + dep)


def apply_variant(
    scenario: Scenario,
    params: dict[str, float | int],
    workdir: Path,
    space: VariantSpace | None = None,
) -> Scenario:
    """`scenario` with the variant `params` applied; changed SUMO files are written to `workdir`.

    :param params: {key: value} as drawn by `VariantSpace.draw`
    :param space: the space the values come from (for the actors of each key); default the
        scenario's own
    """
    space = scenario.variants if space is None else space
    unknown = [k for k in params if k not in space.keys]
    if unknown:
        raise VariantSpaceError(
            f"variant key '{unknown[0]}' is not in the variant space of "
            f"'{scenario.name}' ({', '.join(space.keys) or 'empty'})"
        )
    keys = set(params)
    files = _Files.read(scenario, bool(keys & set(_ROUTE_KEYS)), bool(keys & set(_BOLLARD_KEYS)))
    if "traffic_scale" in params:
        for el in files.departures():
            if el.tag in _FLOW_TAGS:
                _scale_flow(el, float(params["traffic_scale"]))
    if "cut_in_time" in params:
        for el in _named(files, space.entry("cut_in_time").actors, "cut_in_time"):
            el.set("depart", _fmt(float(params["cut_in_time"])))
    if "vru_delay" in params:
        for el in _vru_targets(files, space.entry("vru_delay").actors):
            _shift(el, float(params["vru_delay"]))
    if "vru_speed_factor" in params:
        f = float(params["vru_speed_factor"])
        for t in files.vtypes().values():
            if t.get("vClass") in _VRU_CLASSES:
                for attr in ("maxSpeed", "desiredMaxSpeed"):
                    if t.get(attr) is not None:
                        t.set(attr, _fmt(float(t.get(attr)) * f))
        for _, tree in files.routes:
            for walk in tree.getroot().iter("walk"):
                if walk.get("speed") is not None:
                    walk.set("speed", _fmt(float(walk.get("speed")) * f))
    dx, dy = float(params.get("bollard_dx", 0.0)), float(params.get("bollard_dy", 0.0))
    for b in files.bollards():
        b.set("x", _fmt(float(b.get("x")) + dx))
        b.set("y", _fmt(float(b.get("y")) + dy))

    workdir = Path(workdir)

    def write(parsed, originals):
        if not parsed:
            return originals
        workdir.mkdir(parents=True, exist_ok=True)
        out = []
        for i, (path, tree) in enumerate(parsed):
            if tree.getroot().tag == "routes":
                _sort_departures(tree.getroot())
            target = workdir / f"{i}-{path.name}"
            tree.write(target, encoding="UTF-8", xml_declaration=True)
            out.append(str(target.resolve()))
        return tuple(out)

    info = dataclasses.replace(
        scenario.info,
        routes=write(files.routes, scenario.info.routes),
        additional=write(files.additional, scenario.info.additional),
    )
    if "friction" in params:
        info = dataclasses.replace(info, friction=float(params["friction"]))
    if "sumo_seed" in params:
        info = dataclasses.replace(info, seed=int(params["sumo_seed"]))
    out = dataclasses.replace(scenario, info=info)
    out = out.with_overrides(v2x_loss=params.get("v2x_loss"), v2x_latency=params.get("v2x_latency"))
    if "sensor_noise" in params:
        out = dataclasses.replace(
            out, v2x=dataclasses.replace(out.v2x, sensor_noise=float(params["sensor_noise"]))
        )
    out = _apply_ego_keys(out, params)
    from ..features import FEATURES

    for name in out.features:  # the features' own keys, after the core's
        mine = {k: v for k, v in params.items() if k in FEATURES[name].variant_keys}
        if mine:
            out = FEATURES[name].apply_variant(out, mine, workdir)
    if "drive_time" in params:  # last: after every key that moves a departure
        last = max(e.depart for e in out.egos)
        info = dataclasses.replace(out.info, duration=last + float(params["drive_time"]))
        out = dataclasses.replace(out, info=info)
    return out


def _apply_ego_keys(scenario: Scenario, params: dict) -> Scenario:
    """`ego_speed`, `ego_depart` on every ego; `planner_friction` on the plant settings."""
    egos = []
    for e in scenario.egos:
        if "ego_speed" in params:
            v = float(params["ego_speed"])
            e = dataclasses.replace(e, depart_speed=v, target_speed=v)
        if "ego_depart" in params:
            e = dataclasses.replace(e, depart=float(params["ego_depart"]))
        egos.append(e)
    out = dataclasses.replace(scenario, egos=tuple(egos))
    if "planner_friction" in params:
        plant = dataclasses.replace(out.plant, planner_friction=float(params["planner_friction"]))
        out = dataclasses.replace(out, plant=plant)
    return out


def variant_scenarios(
    scenario: Scenario, space: VariantSpace, n: int, seed: int, workdir: Path
) -> list[tuple[dict, Scenario]]:
    """Variants 0 .. n-1 of `space` (seeded `seed`) applied to `scenario`: [(params, scenario)]
    (changed SUMO files go to `workdir/vNNNNN/`). What `cosim batch` runs, in this process."""
    check_space(scenario, space)
    out = []
    for i in range(n):
        params = space.draw(seed, i)
        out.append((params, apply_variant(scenario, params, Path(workdir) / f"v{i:05d}", space)))
    return out
