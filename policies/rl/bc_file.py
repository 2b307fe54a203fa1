"""BC files (``bc.pt``, written by ``drivesim-pretrain --dataset drivesim``): reading one safely
and loading its encoder (and actor) into a SAC policy by parameter name.

A BC file holds plain data and tensors only and is read with :func:`policies.safe_files.load_torch_data`,
so loading one never runs code from it.
"""
from __future__ import annotations

import os
from typing import Any

import torch

from policies.safe_files import UnsafeFileError, load_torch_data

FORMAT = "drivesim-bc/1"


class BCFileError(ValueError):
    """A file that is not a usable BC model (names the file)."""


def read_bc_file(path: str | os.PathLike, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """The checked contents of a BC file (never unpickles code: ``weights_only=True``)."""
    try:
        payload = load_torch_data(path, map_location=map_location)
    except UnsafeFileError as e:
        raise BCFileError(str(e)) from None
    except Exception as e:  # missing, truncated, not a torch file ...
        raise BCFileError(f"{path}: cannot be read as a BC model ({type(e).__name__}: {str(e)[:200]})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise BCFileError(f"{path}: not a {FORMAT} file")
    for key in ("policy_config", "obs_spec", "num_actions", "state_dict"):
        if key not in payload:
            raise BCFileError(f"{path}: lacks {key!r}")
    return payload


def load_pretrained_into(policy: torch.nn.Module, path: str | os.PathLike, actor: bool = False) -> list[str]:
    """Copy a BC file's encoder (and, with ``actor``, its actor) into ``policy`` by parameter
    name; the target encoder starts equal. Returns the loaded names. Shapes must match: a
    mismatch is refused naming the file and the first differing tensor."""
    payload = read_bc_file(path)
    if actor and payload.get("pedal", "actor") != "actor":
        raise BCFileError(f"{path}: drives its pedal by a speed law on its {payload['pedal']} head, which a SAC "
                          "actor has not; load its encoder only (no actor)")
    trained_with = payload["policy_config"].get("follow_target", True)
    if actor and trained_with != getattr(policy, "follow_target", True):
        raise BCFileError(f"{path}: its actor was trained with policy.follow_target={str(trained_with).lower()}; "
                          "set the same, or load its encoder only")
    prefixes = ("policy.encoder.",) + (("policy.actor.",) if actor else ())
    own = policy.state_dict()
    picked = {}
    for name, value in payload["state_dict"].items():
        if name.startswith(prefixes):
            key = name.removeprefix("policy.")
            if key not in own or own[key].shape != value.shape:
                raise BCFileError(f"{path}: {key} {tuple(value.shape)} does not fit this policy "
                                  f"({tuple(own[key].shape) if key in own else 'no such parameter'}); "
                                  "train.policy must match the BC model's policy config")
            picked[key] = value
    missing = [k for k in own if k.startswith(tuple(p.removeprefix("policy.") for p in prefixes)) and k not in picked]
    if missing:
        raise BCFileError(f"{path}: lacks {missing[0]} (and {len(missing) - 1} more) that this policy needs")
    for key in [k for k in picked if k.startswith("encoder.")]:
        picked["encoder_target." + key.removeprefix("encoder.")] = picked[key]
    policy.load_state_dict({**own, **picked})
    return sorted(picked)
