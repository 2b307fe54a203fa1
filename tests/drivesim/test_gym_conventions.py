"""gymnasium's own conventions on drivesim's ids: ``gym.make(env.spec)`` rebuilds the env with
its kwargs and its (batched) time limit."""
import gymnasium as gym
import torch

import drivesim  # noqa: F401  (registers the ids)
from drivesim.envs.time_limit import BatchedTimeLimit

SENSORS = {"rgb": False, "depth": None, "lidar": False}


def _truncated_at(env, steps: int) -> list[bool]:
    env.reset(seed=0)
    return [bool(torch.as_tensor(env.step(torch.zeros(1, 2))[3]).all()) for _ in range(steps)]


def test_the_spec_rebuilds_the_env_with_its_kwargs_and_time_limit():
    env = gym.make("DriveSim-Empty-v0", num_envs=1, sensors=SENSORS, max_episode_steps=4)
    assert isinstance(env, BatchedTimeLimit)
    spec = env.spec
    assert spec.additional_wrappers[-1].kwargs == {"max_episode_steps": 4}
    assert spec.kwargs["sensors"] == SENSORS
    again = gym.make(spec)
    try:
        assert isinstance(again, BatchedTimeLimit) and again.spec.kwargs == spec.kwargs
        assert _truncated_at(again, 5) == _truncated_at(env, 5) == [False, False, False, True, True]
        assert not any(isinstance(w, gym.wrappers.TimeLimit) for w in _chain(again))  # no scalar limit beneath
    finally:
        env.close()
        again.close()


def test_the_registered_limit_holds_when_make_gives_none():
    env = gym.make("DriveSim-Empty-v0", num_envs=1, sensors=SENSORS)
    try:
        assert env.spec.additional_wrappers[-1].kwargs == {"max_episode_steps": 1000}
    finally:
        env.close()


def _chain(env):
    while env is not None:
        yield env
        env = getattr(env, "env", None)
