"""Nested training configs: defaults, validated merging of user values, dotted overrides.

A config is a nested dict of plain values. :func:`merge` lays user values over the defaults and
rejects unknown keys and wrong types with a ``ValueError`` naming the dotted key, so a typo on
the command line fails before anything is built.
"""
from __future__ import annotations

import copy
import math
from typing import Any, Mapping

import yaml

#: keys whose value is free-form: a sub-config validated by its owner (gym.make, the fusion config)
FREE_FORM = {"kwargs", "fusion_overrides", "env_kwargs"}


def merge(defaults: Mapping[str, Any], user: Mapping[str, Any], path: str = "") -> dict[str, Any]:
    """``defaults`` with ``user`` laid over it; unknown keys or type mismatches raise ValueError."""
    out = copy.deepcopy(dict(defaults))
    for key, value in user.items():
        full = f"{path}.{key}" if path else str(key)
        if key not in out:
            raise ValueError(f"{full}: unknown config key (known: {', '.join(sorted(out))})")
        out[key] = _merge_value(out[key], value, full)
    return out


def _merge_value(default: Any, value: Any, path: str) -> Any:
    if path.rsplit(".", 1)[-1] in FREE_FORM:
        if value is not None and not isinstance(value, Mapping):
            raise ValueError(f"{path}: expected a mapping, got {value!r}")
        return copy.deepcopy(dict(value or {}))
    if isinstance(default, Mapping):
        if not isinstance(value, Mapping):
            raise ValueError(f"{path}: expected a mapping, got {value!r}")
        return merge(default, value, path)
    if default is None or value is None:
        return value  # optional values: any type, checked by the consumer
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{path}: expected true/false, got {value!r}")
        return value
    if isinstance(default, int) and not isinstance(default, bool):
        if isinstance(value, bool) or not isinstance(value, (int, str)) or (
                isinstance(value, str) and value != "auto"):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ValueError(f"{path}: expected an integer, got {value!r}")
        return value
    if isinstance(default, float):
        if isinstance(value, str) and value == "auto":
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"{path}: expected a finite number, got {value!r}")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            # numbers are allowed where the default is a string like "auto"
            if default == "auto" and isinstance(value, (int, float)) and not isinstance(value, bool):
                return value
            raise ValueError(f"{path}: expected a string, got {value!r}")
        return value
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{path}: expected a list, got {value!r}")
        return list(value)
    return value


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``["algorithm.batch_size=64", "env.kwargs.town=Town02"]`` -> nested dict (values as YAML)."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"{item}: an override must look like key.path=value")
        key, raw = item.split("=", 1)
        parts = key.strip().split(".")
        if not all(parts):
            raise ValueError(f"{key}: empty component in the dotted key")
        node = out
        for part in parts[:-1]:
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ValueError(f"{key}: {part} is set both as a value and as a section")
            node = nxt
        node[parts[-1]] = yaml.safe_load(raw)
    return out


def deep_update(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """Recursive dict update without validation (for combining a file and its overrides)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_update(dict(out[k]), v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def require(cond: bool, key: str, msg: str) -> None:
    """Raise ``ValueError("key: msg")`` unless ``cond``."""
    if not cond:
        raise ValueError(f"{key}: {msg}")
