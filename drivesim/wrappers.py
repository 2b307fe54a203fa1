"""Adapters from drivesim's batched torch envs to other APIs."""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch

from mani_skill.envs.sapien_env import BaseEnv


def _to_numpy_unbatched(x: Any) -> Any:
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
        return x[0] if x.ndim > 0 and x.shape[0] == 1 else x
    if isinstance(x, dict):
        return {k: _to_numpy_unbatched(v) for k, v in x.items()}
    return x


def _scalarise(x: Any) -> Any:
    """numpy 0-d/1-element values → Python scalars, so infos compare and serialise plainly."""
    if isinstance(x, np.ndarray) and x.ndim == 0:
        return x.item()
    if isinstance(x, dict):
        return {k: _scalarise(v) for k, v in x.items()}
    return x


class SingleEnvNumpyWrapper(gym.Env):
    """The plain single-env gymnasium API over a drivesim env with ``num_envs == 1``:
    observations are dicts of numpy arrays without the batch dim, the reward a float,
    ``terminated``/``truncated`` bools, info values numpy/Python scalars.

    ``env`` is a drivesim env (``gym.make(...)`` result or the env itself); truncation by
    the registered step limit is kept (ManiSkill's TimeLimit wrapper reports it).
    """

    def __init__(self, env: gym.Env):
        base = env.unwrapped
        if not isinstance(base, BaseEnv):
            raise TypeError(f"env: expected a ManiSkill/drivesim env, got {type(base).__name__}")
        if base.num_envs != 1:
            raise ValueError(f"env: SingleEnvNumpyWrapper needs num_envs == 1, got {base.num_envs}")
        self.env = env
        self.base_env = base
        self.observation_space = base.single_observation_space
        self.action_space = base.single_action_space
        self.render_mode = base.render_mode
        self.metadata = dict(getattr(base, "metadata", {}))
        self.spec = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs, info = self.env.reset(seed=seed, options=options)
        return _to_numpy_unbatched(obs), _scalarise(_to_numpy_unbatched(info))

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(np.asarray(action, dtype=np.float32))
        return (
            _to_numpy_unbatched(obs),
            float(_to_numpy_unbatched(reward)),
            bool(_to_numpy_unbatched(terminated)),
            bool(_to_numpy_unbatched(truncated)),
            _scalarise(_to_numpy_unbatched(info)),
        )

    def render(self) -> np.ndarray | None:
        frame = self.env.render()
        if frame is None:
            return None
        return np.ascontiguousarray(_to_numpy_unbatched(frame))

    def close(self) -> None:
        self.env.close()
