"""Strict construction of config dataclasses from nested dicts (gym.make kwargs).

Every error is a ``ValueError`` whose message starts with the full dotted key
(e.g. ``sensors.lidar.channels``), so a user sees which kwarg to fix before any
scene is built.
"""
from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any, Mapping, TypeVar

T = TypeVar("T")


def config_error(key: str, message: str) -> ValueError:
    """The one error type configs raise: ``"<key>: <message>"``."""
    return ValueError(f"{key}: {message}")


def _coerce(key: str, value: Any, annotation: Any) -> Any:
    """Check ``value`` against a simple annotation (bool, int, float, str, tuples thereof,
    Optional[...]) and normalise it (int -> float, list -> tuple)."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Union:
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(key, value, inner[0])
    if annotation is bool:
        if not isinstance(value, bool):
            raise config_error(key, f"expected a bool, got {type(value).__name__} {value!r}")
        return value
    if annotation is int:
        # bool is an int subclass; True as a resolution is a mistake, not a 1.
        if isinstance(value, bool) or not isinstance(value, int):
            raise config_error(key, f"expected an int, got {type(value).__name__} {value!r}")
        return value
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise config_error(key, f"expected a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):
            raise config_error(key, f"must be finite, got {value!r}")
        return float(value)
    if annotation is dict:
        if not isinstance(value, Mapping):
            raise config_error(key, f"expected a dict, got {type(value).__name__} {value!r}")
        return dict(value)
    if annotation is str:
        if not isinstance(value, str):
            raise config_error(key, f"expected a string, got {type(value).__name__} {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise config_error(key, f"expected a list of {len(args)} values, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{key}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(value) != len(args):
            raise config_error(key, f"expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(f"{key}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args)))
    raise TypeError(f"{key}: unsupported annotation {annotation!r}")


def from_dict(cls: type[T], data: Mapping[str, Any] | None, prefix: str) -> T:
    """Build dataclass ``cls`` from ``data``: unknown keys and wrong types raise
    ``ValueError`` naming ``prefix.field``; then ``cls.validate(prefix)`` checks ranges."""
    if data is None:
        data = {}
    if isinstance(data, cls):
        data = dataclasses.asdict(data)
    if not isinstance(data, Mapping):
        raise config_error(prefix, f"expected a dict, got {type(data).__name__} {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise config_error(
            f"{prefix}.{unknown[0]}", f"unknown key (valid keys: {', '.join(sorted(fields))})"
        )
    kwargs = {name: _coerce(f"{prefix}.{name}", value, hints[name]) for name, value in data.items()}
    obj = cls(**kwargs)
    validate = getattr(obj, "validate", None)
    if validate is not None:
        validate(prefix)
    return obj


def require(cond: bool, key: str, message: str) -> None:
    """Raise a named config error unless ``cond``."""
    if not cond:
        raise config_error(key, message)
