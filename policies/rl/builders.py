"""Building the runner's parts from config sections, and a checkpoint's policy without an env."""
from __future__ import annotations

import os
from typing import Any, Callable

import torch
from rsl_rl.utils import resolve_callable

from policies.rl import checkpoint as ckpt
from policies.rl.config import PolicyConfig, section_kwargs
from scenes.configtools import from_dict

#: short class names resolvable in ``class_name`` besides rsl_rl's and qualified names
KNOWN_CLASSES = {"SAC": "policies.rl.sac:SAC", "SACActorCritic": "policies.rl.networks:SACActorCritic",
                 "ReplayBuffer": "policies.rl.replay:ReplayBuffer"}


def build_section(section: Any, key: str, *args: Any, **extra: Any) -> Any:
    """The class a config section names (``class_name``) built with its other keys."""
    name, kwargs = section_kwargs(section)
    cls = resolve_callable(KNOWN_CLASSES.get(name, name))
    try:
        return cls(*args, **extra, **kwargs)
    except TypeError as e:  # an argument the class does not take
        raise ValueError(f"{key}: {e}") from e


def load_inference_policy(path: str | os.PathLike, device: str | torch.device = "cpu"
                          ) -> tuple[Callable[[Any], torch.Tensor], dict[str, Any]]:
    """A checkpoint's deterministic policy without an env: ``(policy(obs) -> action, payload)``."""
    payload = ckpt.load(path, map_location=device)
    spec = {k: (tuple(shape), getattr(torch, dtype)) for k, (shape, dtype) in payload["obs_spec"].items()}
    try:
        policy_cfg = from_dict(PolicyConfig, {**payload["config"]["policy"], "pretrained": None,
                                              "pretrained_actor": False}, "policy")  # the checkpoint has the weights
    except ValueError as e:
        raise ckpt.CheckpointError(f"{path}: its policy config is not one this version builds ({e})") from None
    if policy_cfg.class_name not in KNOWN_CLASSES and policy_cfg.class_name not in KNOWN_CLASSES.values():
        # a class named by a file would be imported and called: only drivesim's own are built from one
        raise ckpt.CheckpointError(f"{path}: refused: its policy.class_name {policy_cfg.class_name!r} is not one of "
                                   f"drivesim's ({', '.join(KNOWN_CLASSES)})")
    policy = build_section(policy_cfg, "policy", spec, int(payload["num_actions"]))
    try:
        policy.load_state_dict(payload["algorithm"]["policy"])
    except RuntimeError as e:  # torch lists every mismatching tensor, one per line
        lines = [ln.strip() for ln in str(e).splitlines()[1:] if ln.strip()]
        raise ckpt.CheckpointError(f"{path}: weights do not fit the policy its config builds: "
                                   f"{'; '.join(lines[:3]) or e}") from None
    policy.to(device).eval()
    return policy.act_inference, payload
