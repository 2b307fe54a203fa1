"""Policies for evaluation from a name: ``expert``, ``random``, a checkpoint file, a run directory
or a BC file (``bc.pt`` of ``drivesim-pretrain --dataset drivesim``).

:func:`resolve_policy` returns a :class:`drivesim.evaluation.PolicySpec` (the policy and the
sensors it was trained with) that :func:`drivesim.evaluation.evaluate_policies` runs.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Mapping

import torch

from drivesim.evaluation import NO_SENSORS, PolicySpec, expert_policy, make_random_policy

BASELINES = ("expert", "random")


def checkpoint_files(spec: str) -> list[Path]:
    """The checkpoints a policy spec names, to try in order: the file itself, or a run
    directory's, newest first."""
    from policies.rl import checkpoint as ckpt

    p = Path(spec)
    if p.is_dir():
        ckpts = ckpt.list_checkpoints(p / "checkpoints") or ckpt.list_checkpoints(p)
        if not ckpts:
            raise ValueError(f"policy: no checkpoints in {p}")
        return ckpts[::-1]
    if not p.is_file():
        raise ValueError(f"policy: {spec!r} is not 'expert', 'random', a checkpoint file or a run directory")
    return [p]


def _newest_usable(spec: str, device: str) -> tuple[CheckpointPolicy, list[str]]:
    """The first checkpoint of :func:`checkpoint_files` that loads, and why each newer one did not."""
    from policies.rl.checkpoint import CheckpointError, first_usable

    files = checkpoint_files(spec)
    if not Path(spec).is_dir():  # a file named directly is used or refused, never replaced
        return CheckpointPolicy(files[0], device), []
    skipped: list[str] = []

    def skip(e: CheckpointError) -> None:
        skipped.append(str(e))
        print(f"policy: skipping {e}", file=sys.stderr, flush=True)

    found = first_usable(files, lambda path: CheckpointPolicy(path, device), skip)
    if found is None:
        raise CheckpointError(f"{spec}: no usable checkpoint ({'; '.join(skipped)})")
    return found[1], skipped


def resolve_policy(spec: str, device: str = "cpu", seed: int = 0) -> PolicySpec:
    """``expert`` and ``random`` run without sensors; a checkpoint runs with the sensors it was
    trained with (its ``env_cfg``); ``SPEC#blind=g1,g2`` with those groups held at their first frame
    (:mod:`policies.blinding`)."""
    from policies.blinding import BlindedPolicy, check_groups, split_blind

    base, blind = split_blind(spec)
    if blind:
        if base in BASELINES:
            raise ValueError(f"--blind: {base} reads no sensors to blind")
        resolved = resolve_policy(base, device, seed)
        check_groups(blind, resolved.env_kwargs.get("sensors"), resolved.source)
        return PolicySpec(BlindedPolicy(resolved.policy, blind), resolved.env_kwargs,
                          f"{resolved.source}, {', '.join(blind)} blinded (held at the first frame)")
    if spec == "expert":
        return PolicySpec(expert_policy, {"sensors": NO_SENSORS}, "expert")
    if spec == "random":
        return PolicySpec(make_random_policy(seed), {"sensors": NO_SENSORS}, f"random (seed {seed})")
    if Path(spec).is_file() and is_bc_file(spec):
        bc = BCPolicy(Path(spec), device)
        return PolicySpec(bc, {"sensors": bc.payload["sensors"]} if bc.payload.get("sensors") else {}, str(bc.path))
    policy, skipped = _newest_usable(spec, device)
    env_cfg = dict(policy.payload.get("env_cfg", {}))
    source = f"{policy.path} (iteration {policy.payload.get('iteration', '?')}, " \
             f"{policy.payload.get('total_env_steps', '?')} env steps)"
    if skipped:
        source += f"; {len(skipped)} newer checkpoint(s) unusable, named above"
    return PolicySpec(policy, {"sensors": env_cfg["sensors"]} if "sensors" in env_cfg else {}, source)


class CheckpointPolicy:
    """A checkpoint's deterministic policy as ``policy(obs, env) -> action``. Picklable: a worker
    process that receives it loads the checkpoint again."""

    def __init__(self, path: Path, device: str = "cpu"):
        from policies.rl.builders import load_inference_policy

        self.path, self.device = Path(path), device
        self._act, self.payload = load_inference_policy(self.path, device)

    def __call__(self, obs: Mapping[str, Any], env: Any) -> Any:
        with torch.no_grad():
            return self._act({k: v.to(self.device) for k, v in obs.items()}).to(env.unwrapped.device)

    def __reduce__(self):
        return CheckpointPolicy, (self.path, self.device)


def is_bc_file(path: str | Path) -> bool:
    from policies.rl.bc_file import FORMAT, BCFileError, read_bc_file

    try:
        return read_bc_file(path).get("format") == FORMAT
    except BCFileError:
        return False


class BCPolicy:
    """A BC model's deterministic action (tanh of the actor's mean) as ``policy(obs, env)``.
    Picklable like :class:`CheckpointPolicy`."""

    def __init__(self, path: Path, device: str = "cpu"):
        from policies.pretrain.driving_model import load_bc_model

        self.path, self.device = Path(path), device
        self.model, self.payload = load_bc_model(self.path, device)

    def __call__(self, obs: Mapping[str, Any], env: Any) -> Any:
        vehicle = getattr(env.unwrapped, "vehicle_cfg", None)  # the braking limits a speed-law pedal respects
        action = self.model.act_inference({k: v.to(self.device) for k, v in obs.items()}, vehicle)
        return action.to(env.unwrapped.device)

    def __reduce__(self):
        return BCPolicy, (self.path, self.device)


def driver_policy(spec: str, sensors: Mapping[str, Any] | None = None) -> Any:
    """The policy of a BC file or checkpoint that drives a DAgger collection
    (``drivesim-render dataset driver.policy=...``); with ``sensors`` (the dataset's), a policy
    trained with other sensors is refused, naming the file. Picklable: spawned workers call it."""
    from drivesim.sensors.suite import SensorSuiteConfig

    if spec in BASELINES:
        raise ValueError(f"driver.policy: {spec!r} needs no DAgger; leave driver.policy empty for the expert")
    resolved = resolve_policy(spec)
    if sensors is not None:
        own = SensorSuiteConfig.from_dict(resolved.env_kwargs.get("sensors")).to_dict()
        if own != SensorSuiteConfig.from_dict(sensors).to_dict():
            raise ValueError(f"driver.policy: {resolved.source} was trained with other sensors than this dataset's")
    return resolved.policy


def policy_label(item: str) -> tuple[str, str]:
    """``(label, spec)`` from a command-line item: ``label=spec``, or the spec named by itself
    (a baseline's name, a checkpoint's file stem, a run directory's name)."""
    if "=" in item and not Path(item).exists():
        label, spec = item.split("=", 1)
        return label, spec
    if item in BASELINES:
        return item, item
    return (Path(item).stem if Path(item).is_file() else Path(item).name), item
