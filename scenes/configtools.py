"""Strict construction of config dataclasses from nested plain data (gym.make kwargs, YAML,
command-line overrides), shared by every config: town specs, env, sensor, vehicle and traffic
configs, the fusion model, training. It lives in ``scenes``, the bottom layer, so that every
package can use it (pure Python, no numpy).

Every error is a ``ValueError`` whose message starts with the full dotted key
(e.g. ``sensors.lidar.channels`` or ``pointnet2.levels[0].npoint``), so a user sees which
value to fix before any scene is built. Types are checked strictly (``True`` is no int, a
string is no number); range checks live in each dataclass's ``validate(prefix)``.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import types
import typing
from typing import Any, Mapping, TypeVar

T = TypeVar("T")


def config_error(key: str, message: str) -> ValueError:
    """The one error type configs raise: ``"<key>: <message>"``."""
    return ValueError(f"{key}: {message}")


def require(cond: bool, key: str, message: str) -> None:
    """Raise a named config error unless ``cond``."""
    if not cond:
        raise config_error(key, message)


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _coerce(key: str, value: Any, annotation: Any) -> Any:
    """Check ``value`` against ``annotation`` (bool, int, float, str, dict, dataclasses, tuples
    and Optional / unions of these) and normalise it (int -> float, list -> tuple, dict ->
    dataclass)."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        errors = []
        for alternative in inner:  # the first alternative that takes the value, in declared order
            try:
                return _coerce(key, value, alternative)
            except ValueError as e:
                errors.append(str(e).removeprefix(f"{key}: "))
        if len(inner) == 1:
            raise config_error(key, errors[0])
        names = " or ".join(getattr(a, "__name__", str(a)) for a in inner)
        raise config_error(key, f"expected {names}, got {type(value).__name__} {value!r}")
    if dataclasses.is_dataclass(annotation):
        return from_dict(annotation, value, key, validate=False)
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
    if annotation is dict or origin is dict:
        if not isinstance(value, Mapping):
            raise config_error(key, f"expected a dict, got {type(value).__name__} {value!r}")
        return dict(value)
    if annotation is str:
        if not isinstance(value, str):
            raise config_error(key, f"expected a string, got {type(value).__name__} {value!r}")
        return value
    if origin is tuple:
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise config_error(key, f"expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{key}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(value) != len(args):
            raise config_error(key, f"expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(f"{key}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args)))
    raise TypeError(f"{key}: unsupported annotation {annotation!r}")


def from_dict(cls: type[T], data: Mapping[str, Any] | T | None, prefix: str = "", validate: bool = True) -> T:
    """Build dataclass ``cls`` from ``data`` (a mapping, an instance, or None for the defaults):
    unknown keys, missing required fields and wrong types raise ``ValueError`` naming
    ``prefix.field``; nested dataclasses are built the same way. Then, when ``validate``,
    ``cls.validate(prefix)`` checks ranges (configs that validate themselves on construction
    pass ``validate=False``)."""
    if data is None:
        data = {}
    if isinstance(data, cls):
        data = dataclasses.asdict(data)
    if not isinstance(data, Mapping):
        raise config_error(prefix or cls.__name__, f"expected a dict, got {type(data).__name__} {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields), key=str)
    if unknown:
        raise config_error(_join(prefix, str(unknown[0])), f"unknown key (valid keys: {', '.join(sorted(fields))})")
    kwargs = {name: _coerce(_join(prefix, name), value, hints[name]) for name, value in data.items()}
    missing = [n for n, f in fields.items() if n not in kwargs and f.default is dataclasses.MISSING
               and f.default_factory is dataclasses.MISSING]
    if missing:
        raise config_error(_join(prefix, missing[0]), "missing")
    obj = cls(**kwargs)
    _refuse_settings_of_a_section_that_is_off(obj, fields, kwargs, prefix)
    if validate and hasattr(obj, "validate"):
        obj.validate(prefix)
    return obj


def _refuse_settings_of_a_section_that_is_off(obj: Any, fields: Mapping[str, dataclasses.Field],
                                              given: Mapping[str, Any], prefix: str) -> None:
    """A section that is off by default (an ``enabled`` field defaulting to False: the radar, the
    semantic camera, weather, walkers ...) left off while other settings of it were given: those
    settings would do nothing, silently. Refused, naming the first, rather than turned on, so a
    run's sensors and world never change without ``enabled`` saying so."""
    flag = fields.get("enabled")
    if flag is None or flag.default is not False or getattr(obj, "enabled", True):
        return
    for name, value in given.items():
        if name == "enabled" or name in getattr(type(obj), "ACTIVE_WHEN_OFF", ()):
            continue
        field = fields[name]
        default = field.default if field.default is not dataclasses.MISSING else (
            field.default_factory() if field.default_factory is not dataclasses.MISSING else dataclasses.MISSING)
        if value != default:
            section = prefix or type(obj).__name__
            raise config_error(_join(prefix, name), f"set while {section} is off (enabled defaults to false): "
                               f"add {section}.enabled=true, or leave the setting out")


def to_plain(cfg: Any) -> Any:
    """A config (or part of one) as YAML-ready dicts, lists and scalars."""
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        return {f.name: to_plain(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)}
    if isinstance(cfg, Mapping):
        return {k: to_plain(v) for k, v in cfg.items()}
    if isinstance(cfg, (list, tuple)):
        return [to_plain(v) for v in cfg]
    return cfg


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``["algorithm.batch_size=64", "env.kwargs.town=Town02"]`` -> nested dict (values as YAML)."""
    import yaml

    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise config_error(item, "an override must look like key.path=value")
        key, raw = item.split("=", 1)
        parts = key.strip().split(".")
        if not all(parts):
            raise config_error(key, "empty component in the dotted key")
        node = out
        for part in parts[:-1]:
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise config_error(key, f"{part} is set both as a value and as a section")
            node = nxt
        node[parts[-1]] = yaml.safe_load(raw)
    return out


def deep_update(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` laid over it, recursively, without validation (copies both)."""
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_update(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out
