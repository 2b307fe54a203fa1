"""A plain gymnasium env (e.g. ``Pendulum-v1``) behind the same VecEnv interface as DriveSim.

Observations come as a TensorDict ``{"state": (B, D)}``; actions in [-1, 1] are rescaled to the
env's Box; episodes reset in the same step, with ``extras["final_observation"]``,
``extras["final_mask"]`` and ``extras["time_outs"]`` as :class:`drivesim.vec_env.RslRlVecEnv`
gives them. Lets the SAC code be checked on a task with a known answer.
"""
from __future__ import annotations

import copy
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
        # how each env's current episode began (a reset seed, or its generator's state) and the
        # actions since: what replays it (episode_state)
        self._starts: list[dict[str, Any]] = [{} for _ in range(num_envs)]
        self._actions: list[list[np.ndarray]] = [[] for _ in range(num_envs)]

    def _td(self, obs: list[np.ndarray]) -> TensorDict:
        state = torch.as_tensor(np.stack(obs), dtype=torch.float32, device=self.device)
        return TensorDict({"state": state}, batch_size=[self.num_envs], device=self.device)

    def reset(self, seed: int | None = None) -> TensorDict:
        base = self.seed if seed is None else seed
        self._obs = self._td([e.reset(seed=base + i)[0] for i, e in enumerate(self.envs)])
        self._starts = [{"seed": base + i} for i in range(self.num_envs)]
        self._actions = [[] for _ in range(self.num_envs)]
        self._returns[:] = 0.0
        return self._obs

    def episode_state(self) -> dict[str, Any]:
        """What replays every env's current episode (a checkpoint keeps it): how it was reset and
        the actions taken since. With it a resumed run continues from the very env states it left."""
        return {"starts": copy.deepcopy(self._starts),
                "actions": [np.asarray(a, np.float32).reshape(len(a), *self.low.shape) for a in self._actions]}

    def restore_episode_state(self, state: dict[str, Any]) -> TensorDict:
        """Replay :meth:`episode_state`'s episodes: each env reset as it was, then stepped through
        the recorded actions (a deterministic env arrives where it was); returns the observations."""
        obs = []
        for i, e in enumerate(self.envs):
            start = state["starts"][i]
            if "rng" in start:  # an auto-reset: the env's generator as it was just before
                e.unwrapped.np_random.bit_generator.state = copy.deepcopy(start["rng"])
            o, _ = e.reset(seed=start.get("seed"))
            self._returns[i] = 0.0
            actions = np.asarray(state["actions"][i], np.float32)  # a checkpoint gives them back as tensors
            for action in actions:
                o, r, *_ = e.step(action)
                self._returns[i] += r
            obs.append(o)
            self._actions[i] = list(actions)
        self._starts = copy.deepcopy(state["starts"])
        self.episode_length_buf = torch.tensor([len(a) for a in self._actions], dtype=torch.long)
        self._obs = self._td(obs)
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
            self._actions[i].append(a[i].copy())
            self._returns[i] += r
            finals.append(o)
            if te or tr:
                returns.append(self._returns[i])
                self._returns[i] = 0.0
                self._starts[i] = {"rng": copy.deepcopy(e.unwrapped.np_random.bit_generator.state)}
                self._actions[i] = []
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
