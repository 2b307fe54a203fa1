"""NaN in a loss: the update is skipped and counted; many in a row stop the run naming the source."""
from __future__ import annotations

import pytest
import torch

from policies.rl import GymnasiumVecEnv, NonFiniteLossError, OffPolicyRunner
from policies.rl.run_log import read_csv
from tests.rl.conftest import pendulum_cfg


def _batch(n=16, reward_nan=False):
    r = torch.rand(n, 1)
    if reward_nan:
        r[3] = float("nan")
    return {"obs": {"state": torch.randn(n, 3)}, "next_obs": {"state": torch.randn(n, 3)},
            "actions": torch.rand(n, 1) * 2 - 1, "rewards": r, "terminated": torch.zeros(n, 1)}


def test_nan_batch_skips_the_update_and_counts_it():
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1)
    alg = OffPolicyRunner(env, pendulum_cfg(algorithm={"max_consecutive_nan": 3}), None, "cpu").alg
    before = {k: v.clone() for k, v in alg.policy.state_dict().items()}
    alpha = alg.log_alpha.item()
    assert alg.update(_batch(reward_nan=True)) == {}
    assert alg.nan_skips["critic"] == 1 and alg.num_updates == 0
    for k, v in alg.policy.state_dict().items():
        assert torch.equal(v, before[k]), k
    assert alg.log_alpha.item() == alpha
    out = alg.update(_batch())  # a good batch resets the run of skips
    assert "critic_loss" in out and alg.num_updates == 1 and alg.consecutive_nan == 0
    alg.update(_batch(reward_nan=True))
    alg.update(_batch(reward_nan=True))
    with pytest.raises(NonFiniteLossError, match=r"3 consecutive updates skipped: the critic loss.*non-finite rewards"):
        alg.update(_batch(reward_nan=True))
    assert alg.nan_skips["critic"] == 4


class NanRewardEnv(GymnasiumVecEnv):
    """Pendulum with one NaN reward at step 45, then NaN rewards from step ``after`` on (a reward term that broke)."""

    def __init__(self, after: int):
        super().__init__("Pendulum-v1", num_envs=1)
        self.after, self.t = after, 0

    def step(self, actions):
        obs, rew, done, extras = super().step(actions)
        self.t += 1
        if self.t == 45 or self.t > self.after:
            rew = torch.full_like(rew, float("nan"))
        return obs, rew, done, extras


def test_runner_logs_skips_and_stops_after_many(tmp_path):
    cfg = pendulum_cfg(random_steps=20, learning_starts=20, log_interval=10, algorithm={"batch_size": 16,
                       "max_consecutive_nan": 5})
    runner = OffPolicyRunner(NanRewardEnv(after=100), cfg, tmp_path, "cpu")
    runner.learn(60)  # one NaN transition in the buffer: batches that draw it are skipped, training goes on
    rows = read_csv(tmp_path / "metrics.csv")
    skipped = int(rows[-1]["nan_skips_critic"])
    assert skipped > 0 and runner.alg.num_updates > 0
    assert skipped + runner.alg.num_updates == 41  # iterations 20..60: every update stepped or was counted
    with pytest.raises(NonFiniteLossError, match="consecutive.*non-finite rewards"):
        runner.learn(1000)  # the buffer fills with NaN rewards: soon every batch holds one
