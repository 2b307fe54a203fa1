"""Feature replay: with a frozen encoder the runner stores its output, not the observations, and
the stored transitions are the ones an observation replay would encode to (final observations
included)."""
from __future__ import annotations

import torch

from policies.rl import GymnasiumVecEnv, OffPolicyRunner
from tests.rl.conftest import pendulum_cfg, record_steps


def test_a_frozen_encoder_fills_the_replay_with_features_of_the_true_transitions():
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=2, seed=3)
    cfg = pendulum_cfg(learning_starts=300, random_steps=100, policy={"freeze_encoder": True})
    runner = OffPolicyRunner(env, cfg, None, "cpu")
    assert runner.feature_replay and set(runner.replay.spec) == {"features"}
    states, finals = record_steps(env)
    runner.learn(201)
    buf = runner.replay
    assert len(buf) == 402 and runner.alg.num_updates > 0
    # a state-only encoder is the identity: the features are the states themselves
    torch.testing.assert_close(buf.next_obs["features"][:396], torch.cat(states[:198]))
    torch.testing.assert_close(buf.obs["features"][2:398], torch.cat(states[:198]))
    torch.testing.assert_close(buf.next_obs["features"][398:400], finals[0])  # the true last state, not the reset
