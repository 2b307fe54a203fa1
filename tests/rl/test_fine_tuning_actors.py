"""Fine-tuning actors: the residual actor corrects a fixed (BC) actor within a bound, starting
exactly at it; AWAC moves the actor towards better actions of the replay only."""
from __future__ import annotations

import pytest
import torch

from policies.rl.config import train_config
from policies.rl.networks import ResidualActor, SACActorCritic
from policies.rl.sac import SAC

SPEC = {"state": ((6,), torch.float32)}


def _policy(scale: float = 0.3) -> SACActorCritic:
    torch.manual_seed(0)
    return SACActorCritic(SPEC, 2, fusion=None, actor_hidden_dims=[32], critic_hidden_dims=[32], residual_scale=scale)


def test_starts_at_the_base_and_never_leaves_the_bound():
    pol = _policy(0.3)
    assert isinstance(pol.actor, ResidualActor)
    h = pol.encoder({"state": torch.randn(64, 6)})
    base_mu = pol.actor.base(h)[0].detach()
    assert torch.equal(pol.actor.deterministic(h), torch.tanh(base_mu))
    base_before = {k: v.clone() for k, v in pol.actor.base.state_dict().items()}
    assert {id(p) for p in pol.actor.parameters()} == {id(p) for p in pol.actor.residual.parameters()}
    alg = SAC(pol, batch_size=64, actor_lr=1e-2, critic_lr=1e-2, actor_warmup_updates=0, init_temperature=1e-4)
    gen = torch.Generator().manual_seed(1)
    for _ in range(150):  # rewards favour steering +1 far beyond the bound
        obs = {"state": torch.randn(64, 6, generator=gen)}
        actions = torch.rand(64, 2, generator=gen) * 2 - 1
        batch = {"obs": obs, "next_obs": {"state": torch.randn(64, 6, generator=gen)}, "actions": actions,
                 "rewards": 10 * actions[:, :1], "terminated": torch.ones(64, 1)}
        alg.update(batch)
    mu = pol.actor(h)[0].detach()
    shift = mu - base_mu
    assert shift[:, 0].mean() > 0.2  # it did follow the critic towards +1 ...
    assert shift.abs().max() <= 0.3 + 1e-6  # ... but no further than the bound
    for k, v in pol.actor.base.state_dict().items():
        assert torch.equal(v, base_before[k]), k  # the base never trains
    again = _policy(0.3)
    again.load_state_dict(pol.state_dict())  # what a checkpoint restores
    assert torch.equal(again.actor.deterministic(h), pol.actor.deterministic(h))


def test_residual_needs_the_bc_actor_and_a_non_negative_scale():
    with pytest.raises(ValueError, match=r"train\.policy\.residual_scale: needs policy\.pretrained_actor"):
        train_config({"policy": {"residual_scale": 0.3}}, "train")
    with pytest.raises(ValueError, match=r"residual_scale: must be >= 0"):
        train_config({"policy": {"residual_scale": -1}})


def test_log_prob_of_a_sampled_action_is_the_sampled_log_prob():
    pol = _policy(0.0)
    h = pol.encoder({"state": torch.randn(16, 6)})
    torch.manual_seed(3)
    a, logp = pol.actor.sample(h)
    assert torch.allclose(pol.actor.log_prob(h, a), logp, atol=1e-3)


def test_awac_moves_towards_the_better_replay_actions_only():
    pol = _policy(0.0)
    alg = SAC(pol, batch_size=64, actor_lr=3e-3, critic_lr=1e-2, actor_objective="awac", awac_lambda=0.3)
    gen = torch.Generator().manual_seed(2)
    obs = {"state": torch.randn(256, 6, generator=gen)}
    # the replay holds steering in [-0.5, 0.5] only; reward grows with it
    actions = torch.stack([torch.rand(256, generator=gen) - 0.5, torch.zeros(256)], 1)
    for _ in range(300):
        i = torch.randint(0, 256, (64,), generator=gen)
        batch = {"obs": {"state": obs["state"][i]}, "next_obs": {"state": obs["state"][i]}, "actions": actions[i],
                 "rewards": actions[i, :1], "terminated": torch.ones(64, 1)}
        out = alg.update(batch)
    assert "actor_loss" in out and "entropy" not in out  # no entropy term: AWAC's actor is weighted likelihood
    steer = pol.actor.deterministic(pol.encoder(obs))[:, 0]
    assert steer.mean() > 0.2  # towards the best steering the data holds ...
    assert steer.max() < 0.75  # ... not beyond it, where a critic's gradient would have taken it
