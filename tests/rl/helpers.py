"""Tiny sensor and fusion configs, and a tiny fusion SAC, shared by the drivesim training tests."""
import torch

from policies.rl.networks import SACActorCritic
from policies.rl.sac import SAC

TINY_SENSORS = {"rgb": {"width": 32, "height": 32}, "depth": {"width": 32, "height": 32},
                "lidar": {"num_points": 128, "channels": 8, "horizontal_resolution_deg": 4.0,
                          "ring_width": 32, "ring_height": 8},
                "state": {"num_waypoints": 4}}
TINY_FUSION = {
    "vit": {"image_size": 32, "patch_size": 16, "embed_dim": 32, "depth": 1, "num_heads": 2, "mlp_ratio": 2.0,
            "dropout": 0.0, "out_dim": 32},
    "densenet": {"image_size": 32, "stem_channels": 8, "stem_kernel": 3, "stem_stride": 2, "stem_pool": False,
                 "growth_rate": 4, "block_layers": [1, 1], "bn_size": 2, "out_dim": 32},
    "pointnet2": {"num_points": 128, "levels": [{"npoint": 16, "radius": 0.4, "nsample": 8, "mlp": [16]}],
                  "global_mlp": [32], "head": [], "dropout": 0.0, "out_dim": 32},
    "radarnet": {"point_mlp": [16, 32], "out_dim": 32},
    "scp": {"k": 16}, "rta": {"dim": 32}}
#: the tiny model at the 64 px of a synthetic dataset (``synthetic_dataset``)
TINY_FUSION_64 = {**TINY_FUSION, "vit": {**TINY_FUSION["vit"], "image_size": 64},
                  "densenet": {**TINY_FUSION["densenet"], "image_size": 64}}



def tiny_lanekeep_config(iterations: int, train: dict, eval_cfg: dict) -> dict:
    """A drivesim-train config: LaneKeep on Town01 Start 1 (10-step episodes), the tiny sensors and
    fusion model; ``train`` adds to (or replaces) its train section's keys."""
    return {"experiment": {"name": "tiny", "iterations": iterations, "device": "cpu"},
            "env": {"id": "DriveSim-LaneKeep-v0", "num_envs": 1,
                    "kwargs": {"town": "Town01", "start": 1, "max_episode_steps": 10, "sensors": TINY_SENSORS}},
            "train": {"policy": {"fusion": "cpu", "fusion_overrides": TINY_FUSION, "latent_dim": 16,
                                 "actor_hidden_dims": [32], "critic_hidden_dims": [32]},
                      "replay": {"capacity": 100, "memory_budget_gb": 0.1}, **train},
            "eval": eval_cfg}

#: observation layout of :func:`fusion_sac` (32 px images, 128 LiDAR points)
FUSION_SAC_SPEC = {"rgb": ((32, 32, 3), torch.uint8), "depth": ((32, 32), torch.float32),
                   "lidar": ((128, 3), torch.float32), "state": ((11,), torch.float32)}


def fusion_sac_obs(b: int) -> dict:
    return {"rgb": torch.randint(0, 256, (b, 32, 32, 3), dtype=torch.uint8), "depth": torch.rand(b, 32, 32) * 40,
            "lidar": torch.randn(b, 128, 3) * 10, "state": torch.randn(b, 11)}


def fusion_sac_batch(b: int = 8) -> dict:
    return {"obs": fusion_sac_obs(b), "next_obs": fusion_sac_obs(b), "actions": torch.rand(b, 2) * 2 - 1,
            "rewards": torch.randn(b, 1), "terminated": torch.zeros(b, 1)}


def fusion_sac(**kw):
    """SAC over the tiny fusion model (seeded): ``kw`` are algorithm settings."""
    torch.manual_seed(0)
    pol = SACActorCritic(FUSION_SAC_SPEC, 2, fusion="cpu", fusion_overrides=TINY_FUSION, latent_dim=16,
                         actor_hidden_dims=[32], critic_hidden_dims=[32])
    return SAC(pol, "cpu", actor_lr=1e-2, critic_lr=1e-2, **kw)


def one_sgd_update(alg, batch) -> list[torch.Tensor]:
    """Parameters after one update with plain SGD: Adam's first step is lr * sign(grad), which
    would turn float rounding in a near-zero gradient into a whole step."""
    alg.critic_optimizer = torch.optim.SGD(alg.policy.critic_parameters(), lr=0.1)
    alg.actor_optimizer = torch.optim.SGD(list(alg.policy.actor.parameters()), lr=0.1)
    alg.alpha_optimizer = torch.optim.SGD([alg.log_alpha], lr=0.1)
    torch.manual_seed(1)
    alg.update(batch)
    return [p.detach().clone() for p in alg.policy.parameters()]
