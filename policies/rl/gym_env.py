"""A plain gymnasium env (e.g. ``Pendulum-v1``) behind the same VecEnv interface as DriveSim.

Observations come as a TensorDict ``{"state": (B, D)}``; actions in [-1, 1] are rescaled to the
env's Box; episodes reset in the same step, with ``extras["final_observation"]``,
``extras["final_mask"]`` and ``extras["time_outs"]`` as :class:`drivesim.vec_env.RslRlVecEnv`
gives them. Lets the SAC code be checked on a task with a known answer.
"""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict


class GymnasiumVecEnv(VecEnv):
    """``num_envs`` copies of a gymnasium env with a Box observation and a Box action."""

    def __init__(self, env_id: str, num_envs: int = 1, device: str | torch.device = "cpu", seed: int = 0,
                 **make_kwargs: Any) -> None:
        self.envs = [gym.make(env_id, **make_kwargs) for _ in range(num_envs)]
        space = self.envs[0].action_space
        if not isinstance(space, gym.spaces.Box):
            raise ValueError(f"env.id: {env_id} has a {type(space).__name__} action space; SAC needs a Box")
        self.low, self.high = space.low.astype(np.float32), space.high.astype(np.float32)
        self.num_envs = num_envs
        self.num_actions = int(np.prod(space.shape))
        self.device = torch.device(device)
        spec = self.envs[0].spec
        self.max_episode_length = int(spec.max_episode_steps) if spec and spec.max_episode_steps else 10**9
        self.cfg = {"env_id": env_id, **make_kwargs}
        self.seed = seed
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
        self._returns = np.zeros(num_envs)
        self._obs: TensorDict | None = None

    def _td(self, obs: list[np.ndarray]) -> TensorDict:
        state = torch.as_tensor(np.stack(obs), dtype=torch.float32, device=self.device)
        return TensorDict({"state": state}, batch_size=[self.num_envs], device=self.device)

    def reset(self, seed: int | None = None) -> TensorDict:
        base = self.seed if seed is None else seed
        self._obs = self._td([e.reset(seed=base + i)[0] for i, e in enumerate(self.envs)])
        return self._obs

    def get_observations(self) -> TensorDict:
        return self._obs if self._obs is not None else self.reset()

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        self.get_observations()
        a = actions.detach().cpu().numpy().reshape(self.num_envs, -1).clip(-1, 1)
        a = self.low + (a + 1.0) * 0.5 * (self.high - self.low)
        obs, finals, rew, term, trunc = [], [], [], [], []
        returns = []
        for i, e in enumerate(self.envs):
            o, r, te, tr, _ = e.step(a[i])
            self._returns[i] += r
            finals.append(o)
            if te or tr:
                returns.append(self._returns[i])
                self._returns[i] = 0.0
                o, _ = e.reset()
            obs.append(o)
            rew.append(r), term.append(te), trunc.append(tr)
        term_t = torch.tensor(term, device=self.device)
        trunc_t = torch.tensor(trunc, device=self.device)
        done = term_t | trunc_t
        self.episode_length_buf = torch.where(done.cpu(), 0, self.episode_length_buf + 1)
        extras: dict[str, Any] = {"time_outs": trunc_t & ~term_t}
        if done.any():
            extras["final_observation"] = self._td(finals)
            extras["final_mask"] = done
            extras["log"] = {"/episode/return": torch.tensor(float(np.mean(returns)))}
        self._obs = self._td(obs)
        return self._obs, torch.tensor(rew, dtype=torch.float32, device=self.device), done.long(), extras

    def close(self) -> None:
        for e in self.envs:
            e.close()
