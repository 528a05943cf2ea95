"""Planner options onto settings dataclasses: the one converter behind every registered planner
(`registry.check_planner_options`, `registry.make_planner`).

An option is a field of one of the planner's settings dataclasses (the first class that has it,
in the registry's order). Its raw value comes from scenario.toml `[[ego]] planner_options`
(TOML int / float / bool / str), from `--option KEY=VALUE` / `--planner-option KEY=VALUE` (text),
or from Python callers; it is typed by the field's annotation:

- `float`: a number (an int becomes a float), or text that parses as one;
- `int`: an integer, a float or text with an integral value (20.0, "20", "20.0": the batch
  and the process planners pass numbers as floats or as their repr), nothing else;
- `bool`: true / false, or 1 / 0 as numbers or text (`True`, "false", "1", 1.0, ...);
- `str`: text (a path as text or an `os.PathLike`); `Path` fields get a `Path`;
- `Literal[...]`: one of the choices;
- `X | None`: None or "none", else an X;
- `tuple[X, ...]`: a list or tuple, or text "a,b,c" (optionally in () or []), each an X.

A value that is none of these raises `PlannerOptionError` with a one-line message naming the
planner, the option, the expected type and the value, e.g.
`planner 'mpcc': option 'steps' must be an integer, got '2.5'`; a name that no class has raises
`UnknownOptionError`, listing the options the planner takes.
"""

from __future__ import annotations

import dataclasses
import functools
import numbers
import os
import types
import typing
from pathlib import PurePath
from typing import Any, Mapping, Sequence

from .errors import PlannerOptionError, UnknownOptionError


class _Bad(Exception):
    """A value that does not convert; `expected` says what would have ("an integer")."""

    def __init__(self, expected: str) -> None:
        super().__init__(expected)
        self.expected = expected


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def option_hints(classes: Sequence[type]) -> dict[str, Any]:
    """Option name -> type annotation, over `classes` in order (the first class with a field of
    that name takes the option)."""
    out: dict[str, Any] = {}
    for cls in classes:
        hints = _hints(cls)
        for f in dataclasses.fields(cls):
            out.setdefault(f.name, hints[f.name])
    return out


def _number(value: Any) -> float:
    """A real number (not a bool) or text that parses as one, as a float."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            pass
    raise _Bad("a number")


def _integer(value: Any) -> int:
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return int(value)
    if isinstance(value, str):
        try:
            return int(value)
        except ValueError:
            pass
    try:
        x = _number(value)
    except _Bad:
        raise _Bad("an integer") from None
    if not x.is_integer():
        raise _Bad("an integer")
    return int(x)


def _boolean(value: Any) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.strip().lower() in ("true", "false"):
        return value.strip().lower() == "true"
    try:
        x = _number(value)
    except _Bad:
        x = None
    if x in (0.0, 1.0):
        return bool(x)
    raise _Bad("true or false (or 1 / 0)")


def _text(value: Any) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise _Bad("a string")


def _items(value: Any) -> list:
    """The elements of a list / tuple, or of text "a,b,c" (in () or [] or bare)."""
    if isinstance(value, (list, tuple)):
        return list(value)
    if isinstance(value, str):
        s = value.strip()
        if len(s) >= 2 and (s[0], s[-1]) in (("(", ")"), ("[", "]")):
            s = s[1:-1]
        parts = [p.strip() for p in s.split(",")]
        if parts and parts[-1] == "":  # "(1.0,)": a one-element tuple's repr
            parts.pop()
        return parts
    raise TypeError


def _convert(hint: Any, value: Any) -> Any:
    """`value` as type `hint`, or `_Bad` saying what was expected."""
    origin = typing.get_origin(hint)
    if hint is float:
        return _number(value)
    if hint is bool:
        return _boolean(value)
    if hint is int:
        return _integer(value)
    if hint is str:
        return _text(value)
    if isinstance(hint, type) and issubclass(hint, PurePath):
        return hint(_text(value))
    if origin is typing.Literal:
        choices = typing.get_args(hint)
        for c in choices:
            if type(value) is type(c) and value == c:
                return c
        if isinstance(value, str):
            for c in choices:
                try:
                    if _convert(type(c), value.strip()) == c:
                        return c
                except _Bad:
                    pass
        raise _Bad("one of " + ", ".join(repr(c) for c in choices))
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if type(None) in args and (
            value is None or (isinstance(value, str) and value.strip().lower() == "none")
        ):
            return None
        members = [a for a in args if a is not type(None)]
        members.sort(key=lambda a: a is str)  # text takes anything: try it last
        expected = []
        for a in members:
            try:
                return _convert(a, value)
            except _Bad as bad:
                expected.append(bad.expected)
        if type(None) in args:
            expected.append("none")
        raise _Bad(" or ".join(expected))
    if hint is tuple or origin is tuple:
        args = typing.get_args(hint)
        try:
            items = _items(value)
        except TypeError:
            raise _Bad("a list") from None
        if len(args) == 2 and args[1] is Ellipsis:
            kinds = [args[0]] * len(items)
        elif args:
            if len(args) != len(items):
                raise _Bad(f"a list of {len(args)}")
            kinds = list(args)
        else:  # a bare `tuple` field holds numbers
            kinds = [float] * len(items)
        try:
            return tuple(_convert(k, v) for k, v in zip(kinds, items))
        except _Bad as bad:
            raise _Bad(f"a list, each {bad.expected}") from None
    raise _Bad(f"something settable ({hint!r} is not a planner option type)")


def convert_value(planner: str, option: str, hint: Any, value: Any) -> Any:
    """`value` typed as `hint`; PlannerOptionError naming planner, option, type and value."""
    try:
        return _convert(hint, value)
    except _Bad as bad:
        raise PlannerOptionError(
            f"planner '{planner}': option '{option}' must be {bad.expected}, got {value!r}"
        ) from None


def convert_options(
    planner: str, classes: Sequence[type], options: Mapping[str, Any]
) -> dict[str, Any]:
    """The options of planner `planner` (whose settings dataclasses are `classes`) typed by
    their fields; UnknownOptionError for a name no class has, PlannerOptionError for a value
    that does not convert."""
    hints = option_hints(classes)
    for k in options:
        if k not in hints:
            raise UnknownOptionError(
                f"planner '{planner}' has no option '{k}'; options: "
                + (", ".join(sorted(hints)) or "(none)")
            )
    return {k: convert_value(planner, k, hints[k], v) for k, v in options.items()}


def settings_instances(
    planner: str, options: Mapping[str, Any], *classes: type
) -> tuple[list, dict[str, Any]]:
    """One instance of each settings class from the (typed) options naming its fields, and the
    options left over. A class's own check of its values (`__post_init__`) failing raises
    PlannerOptionError."""
    left = dict(options)
    out = []
    for cls in classes:
        mine = {f.name: left.pop(f.name) for f in dataclasses.fields(cls) if f.name in left}
        try:
            out.append(cls(**mine))
        except ValueError as exc:
            raise PlannerOptionError(f"planner '{planner}': {exc}") from None
    return out, left
