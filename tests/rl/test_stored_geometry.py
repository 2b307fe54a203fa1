"""Stored LiDAR geometry: the runner's replay keeps each cloud's sampling and grouping, and an
update that reads them moves the weights exactly as one that computes them."""
from __future__ import annotations

import torch
from tensordict import TensorDict

from policies.encoders.pointnet2 import GEOMETRY_KEY
from policies.rl import OffPolicyRunner
from policies.rl.networks import SACActorCritic
from policies.rl.sac import SAC
from tests.rl.helpers import TINY_FUSION

POINTS = TINY_FUSION["pointnet2"]["num_points"]
SPEC = {"lidar": ((POINTS, 3), torch.float32), "state": ((4,), torch.float32)}
LIDAR_ONLY = {**TINY_FUSION, "modalities": ["lidar"]}


class CloudEnv:
    """Random LiDAR clouds and states; every env's episode ends after 5 steps, with the true
    last observation in ``final_observation`` (as the drivesim envs report it)."""

    num_envs, num_actions = 2, 2

    def __init__(self, points: int = POINTS) -> None:
        self.g = torch.Generator().manual_seed(0)
        self.points, self.t = points, 0
        self.obs = self._draw()
        self.final_lidar: list[torch.Tensor] = []

    def _draw(self) -> TensorDict:
        return TensorDict({"lidar": torch.randn(2, self.points, 3, generator=self.g) * 10,
                           "state": torch.randn(2, 4, generator=self.g)}, batch_size=[2])

    def get_observations(self) -> TensorDict:
        return self.obs

    def step(self, actions: torch.Tensor):
        self.t += 1
        nxt = self._draw()
        done = torch.full((2,), self.t % 5 == 0)
        extras = {"time_outs": done.clone()}
        if done.any():
            extras.update(final_observation=nxt.clone(), final_mask=done)
            self.final_lidar.append(nxt["lidar"].clone())
            nxt = self._draw()  # the reset observation the agent acts on next
        self.obs = nxt
        return nxt, torch.ones(2), done.long(), extras


def _runner(env: CloudEnv) -> OffPolicyRunner:
    cfg = {"seed": 0, "random_steps": 8, "learning_starts": 8, "log_interval": 100, "save_interval": 10**6,
           "algorithm": {"batch_size": 4},
           "policy": {"fusion": "cpu", "fusion_overrides": LIDAR_ONLY, "latent_dim": 8,
                      "actor_hidden_dims": [16], "critic_hidden_dims": [16]},
           "replay": {"capacity": 100}}
    return OffPolicyRunner(env, cfg, None, "cpu")


def test_the_replay_holds_the_geometry_of_each_stored_cloud_final_observations_included():
    env = CloudEnv()
    runner = _runner(env)
    assert GEOMETRY_KEY in runner.replay.spec
    runner.learn(10)
    buf, lidar_enc = runner.replay, runner.policy.encoder.fusion.encoders["lidar"]
    assert len(buf) == 20 and runner.alg.num_updates > 0
    for group in (buf.obs, buf.next_obs):
        clouds = group["lidar"][:20].float()  # as the replay gives them back (float16 storage)
        assert torch.equal(group[GEOMETRY_KEY][:20], lidar_enc.geometry(clouds))
    # steps 5 and 10 ended episodes: their next observation is the true last cloud, not the reset
    torch.testing.assert_close(buf.next_obs["lidar"][8:10].float(), env.final_lidar[0], atol=0.02, rtol=1e-3)


def test_clouds_that_are_resampled_store_no_geometry():
    runner = _runner(CloudEnv(points=POINTS + 10))
    assert GEOMETRY_KEY not in runner.replay.spec and not runner.precomputed
    runner.learn(9)
    assert runner.alg.num_updates > 0


def _alg() -> SAC:
    torch.manual_seed(0)
    pol = SACActorCritic({"rgb": ((32, 32, 3), torch.uint8), "depth": ((32, 32), torch.float32), **SPEC}, 2,
                         fusion="cpu", fusion_overrides=TINY_FUSION, latent_dim=16,
                         actor_hidden_dims=[32], critic_hidden_dims=[32])
    return SAC(pol, "cpu", actor_lr=1e-2, critic_lr=1e-2, random_shift_pad=2)


def test_an_update_on_stored_geometry_moves_the_weights_as_one_that_computes_it():
    g = torch.Generator().manual_seed(1)

    def obs() -> dict[str, torch.Tensor]:
        return {"rgb": torch.randint(0, 256, (8, 32, 32, 3), dtype=torch.uint8, generator=g),
                "depth": torch.rand(8, 32, 32, generator=g) * 40, "lidar": torch.randn(8, POINTS, 3, generator=g) * 10,
                "state": torch.randn(8, 4, generator=g)}

    batch = {"obs": obs(), "next_obs": obs(), "actions": torch.rand(8, 2, generator=g) * 2 - 1,
             "rewards": torch.randn(8, 1, generator=g), "terminated": torch.zeros(8, 1)}
    computing, reading = _alg(), _alg()
    enc = reading.policy.encoder
    stored = {**batch, **{k: enc.with_precomputed(batch[k]) for k in ("obs", "next_obs")}}
    assert GEOMETRY_KEY in stored["obs"]
    for seed in range(3):  # critic, actor and temperature steps, targets included
        torch.manual_seed(seed)
        out_a = computing.update(batch)
        torch.manual_seed(seed)
        out_b = reading.update(stored)
        assert out_a.keys() == out_b.keys() and out_a["critic_loss"] > 0
    for (name, a), b in zip(computing.policy.state_dict().items(), reading.policy.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6, msg=name)


def test_the_policy_acts_on_the_stored_grouping_instead_of_grouping_each_cloud_again(monkeypatch):
    from policies.encoders.pointnet2 import SetAbstraction

    grouped_in_forward = []
    forward = SetAbstraction.forward

    def counting(self, xyz, feats, index=None):
        grouped_in_forward.append(index is None)
        return forward(self, xyz, feats, index)

    monkeypatch.setattr(SetAbstraction, "forward", counting)
    runner = _runner(CloudEnv())
    runner.cfg.random_steps = 0  # the policy acts from the first step
    runner.cfg.learning_starts = 10**6  # collection only: no update encodes batches
    runner.learn(6)
    assert len(grouped_in_forward) >= 6 and not any(grouped_in_forward)
