"""gymnasium's own conventions on drivesim's ids: ``gym.make(env.spec)`` rebuilds the env with
its kwargs and its (batched) time limit; ``gym.make_vec`` stacks numpy single envs."""
import os

import gymnasium as gym
import numpy as np
import pytest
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


def test_make_vec_stacks_numpy_single_envs_and_rebuilds_from_its_spec():
    vec = gym.make_vec("DriveSim-Empty-v0", num_envs=2, sensors=SENSORS, max_episode_steps=3)
    try:
        assert isinstance(vec, gym.vector.SyncVectorEnv)
        assert vec.single_observation_space["state"].shape == vec.observation_space["state"].shape[1:]
        obs, _ = vec.reset(seed=0)
        assert isinstance(obs["state"], np.ndarray) and obs["state"].shape == vec.observation_space["state"].shape
        truncated = [vec.step(np.zeros((2, 2), np.float32))[3].tolist() for _ in range(3)]
        assert truncated == [[False, False], [False, False], [True, True]]
        again = gym.make_vec(vec.spec)
        try:
            assert isinstance(again, gym.vector.SyncVectorEnv) and again.num_envs == 2
            assert again.spec.kwargs["max_episode_steps"] == 3
        finally:
            again.close()
    finally:
        vec.close()


@pytest.mark.slow
def test_make_vec_async_runs_spawned_workers():
    vec = gym.make_vec("DriveSim-Empty-v0", num_envs=2, vectorization_mode="async",
                       vector_kwargs={"context": "spawn"}, sensors=SENSORS, max_episode_steps=2)
    try:
        assert isinstance(vec, gym.vector.AsyncVectorEnv)
        vec.reset(seed=0)
        steps = [vec.step(np.zeros((2, 2), np.float32)) for _ in range(2)]
        assert steps[0][1].shape == (2,) and steps[1][3].tolist() == [True, True]
    finally:
        vec.close()


def test_an_env_in_a_process_forked_after_its_parent_built_one_is_refused(monkeypatch):
    from drivesim.envs import gym_spec

    monkeypatch.setattr(gym_spec, "_built_in_pid", os.getpid() + 1)  # as in a forked child
    with pytest.raises(RuntimeError, match="spawn"):
        gym.make("DriveSim-Empty-v0", num_envs=1, sensors=SENSORS)
