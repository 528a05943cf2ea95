"""Strict construction of frozen settings dataclasses from TOML tables.

Unknown keys are rejected with a message naming the file, the table, the key and the allowed
keys; values of the wrong type are rejected the same way. Nothing here probes dicts with
`if "x" in cfg`: a table either maps onto its dataclass or the load fails.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

from .errors import ScenarioError

T = TypeVar("T")


def _convert(value: Any, hint: Any, where: str) -> Any:
    if hint is Any:  # typed later by its consumer (e.g. planner options, by the planner)
        return value
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:  # Optional[X]: a value given in the file is an X
            return _convert(value, args[0], where)
        if set(args) == {float, str}:  # a number or a text
            return value if isinstance(value, str) else _convert(value, float, where)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{where} must be a number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{where} must be an integer, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where} must be true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where} must be a string, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, list):
            raise ScenarioError(f"{where} must be a list, got {value!r}")
        return tuple(_convert(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
    if origin is typing.Literal:
        allowed = typing.get_args(hint)
        if value not in allowed:
            raise ScenarioError(
                f"{where} must be one of {', '.join(map(repr, allowed))}, got {value!r}"
            )
        return value
    if origin is dict:
        kt, vt = typing.get_args(hint)
        if not isinstance(value, dict):
            raise ScenarioError(f"{where} must be a table, got {value!r}")
        return {
            _convert(k, kt, f"{where} key"): _convert(v, vt, f"{where}.{k}")
            for k, v in value.items()
        }
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ScenarioError(f"{where} must be a table, got {value!r}")
        return from_table(hint, value, where)
    raise TypeError(f"settings_io cannot convert to {hint!r} ({where})")


def from_table(cls: type[T], table: dict[str, Any], where: str, **extra: Any) -> T:
    """Build dataclass `cls` from a TOML table; `where` names the file and table for errors.

    `extra` supplies fields that do not come from the file (e.g. a scenario's folder).
    """
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init and f.name not in extra]
    unknown = [k for k in table if k not in names]
    if unknown:
        raise ScenarioError(
            f"{where}: unknown key '{unknown[0]}'; allowed keys: {', '.join(names)}"
        )
    kwargs = dict(extra)
    for f in dataclasses.fields(cls):
        if f.name in table:
            kwargs[f.name] = _convert(table[f.name], hints[f.name], f"{where}: '{f.name}'")
        elif (
            f.name not in extra
            and f.default is dataclasses.MISSING
            and f.default_factory is dataclasses.MISSING
        ):
            raise ScenarioError(f"{where}: missing key '{f.name}'")
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def to_plain(obj: Any) -> Any:
    """Dataclasses, tuples, paths and enums as JSON-ready values (for the run's settings file)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): to_plain(v) for k, v in obj.items()}
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "value") and not isinstance(obj, (int, float, str)):
        return obj.value
    return obj
