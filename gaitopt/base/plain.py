"""Settings and other dataclasses as plain data (what JSON holds) and back: the
saved results carry the settings they were made with (docs/problem-files.md).

Enums are written as their values, tuples as lists, nested dataclasses as
objects.  JSON has no infinity or NaN, so non-finite numbers are written as the
strings "inf", "-inf" and "nan" (a tolerance of inf is a setting, not a gap).
Reading back follows the fields' annotations and lets the dataclass validate
its values as it does any settings.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing


class PlainDataError(ValueError):
    """Plain data that is not the dataclass asked for (an unknown field, a wrong type)."""


def to_plain(value):
    """`value` as JSON-able data (module docstring)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, dict):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):   # numpy scalars
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def from_plain(cls, data, where: str = ""):
    """The dataclass `cls` from plain data written by `to_plain`; a field missing from
    `data` takes its default.  PlainDataError names the first field that does not fit."""
    where = where or cls.__name__
    if not isinstance(data, dict):
        raise PlainDataError(f"{where}: expected an object of {cls.__name__}'s fields, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - names)
    if unknown:
        raise PlainDataError(f"{where}.{unknown[0]}: not a field of {cls.__name__}")
    values = {name: _convert(hints[name], value, f"{where}.{name}") for name, value in data.items()}
    try:
        return cls(**values)
    except (TypeError, ValueError) as error:   # the dataclass' own validation
        raise PlainDataError(f"{where}: {error}") from None


def _convert(kind, value, where: str):
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(kind)
        if value is None and type(None) in options:
            return None
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return _convert(option, value, where)
            except PlainDataError as error:
                errors.append(error)
        raise errors[0]
    if origin is tuple:
        args = typing.get_args(kind)
        if not isinstance(value, list):
            raise PlainDataError(f"{where}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise PlainDataError(f"{where}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if isinstance(kind, type) and dataclasses.is_dataclass(kind):
        return from_plain(kind, value, where)
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        try:
            return kind(value)
        except ValueError:
            raise PlainDataError(f"{where}: {value!r} is not one of "
                                 + ", ".join(repr(m.value) for m in kind)) from None
    if kind is bool:
        if not isinstance(value, bool):
            raise PlainDataError(f"{where}: expected true or false, got {value!r}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise PlainDataError(f"{where}: expected an integer, got {value!r}")
        return value
    if kind is float:
        if isinstance(value, str) and value in ("inf", "-inf", "nan"):
            return float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise PlainDataError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if kind is str:
        if not isinstance(value, str):
            raise PlainDataError(f"{where}: expected text, got {value!r}")
        return value
    return value
