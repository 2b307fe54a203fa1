"""``train.update_threads``: the updates run with their own torch thread count, the env steps
with the process's, and the count is restored after every update block."""
from __future__ import annotations

import pytest
import torch

from policies.rl import GymnasiumVecEnv, OffPolicyRunner
from tests.rl.conftest import pendulum_cfg


@pytest.mark.parametrize("update_threads,expected", [(2, 2), (0, 1)])
def test_updates_run_with_their_thread_count_and_env_steps_with_the_process_count(update_threads, expected):
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0)
    runner = OffPolicyRunner(env, pendulum_cfg(random_steps=20, learning_starts=20, update_threads=update_threads,
                                               algorithm={"batch_size": 8}), None, "cpu")
    seen = {"update": set(), "step": set()}
    update, step = runner.alg.update, env.step
    runner.alg.update = lambda batch: seen["update"].add(torch.get_num_threads()) or update(batch)
    env.step = lambda actions: seen["step"].add(torch.get_num_threads()) or step(actions)
    runner.learn(30)
    assert runner.alg.num_updates == 11  # from the 20th step on
    assert seen == {"update": {expected}, "step": {1}} and torch.get_num_threads() == 1


def test_a_negative_thread_count_names_the_key():
    with pytest.raises(ValueError, match="update_threads"):
        OffPolicyRunner(GymnasiumVecEnv("Pendulum-v1", num_envs=1), pendulum_cfg(update_threads=-1), None, "cpu")


def test_several_update_threads_are_warned_against_on_busy_cores_or_a_passive_wait():
    from drivesim.cli.train import update_thread_warnings

    assert update_thread_warnings(2, "", 0.1, 2) == []  # an idle two-core machine: both cores for the updates
    assert update_thread_warnings(1, "PASSIVE", 3.0, 2) == []  # one thread is never slowed
    (busy,) = update_thread_warnings(2, "", 1.2, 2)
    assert "load average of 1.2 on 2 cores" in busy and "train.update_threads=1" in busy
    assert update_thread_warnings(2, "", 1.2, 4) == []  # cores to spare
    (passive,) = update_thread_warnings(2, "passive", 0.0, 2)
    assert "OMP_WAIT_POLICY=PASSIVE" in passive
