"""rsl_rl's own OnPolicyRunner (PPO) trains on DriveSim through the VecEnv adapter with a fusion actor-critic."""
from __future__ import annotations

import pytest
import torch

from tests.rl.helpers import TINY_FUSION, TINY_SENSORS


@pytest.mark.slow
def test_rsl_rl_ppo_updates_a_fusion_actor_critic_on_lanekeep(tmp_path):
    import drivesim  # noqa: F401
    from drivesim.vec_env import RslRlVecEnv
    from rsl_rl.runners import OnPolicyRunner

    env = RslRlVecEnv("DriveSim-LaneKeep-v0", num_envs=1, town="Town01", start=1, max_episode_steps=12,
                      sensors=TINY_SENSORS)
    model = {"class_name": "policies.rl.ppo_models:FusionMLPModel", "fusion": "cpu", "fusion_overrides": TINY_FUSION,
             "latent_dim": 16, "hidden_dims": [32], "activation": "elu"}
    cfg = {"num_steps_per_env": 8, "save_interval": 2, "obs_groups": {"actor": ["rgb", "depth", "lidar", "state"],
                                                                     "critic": ["rgb", "depth", "lidar", "state"]},
           "algorithm": {"class_name": "PPO", "num_learning_epochs": 1, "num_mini_batches": 2, "learning_rate": 1e-3},
           "actor": {**model, "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.5}},
           "critic": dict(model), "logger": "tensorboard"}
    try:
        runner = OnPolicyRunner(env, cfg, str(tmp_path), "cpu")
        enc = [p.detach().clone() for p in runner.alg.actor.encoder.fusion.parameters()]
        runner.learn(2)
    finally:
        env.close()
    moved = [not torch.equal(a, b) for a, b in zip(enc, runner.alg.actor.encoder.fusion.parameters())]
    assert sum(moved) > len(moved) // 2  # the PPO loss trained the fusion encoders end to end
    assert runner.current_learning_iteration == 1
    assert sorted(p.name for p in tmp_path.glob("model_*.pt")) == ["model_0.pt", "model_1.pt"]
    act = runner.get_inference_policy()(env.get_observations())
    assert act.shape == (1, 2) and torch.isfinite(act).all()
