"""Adapters: a DriveSim task as rsl_rl's `VecEnv`, and CPU vectorisation with gymnasium.

`RslRlVecEnv` wraps a (batched) DriveSim env with ManiSkill's auto-resetting
`ManiSkillVectorEnv` and speaks rsl_rl's interface: observations as a `TensorDict` whose
groups are the sensors (``rgb``, ``depth``, ``lidar``, ``state``), ``dones`` as 0/1, and
``extras["time_outs"]`` for truncations (bootstrapped by the learner). At episode ends
``extras["log"]`` carries the episodes' driving metrics, and ``extras["final_observation"]``
the true last observation before the reset (an off-policy learner stores that one).
"""
from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import torch
from mani_skill.vector.wrappers.gymnasium import ManiSkillVectorEnv
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from drivesim.envs.follow import EPISODE_SHARES
from drivesim.maniskill_adapter import set_elapsed_steps

EPISODE_METRICS = ("route_completion", "driving_score", "success", "num_collisions_vehicle",
                   "num_collisions_static", "num_lane_invasions", "off_road", *EPISODE_SHARES)


def _as_tensordict(obs: dict[str, torch.Tensor], num_envs: int, device: torch.device) -> TensorDict:
    return TensorDict({k: v.to(device) for k, v in obs.items()}, batch_size=[num_envs], device=device)


class RslRlVecEnv(VecEnv):
    """rsl_rl `VecEnv` over a DriveSim env id (``gym.make`` kwargs pass through)."""

    def __init__(self, env_id: str | gym.Env, num_envs: int = 1, device: str | torch.device | None = None,
                 **make_kwargs: Any):
        env = gym.make(env_id, num_envs=num_envs, **make_kwargs) if isinstance(env_id, str) else env_id
        self.base = env.unwrapped
        self.venv = ManiSkillVectorEnv(env, auto_reset=True, ignore_terminations=False, record_metrics=True)
        self.num_envs = self.base.num_envs
        self.num_actions = int(self.base.single_action_space.shape[0])
        self.max_episode_length = int(env.spec.max_episode_steps) if env.spec and env.spec.max_episode_steps else 10**9
        self.device = torch.device(device) if device is not None else self.base.device
        self.cfg = {"env_id": env.spec.id if env.spec else type(self.base).__name__, **make_kwargs}
        self.single_observation_space = self.base.single_observation_space
        self.single_action_space = self.base.single_action_space
        self._obs: TensorDict | None = None

    @property
    def state_layout(self) -> list[str] | None:
        """The names of the ``state`` observation's entries (None without a state sensor)."""
        state = self.base.sensor_cfg.state
        return state.layout() if state.enabled else None

    @property
    def episode_length_buf(self) -> torch.Tensor:
        return self.base.elapsed_steps.to(self.device)

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        # rsl_rl may randomise episode starts by writing this buffer; ManiSkill owns the step counter
        set_elapsed_steps(self.base, value)

    def reset(self, seed: int | None = None) -> TensorDict:
        obs, _ = self.venv.reset(seed=seed)
        self._obs = _as_tensordict(obs, self.num_envs, self.device)
        return self._obs

    def get_observations(self) -> TensorDict:
        if self._obs is None:
            return self.reset()
        return self._obs

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        if self._obs is None:
            self.reset()
        obs, reward, terminated, truncated, info = self.venv.step(actions.to(self.base.device))
        done = terminated | truncated
        extras: dict[str, Any] = {"time_outs": (truncated & ~terminated).to(self.device)}
        if done.any():
            final = info.get("final_info", info)
            log = {}
            for key in EPISODE_METRICS:
                if key in final:
                    log[f"/episode/{key}"] = final[key][done].float().mean().to(self.device)
            if "episode" in final:
                log["/episode/return"] = final["episode"]["return"][done].float().mean().to(self.device)
            extras["log"] = log
            extras["final_observation"] = _as_tensordict(info["final_observation"], self.num_envs, self.device)
            extras["final_mask"] = done.to(self.device)
        self._obs = _as_tensordict(obs, self.num_envs, self.device)
        return self._obs, reward.float().to(self.device), done.to(self.device).long(), extras

    def close(self) -> None:
        self.venv.close()


def make_cpu_vector_env(env_id: str, num_envs: int, asynchronous: bool = True,
                        **make_kwargs: Any) -> gym.vector.VectorEnv:
    """``num_envs`` single-env numpy DriveSim envs, one per process (ManiSkill's CPU sim holds one env
    per process): a gymnasium `AsyncVectorEnv` (or `SyncVectorEnv` with ``asynchronous=False``)."""
    from drivesim.wrappers import SingleEnvNumpyWrapper

    def factory(rank: int) -> Callable[[], gym.Env]:
        def make() -> gym.Env:
            import drivesim  # noqa: F401  (registers the ids in the worker process)

            return SingleEnvNumpyWrapper(gym.make(env_id, num_envs=1, **make_kwargs))

        return make

    fns = [factory(k) for k in range(num_envs)]
    if asynchronous:
        return gym.vector.AsyncVectorEnv(fns, context="spawn")
    return gym.vector.SyncVectorEnv(fns)
