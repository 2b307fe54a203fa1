"""Each variant learns from its own policy's states: DAgger data driven by a policy of another
model variant (other fusion, other modalities, another pedal source) is refused before BC trains
on it."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml


def driver_variant(spec: str) -> tuple[dict[str, Any], str] | None:
    """A DAgger driver's ``policy`` config (plain) and where its pedal came from: a BC file's
    (its ``pedal``), or a SAC checkpoint's (its actor); None when the file is gone or names no
    policy."""
    from policies.evaluation import checkpoint_files, is_bc_file
    from policies.rl.bc_file import read_bc_file
    from policies.safe_files import load_torch_data

    path = Path(spec)
    if not path.exists():
        return None
    if path.is_file() and is_bc_file(path):
        payload = read_bc_file(path)
        return payload["policy_config"], str(payload.get("pedal", "actor"))
    policy = (load_torch_data(checkpoint_files(spec)[0], map_location="cpu").get("config") or {}).get("policy")
    return (policy, "actor") if policy is not None else None


def variant(policy_cfg: dict[str, Any]) -> dict[str, Any] | None:
    """The fusion model a policy config builds and whether its follow branch sees the target point,
    as plain data (None: no fusion model)."""
    from policies.configs import config_from_dict, get_config

    fusion = policy_cfg.get("fusion")
    if fusion is None:
        return None
    cfg = get_config(fusion, policy_cfg.get("fusion_overrides") or {}) if isinstance(fusion, str) \
        else config_from_dict(fusion)
    # a follow branch kept from the target point drives other states
    return {**cfg.to_dict(), "follow_target": bool(policy_cfg.get("follow_target", True))}


def check_dagger_drivers(roots: list[Path], own_policy: dict[str, Any], own_pedal: str = "actor") -> None:
    """``ValueError`` naming the first folder whose DAgger driver is another variant's (or gone):
    another fusion model, or the same one with its pedal from elsewhere (actor or speed law)."""
    own = variant(own_policy)
    for root in roots:
        saved = root / "dataset.yaml"
        driver = ((yaml.safe_load(saved.read_text()) or {}).get("driver") or {}) if saved.is_file() else {}
        spec = driver.get("policy")
        if not spec:
            continue  # the expert drove
        theirs = driver_variant(spec)
        if theirs is None:
            raise ValueError(f"--data: {root} was driven by {spec}, which is gone: it cannot be checked to be this "
                             "model's variant (allow_other_driver=true to train on it anyway)")
        if (variant(theirs[0]), theirs[1]) != (own, own_pedal):
            raise ValueError(f"--data: {root} holds DAgger data driven by {spec}, a policy of another model variant; "
                             "each variant learns from its own policy's states (allow_other_driver=true to train "
                             "on it anyway)")
