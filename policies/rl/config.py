"""Nested training configs: defaults and validated merging of user values (dotted overrides and
the other helpers come from :mod:`scenes.configtools`, shared by every config).

A config is a nested dict of plain values. :func:`merge` lays user values over the defaults and
rejects unknown keys and wrong types with a ``ValueError`` naming the dotted key, so a typo on
the command line fails before anything is built.
"""
from __future__ import annotations

import copy
import math
from typing import Any, Mapping

from scenes.configtools import deep_update, parse_overrides, require

__all__ = ["FREE_FORM", "merge", "parse_overrides", "deep_update", "require"]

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
