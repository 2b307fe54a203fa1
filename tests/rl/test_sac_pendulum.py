"""SAC is right: Pendulum-v1 from the state, same SAC and runner code as the driving agent."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from policies.rl import GymnasiumVecEnv, OffPolicyRunner
from tests.rl.conftest import pendulum_cfg, record_steps


@pytest.mark.slow
def test_pendulum_reaches_minus_250_within_20k_steps():
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0)
    runner = OffPolicyRunner(env, pendulum_cfg(), None, "cpu")
    best = []

    def stop(row):  # one row per episode (log_interval = 200 = episode length)
        best.append(row.get("return_mean", -np.inf))
        return best[-1] >= -250 and runner.episodes >= 10

    runner.learn(20_000, callback=stop)
    assert runner.total_env_steps <= 20_000
    returns = list(runner._stats["return_mean"])
    assert len(returns) == 10
    assert np.mean(returns) >= -250, f"mean of the last 10 episodes {np.mean(returns):.1f} after {runner.total_env_steps} steps"


def test_truncation_is_stored_as_non_terminal_with_the_true_final_observation():
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=2, seed=3)
    runner = OffPolicyRunner(env, pendulum_cfg(learning_starts=10**6, random_steps=10**6), None, "cpu")
    _, finals = record_steps(env)
    runner.learn(201)
    buf = runner.replay
    assert len(buf) == 402
    assert buf.terminated[:402].sum() == 0  # Pendulum only truncates: every transition bootstraps
    # the transition at step 200 (index 199*2 .. 199*2+1) ends in the true last state, not the reset one
    assert len(finals) == 1
    torch.testing.assert_close(buf.next_obs["state"][398:400], finals[0])
    assert not torch.allclose(buf.next_obs["state"][398:400], buf.obs["state"][400:402])


def test_target_bootstraps_on_truncation_but_not_on_termination():
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0)
    alg = OffPolicyRunner(env, pendulum_cfg(), None, "cpu").alg
    next_obs = {"state": torch.randn(8, 3)}
    r = torch.rand(8, 1)
    torch.manual_seed(1)
    y_term = alg.td_target(r, torch.ones(8, 1), next_obs)
    torch.manual_seed(1)
    y_trunc = alg.td_target(r, torch.zeros(8, 1), next_obs)
    torch.manual_seed(1)
    y_zero_gamma = alg.td_target(torch.zeros(8, 1), torch.zeros(8, 1), next_obs) / alg.gamma
    torch.testing.assert_close(y_term, r)  # terminal: no bootstrap
    torch.testing.assert_close(y_trunc, r + alg.gamma * y_zero_gamma)  # truncated: r + γ V(s')
    assert (y_trunc - y_term).abs().min() > 0
