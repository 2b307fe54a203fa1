"""Whether a run directory's checkpoint fits the config it is resumed with, checked before any
env is built: the policy's shape keys and the sensors must be the checkpoint's."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from policies.rl import checkpoint as ckpt

#: PolicyConfig keys that decide the parameters' names and shapes (the others only say where the
#: starting weights come from, and a checkpoint's weights replace those)
SHAPE_KEYS = ("class_name", "fusion", "fusion_overrides", "latent_dim", "actor_hidden_dims", "critic_hidden_dims",
              "activation", "state_key", "residual_scale")


def _sensors(env_kwargs: Mapping[str, Any]) -> Any:
    from drivesim.sensors.suite import SensorSuiteConfig

    return SensorSuiteConfig.from_dict(env_kwargs.get("sensors"))


def mismatched_keys(payload: Mapping[str, Any], policy: Mapping[str, Any], env_id: str,
                    env_kwargs: Mapping[str, Any]) -> list[str]:
    """Dotted keys where the checkpoint ``payload`` differs from the run's config, as ``key (saved
    != now)``; empty when it fits."""
    saved_policy = dict(payload.get("config", {}).get("policy", {}))
    out = []
    for key in SHAPE_KEYS:
        old, new = saved_policy.get(key), policy.get(key)
        if old != new:
            out.append(f"train.policy.{key} ({old!r} != {new!r})")
    saved_env = dict(payload.get("env_cfg", {}))
    if env_id.startswith("DriveSim-") and saved_env.get("env_id", env_id) == env_id:
        try:
            if _sensors(saved_env) != _sensors(env_kwargs):
                out.append("env.kwargs.sensors (the checkpoint's sensor suite differs)")
        except ValueError as e:  # a sensor config this version cannot read
            out.append(f"env.kwargs.sensors (the checkpoint's cannot be read: {e})")
    elif saved_env.get("env_id") not in (None, env_id):
        out.append(f"env.id ({saved_env['env_id']!r} != {env_id!r})")
    return out


def check_resume(ckpt_dir: str | Path, policy: Mapping[str, Any], env_id: str,
                 env_kwargs: Mapping[str, Any], required: bool = False) -> tuple[Path, dict[str, Any]] | None:
    """The checkpoint ``--resume`` will use, ``(path, payload)`` for
    :meth:`OffPolicyRunner.resume` (None if there is none and not ``required``); a
    :class:`~policies.rl.checkpoint.CheckpointError` naming it and the mismatching keys if it
    does not fit the config, and, when ``required``, naming the folder and every refused file
    if none is usable."""
    refused: list[ckpt.CheckpointError] = []
    found = ckpt.load_latest_good(ckpt_dir, refused=refused)
    if found is None:
        if required:
            what = "no checkpoint" if not refused else "no usable checkpoint (refused: " + "; ".join(
                str(e) for e in refused) + ")"
            raise ckpt.CheckpointError(f"{ckpt_dir}: {what}; use --resume-or-start to start a fresh run there")
        return None
    path, payload = found
    bad = mismatched_keys(payload, policy, env_id, env_kwargs)
    if bad:
        raise ckpt.CheckpointError(f"{path}: made with another config: {'; '.join(bad)} "
                                   "(resume with the run's own config.yaml, or start a new run dir)")
    return found


def check_pretrained_sensors(path: str, env_kwargs: Mapping[str, Any]) -> None:
    """A BC file (``train.policy.pretrained``) trained on other sensors than the run's env is
    refused, naming the sensors that differ: its encoder would read the observations wrongly
    (a narrower state, say, shifts every entry after the dropped one)."""
    from policies.rl.bc_file import BCFileError, read_bc_file

    saved = read_bc_file(path).get("sensors")
    if saved is None:  # a file written before BC files named their sensors
        return
    differ = _sensors({"sensors": saved}).differences(_sensors(env_kwargs))
    if differ:
        names = list(dict.fromkeys(f"sensors.{key.split('.')[0]}" for key, _, _ in differ))
        key, old, new = differ[0]
        raise BCFileError(f"{path}: trained with other sensors than env.kwargs.sensors ({', '.join(names)}; "
                          f"first: sensors.{key} {old!r} != {new!r})")
