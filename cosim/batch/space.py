"""The variant space of a scenario: the `[variants]` table of its `scenario.toml`.

Each key names one thing a variant changes and maps onto what the scenario and SUMO really
offer (see `cosim.batch.apply` for how each is applied):

| key | unit | what it changes |
|---|---|---|
| `traffic_scale` | - | rate of every `<flow>` / `<personFlow>` in the route files (period / scale) |
| `cut_in_time` | s | departure time of the cut-in vehicle(s) named in `actors` |
| `vru_delay` | s | shift of the departure of the VRUs (persons, bicycles; or those in `actors`) |
| `vru_speed_factor` | - | factor on maxSpeed / desiredMaxSpeed of pedestrian and bicycle vTypes |
| `friction` | - | tyre-road friction mu (`[scenario] friction`) |
| `bollard_dx` | m | shift of every bollard along the net's x axis |
| `bollard_dy` | m | shift of every bollard along the net's y axis |
| `v2x_loss` | - | V2X message loss probability (as `cosim run --v2x-loss`) |
| `v2x_latency` | s | mean one-way V2X latency (as `cosim run --v2x-latency-ms`, in s) |
| `sensor_noise` | m | position noise of the perception sensors, 1 sigma |
| `sumo_seed` | - | SUMO's --seed and the run's numpy seed (`[scenario] seed`) |
| `ego_speed` | m/s | every ego's `depart_speed` and `target_speed` |
| `ego_depart` | s | every ego's `depart` time |
| `drive_time` | s | `[scenario] duration` becomes the last ego's departure plus this |
| `planner_friction` | - | the friction the planners are told (`[plant] planner_friction`) |

Features add keys of their own (`cosim features` lists them), applied after the core's: e.g.
`zebra_lead_time` (VRU) and `step_out_gap_share` (evasion). A scenario may hold named spaces
beside `[variants]`, as `[spaces.NAME]` tables of the same form (`cosim batch --space NAME`).

Each value is a distribution, an inline table with exactly one of

- `uniform = [lo, hi]` (lo < hi),
- `normal = [mean, std]` (std > 0) with an optional `clip = [lo, hi]`,
- `integers = [lo, hi]` (inclusive, lo <= hi),
- `choice = [a, b, ...]` (at least one value),
- `fixed = v`,

plus `actors = ["id", ...]` for the keys that act on named SUMO road users. Every value a
distribution can produce must lie in its key's domain (a friction of 2, a loss of -0.1 or a
negative latency are impossible and fail the load; a normal is clipped to the domain).

Draws are independent of the batch size and of each other: variant i's value of key k comes from
`numpy.random.default_rng([seed, i, crc32(k)])`, so variant 7 of a batch of 10 is variant 7 of a
batch of 1,000, `--resume` and subsets stay stable, and adding a key does not change the others.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .errors import VariantSpaceError

Kind = Literal["float", "int"]


@dataclass(frozen=True)
class KeySpec:
    """One key of the variant vocabulary."""

    unit: str
    """Unit of the value, "-" for dimensionless."""
    lo: float
    """Smallest value allowed (inclusive unless `lo_open`)."""
    hi: float
    """Largest value allowed (inclusive)."""
    help: str
    kind: Kind = "float"
    lo_open: bool = False
    """The domain excludes `lo` itself (e.g. friction > 0)."""
    actors: Literal["none", "optional", "required"] = "none"
    """Whether the entry names SUMO road users in `actors`."""

    def contains(self, v: float) -> bool:
        if not math.isfinite(v):
            return False
        above = v > self.lo if self.lo_open else v >= self.lo
        return above and v <= self.hi

    def domain(self) -> str:
        return f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}]"


VARIANT_KEYS: dict[str, KeySpec] = {
    "traffic_scale": KeySpec(
        "-", 0.0, 10.0, "factor on the rate of every flow and personFlow", lo_open=True
    ),
    "cut_in_time": KeySpec(
        "s", 0.0, 3600.0, "departure time of the cut-in vehicle(s) in actors", actors="required"
    ),
    "vru_delay": KeySpec(
        "s", -3600.0, 3600.0, "shift of the VRUs' departure times", actors="optional"
    ),
    "vru_speed_factor": KeySpec(
        "-", 0.0, 3.0, "factor on pedestrian and bicycle vType speeds", lo_open=True
    ),
    "friction": KeySpec("-", 0.0, 1.5, "tyre-road friction coefficient mu", lo_open=True),
    "bollard_dx": KeySpec("m", -100.0, 100.0, "shift of every bollard along x"),
    "bollard_dy": KeySpec("m", -10.0, 10.0, "shift of every bollard along y"),
    "v2x_loss": KeySpec("-", 0.0, 1.0, "V2X message loss probability"),
    "v2x_latency": KeySpec("s", 0.0, 1.0, "mean one-way V2X latency"),
    "sensor_noise": KeySpec("m", 0.0, 5.0, "perception position noise, 1 sigma per axis"),
    "sumo_seed": KeySpec("-", 0, 2**31 - 1, "SUMO --seed and the run's numpy seed", kind="int"),
    "ego_speed": KeySpec("m/s", 0.0, 70.0, "every ego's departure and target speed", lo_open=True),
    "ego_depart": KeySpec("s", 0.0, 3600.0, "every ego's departure time"),
    "drive_time": KeySpec(
        "s", 0.0, 3600.0, "the run ends this long after the last ego departs", lo_open=True
    ),
    "planner_friction": KeySpec(
        "-", 0.0, 1.5, "the friction the planners are told ([plant] planner_friction)", lo_open=True
    ),
}
"""The core keys a `[variants]` table may hold; each feature adds its own
(`cosim.features.base.Feature.variant_keys`, e.g. the VRU feature's `zebra_lead_time`)."""


def variant_keys() -> dict[str, KeySpec]:
    """Every key a variant space may hold: the core's and every registered feature's."""
    from ..features import FEATURES

    out = dict(VARIANT_KEYS)
    for f in FEATURES.values():
        out.update(f.variant_keys)
    return out


def key_spec(key: str) -> KeySpec:
    return variant_keys()[key]


_FORMS = ("uniform", "normal", "integers", "choice", "fixed")


@dataclass(frozen=True)
class Distribution:
    """One entry of a `[variants]` table."""

    key: str
    form: Literal["uniform", "normal", "integers", "choice", "fixed"]
    args: tuple[float, ...]
    """uniform / integers: (lo, hi); normal: (mean, std); choice: the values; fixed: (v,)."""
    clip: tuple[float, float] | None = None
    """normal only: the draw is clipped to this interval (and always to the key's domain)."""
    actors: tuple[str, ...] = ()

    def draw(self, rng: np.random.Generator) -> float | int:
        spec = key_spec(self.key)
        if self.form == "uniform":
            v: float | int = float(rng.uniform(self.args[0], self.args[1]))
        elif self.form == "normal":
            v = float(rng.normal(self.args[0], self.args[1]))
            lo, hi = self.clip if self.clip is not None else (spec.lo, spec.hi)
            v = min(max(v, lo), hi)
            if spec.lo_open and v <= spec.lo:
                v = math.nextafter(spec.lo, math.inf)
        elif self.form == "integers":
            v = int(rng.integers(int(self.args[0]), int(self.args[1]), endpoint=True))
        elif self.form == "choice":
            v = self.args[int(rng.integers(0, len(self.args)))]
        else:
            v = self.args[0]
        return int(v) if spec.kind == "int" else float(v)

    def bounds(self) -> tuple[float, float]:
        """The smallest and largest value a draw can take."""
        if self.form == "normal":
            spec = key_spec(self.key)
            return self.clip if self.clip is not None else (spec.lo, spec.hi)
        return min(self.args), max(self.args)


@dataclass(frozen=True)
class VariantSpace:
    """A scenario's `[variants]` table, parsed and checked."""

    entries: tuple[Distribution, ...] = ()

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(d.key for d in self.entries)

    def __bool__(self) -> bool:
        return bool(self.entries)

    def entry(self, key: str) -> Distribution:
        for d in self.entries:
            if d.key == key:
                return d
        raise KeyError(key)

    def draw(self, seed: int, index: int) -> dict[str, float | int]:
        """Variant `index` of the batch seeded `seed`: {key: value}, in the table's key order."""
        if index < 0:
            raise ValueError(f"variant index must be >= 0, got {index}")
        return {
            d.key: d.draw(np.random.default_rng([seed, index, zlib.crc32(d.key.encode())]))
            for d in self.entries
        }

    def with_fixed(self, **values: float) -> "VariantSpace":
        """The space with these keys fixed to a value (added where the space lacks them)."""
        entries = [d for d in self.entries if d.key not in values]
        for k, v in values.items():
            spec = key_spec(k)
            if not spec.contains(float(v)):
                raise VariantSpaceError(f"'{k}' = {v:g} is outside its domain {spec.domain()}")
            entries.append(Distribution(key=k, form="fixed", args=(v,)))
        return VariantSpace(tuple(entries))

    def to_plain(self) -> dict[str, dict[str, Any]]:
        """The table as TOML-shaped data (for batch.json)."""
        out: dict[str, dict[str, Any]] = {}
        for d in self.entries:
            e: dict[str, Any] = {d.form: d.args[0] if d.form == "fixed" else list(d.args)}
            if d.clip is not None:
                e["clip"] = list(d.clip)
            if d.actors:
                e["actors"] = list(d.actors)
            out[d.key] = e
        return out


def _numbers(value: Any, where: str) -> tuple[float, ...]:
    if not isinstance(value, list) or not value:
        raise VariantSpaceError(f"{where} must be a non-empty list of numbers, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise VariantSpaceError(f"{where} must hold finite numbers, got {v!r}")
        out.append(v)
    return tuple(out)


def _parse_entry(key: str, entry: Any, where: str) -> Distribution:
    where = f"{where}: '{key}'"
    keys = variant_keys()
    if key not in keys:
        raise VariantSpaceError(f"{where} is not a variant key; allowed keys: {', '.join(keys)}")
    spec = keys[key]
    if not isinstance(entry, dict):
        raise VariantSpaceError(
            f"{where} must be an inline table such as {{ uniform = [lo, hi] }}, got {entry!r}"
        )
    allowed = (*_FORMS, "clip", "actors")
    unknown = [k for k in entry if k not in allowed]
    if unknown:
        raise VariantSpaceError(
            f"{where}: unknown field '{unknown[0]}'; allowed fields: {', '.join(allowed)}"
        )
    forms = [k for k in _FORMS if k in entry]
    if len(forms) != 1:
        raise VariantSpaceError(
            f"{where} needs exactly one of {', '.join(_FORMS)}"
            f"{'' if not forms else ', got ' + ' and '.join(forms)}"
        )
    form = forms[0]
    raw = entry[form]
    args = _numbers([raw] if form == "fixed" else raw, f"{where}.{form}")
    if form in ("uniform", "normal", "integers") and len(args) != 2:
        raise VariantSpaceError(f"{where}.{form} needs two numbers, got {len(args)}")
    if form == "fixed" and isinstance(raw, list):
        raise VariantSpaceError(f"{where}.fixed takes one number, got a list")
    if spec.kind == "int":
        if form in ("uniform", "normal"):
            raise VariantSpaceError(
                f"{where} is an integer; use integers = [lo, hi], "
                f"choice = [...] or fixed = n, not {form}"
            )
        if any(not isinstance(a, int) for a in args):
            raise VariantSpaceError(f"{where}.{form} must hold integers, got {list(args)}")
    elif form == "integers":
        raise VariantSpaceError(f"{where} is a real number; use uniform, normal, choice or fixed")
    if form == "uniform" and not args[0] < args[1]:
        raise VariantSpaceError(
            f"{where}.uniform = [{args[0]:g}, {args[1]:g}] is an impossible "
            f"range: lo must be < hi (use fixed for one value)"
        )
    if form == "integers" and not args[0] <= args[1]:
        raise VariantSpaceError(
            f"{where}.integers = [{args[0]}, {args[1]}] is an impossible range: lo must be <= hi"
        )
    if form == "normal" and not args[1] > 0.0:
        raise VariantSpaceError(f"{where}.normal = [{args[0]:g}, {args[1]:g}]: std must be > 0")
    clip = None
    if "clip" in entry:
        if form != "normal":
            raise VariantSpaceError(f"{where}: clip applies to normal only")
        c = _numbers(entry["clip"], f"{where}.clip")
        if len(c) != 2 or not c[0] < c[1]:
            raise VariantSpaceError(f"{where}.clip must be [lo, hi] with lo < hi, got {list(c)}")
        if not c[0] <= args[0] <= c[1]:
            raise VariantSpaceError(f"{where}: the mean {args[0]:g} lies outside clip {list(c)}")
        clip = (float(c[0]), float(c[1]))
    points = list(clip) if clip is not None else ([args[0]] if form == "normal" else list(args))
    bad = [p for p in points if not spec.contains(float(p))]
    if bad:
        raise VariantSpaceError(
            f"{where}: {bad[0]:g} is outside the key's domain {spec.domain()} "
            f"[{spec.unit}] ({spec.help})"
        )
    actors: tuple[str, ...] = ()
    if "actors" in entry:
        if spec.actors == "none":
            raise VariantSpaceError(f"{where} takes no actors")
        a = entry["actors"]
        if not isinstance(a, list) or not a or not all(isinstance(x, str) and x for x in a):
            raise VariantSpaceError(
                f"{where}.actors must be a non-empty list of SUMO ids, got {a!r}"
            )
        actors = tuple(a)
    elif spec.actors == "required":
        raise VariantSpaceError(
            f'{where} needs actors = ["vehicle id", ...] (which road users it times)'
        )
    return Distribution(key=key, form=form, args=tuple(args), clip=clip, actors=actors)


def parse_variant_space(table: Any, where: str, label: str = "[variants]") -> VariantSpace:
    """Parse a `[variants]` (or `[spaces.NAME]`) table; `where` names the file in errors."""
    where = f"{where} {label}"
    if not isinstance(table, dict):
        raise VariantSpaceError(f"{where} must be a table, got {table!r}")
    return VariantSpace(tuple(_parse_entry(k, v, where) for k, v in table.items()))


@dataclass(frozen=True)
class Variant:
    """One drawn variant of a batch."""

    index: int
    params: dict[str, float | int] = field(default_factory=dict)

    @property
    def id(self) -> str:
        return f"v{self.index:05d}"
