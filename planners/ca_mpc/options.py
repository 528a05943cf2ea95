"""Planner options (registry `options`, scenario.toml `planner_options`, `--option KEY=VALUE`)
onto the EXP1 settings dataclasses, by each field's type: numbers for floats, whole numbers for
ints, 0 / 1 for booleans, text for names and files. `weights_file` loads a weights file first;
weight options given beside it override its values.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from typing import Mapping

from .settings import CaMpcSettings, CaMpcWeights, load_weights


class PlannerOptionError(ValueError):
    """An option value of the wrong kind, or out of range."""


@dataclass(frozen=True)
class FileOptions:
    weights_file: str = ""
    """Weights file (TOML, `[weights]` table) to start from; "" = Table 1's values."""


def _value(cls, name: str, hint, value):
    if typing.get_origin(hint) is typing.Literal:
        if value not in typing.get_args(hint):
            raise PlannerOptionError(
                f"option '{name}' must be one of {', '.join(typing.get_args(hint))}, got {value!r}"
            )
        return value
    if hint is tuple or typing.get_origin(hint) is tuple:
        raise PlannerOptionError(
            f"option '{name}' is a list of numbers: set it in the settings, not as a planner option"
        )
    if hint is str:
        return str(value)
    if isinstance(value, str):
        raise PlannerOptionError(f"option '{name}' must be a number, got {value!r}")
    if hint is bool:
        if value not in (0, 1):
            raise PlannerOptionError(f"option '{name}' must be 0 or 1, got {value!r}")
        return bool(value)
    if hint is int:
        if float(value) != int(value):
            raise PlannerOptionError(f"option '{name}' must be a whole number, got {value!r}")
        return int(value)
    return float(value)


def split_options(options: Mapping[str, float | str], *classes) -> tuple[list, dict]:
    """One instance of each settings class from the options that name its fields; the rest."""
    left = dict(options)
    out = []
    for cls in classes:
        hints = typing.get_type_hints(cls)
        mine = {}
        for f in dataclasses.fields(cls):
            if f.name in left:
                mine[f.name] = _value(cls, f.name, hints[f.name], left.pop(f.name))
        if (
            cls is CaMpcWeights
            and out
            and isinstance(out[-1], FileOptions)
            and out[-1].weights_file
        ):
            base = load_weights(out[-1].weights_file)
            out.append(dataclasses.replace(base, **mine))
            continue
        try:
            out.append(cls(**mine))
        except ValueError as exc:
            raise PlannerOptionError(str(exc)) from None
    return out, left


def ca_mpc_settings(options: Mapping[str, float | str]) -> tuple[CaMpcSettings, CaMpcWeights, dict]:
    (settings, _, weights), left = split_options(options, CaMpcSettings, FileOptions, CaMpcWeights)
    return settings, weights, left
