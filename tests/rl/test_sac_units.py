"""SAC internals on the fusion encoder: who trains the encoder, random shifts, config errors."""
from __future__ import annotations

import pytest
import torch

from policies.rl.augment import augment_images, random_shift
from policies.rl.networks import SACActorCritic
from policies.rl.config import train_config
from policies.rl.sac import SAC
from tests.rl.helpers import FUSION_SAC_SPEC as SPEC, TINY_FUSION
from tests.rl.helpers import fusion_sac as _alg, fusion_sac_batch as _batch, fusion_sac_obs as _obs


def _snap(module):
    return [p.detach().clone() for p in module.parameters()]


def _changed(before, module):
    return any(not torch.equal(a, b) for a, b in zip(before, module.parameters()))


def test_encoder_trains_through_the_critic_only():
    alg = _alg(random_shift_pad=2)
    assert alg.target_entropy == -2.0  # -|A|
    enc, actor = _snap(alg.policy.encoder), _snap(alg.policy.actor)
    alg.critic_optimizer.step = lambda *a, **k: None  # freeze the critic step: the actor step alone
    alg.update(_batch())
    assert not _changed(enc, alg.policy.encoder)  # the actor loss never reaches the encoder
    assert _changed(actor, alg.policy.actor)
    alg2 = _alg()
    enc2, tgt2 = _snap(alg2.policy.encoder), _snap(alg2.policy.encoder_target)
    alg2.update(_batch())
    assert _changed(enc2, alg2.policy.encoder)  # ... and the critic loss does
    # Polyak: the target moved by tau of the way towards the online encoder
    for t0, p, t in zip(tgt2, alg2.policy.encoder.parameters(), alg2.policy.encoder_target.parameters()):
        torch.testing.assert_close(t, t0 + alg2.tau * (p - t0))


def test_random_shift_moves_images_by_whole_pixels_within_pad():
    x = torch.zeros(16, 1, 12, 12)
    x[:, :, 6, 6] = 1.0
    y = random_shift(x, 2)
    assert y.shape == x.shape
    pos = (y[:, 0] > 0.5).nonzero()[:, 1:]
    assert len(pos) == 16  # one bright pixel per image, not smeared
    assert ((pos - 6).abs() <= 2).all() and len({tuple(p.tolist()) for p in pos}) > 1
    raw = _obs(3)
    obs = augment_images(raw, 4)
    assert obs["rgb"].shape == (3, 3, 32, 32) and obs["rgb"].max() <= 1.0
    assert obs["depth"].shape == (3, 1, 32, 32) and obs["state"] is raw["state"] and obs["lidar"] is raw["lidar"]
    assert augment_images(raw, 0)["rgb"] is raw["rgb"]  # pad 0: augmentation off


def test_random_shift_is_a_replicate_padded_random_crop_of_any_dtype():
    """Each image equals its crop of the edge-replicated padding at the drawn offsets, exactly."""
    x = torch.randint(0, 256, (6, 3, 9, 11), dtype=torch.uint8)
    torch.manual_seed(3)
    y = random_shift(x, 2)
    torch.manual_seed(3)
    offsets = torch.randint(0, 5, (6, 2))  # the same draw: (x, y) per image
    padded = torch.nn.functional.pad(x.float(), (2, 2, 2, 2), mode="replicate").to(torch.uint8)
    assert y.dtype == torch.uint8 and y.shape == x.shape
    for i, (ox, oy) in enumerate(offsets.tolist()):
        assert torch.equal(y[i], padded[i, :, oy:oy + 9, ox:ox + 11])
    assert len({tuple(o) for o in offsets.tolist()}) > 1


@pytest.mark.parametrize("over,key", [({"algorithm": {"tau": 0.0}}, "algorithm.tau"),
                                      ({"algorithm": {"target_entropy": "high"}}, "algorithm.target_entropy"),
                                      ({"algorithm": {"batch_size": 0}}, "algorithm.batch_size")])
def test_bad_algorithm_values_name_the_key(over, key):
    pol = SACActorCritic({"state": ((3,), torch.float32)}, 1, fusion=None)
    with pytest.raises(ValueError, match=key):
        SAC(pol, "cpu", **over["algorithm"])


@pytest.mark.parametrize("over,key", [({"replay": {"capacty": 5}}, "replay.capacty: unknown"),
                                      ({"num_steps_per_env": 0}, "num_steps_per_env"),
                                      ({"algorithm": {"gamma": "x"}}, "algorithm.gamma: expected a number"),
                                      ({"policy": {"latent_dim": 1.5}}, "policy.latent_dim: expected an int")])
def test_bad_train_config_names_the_key(over, key):
    with pytest.raises(ValueError, match=key):
        train_config(over)


def test_fusion_modalities_missing_from_the_observation_are_named():
    with pytest.raises(ValueError, match=r"policy.fusion: fusion modalities \['lidar'\]"):
        SACActorCritic({k: v for k, v in SPEC.items() if k != "lidar"}, 2, fusion="cpu", fusion_overrides=TINY_FUSION)


def test_a_frozen_encoder_stays_fixed_while_the_heads_learn():
    torch.manual_seed(0)
    pol = SACActorCritic(SPEC, 2, fusion="cpu", fusion_overrides=TINY_FUSION, latent_dim=16,
                         actor_hidden_dims=[32], critic_hidden_dims=[32], freeze_encoder=True)
    alg = SAC(pol, "cpu", actor_lr=1e-2, critic_lr=1e-2, random_shift_pad=2)
    encoder = {k: v.clone() for k, v in pol.encoder.state_dict().items()}  # BatchNorm statistics too
    actor, critic = _snap(pol.actor), _snap(pol.critic)
    batch = _batch()
    for _ in range(3):
        out = alg.update(batch)
    assert all(torch.equal(v, pol.encoder.state_dict()[k]) for k, v in encoder.items())
    assert _changed(actor, pol.actor) and _changed(critic, pol.critic) and out["critic_loss"] > 0
    assert not pol.encoder.training and pol.training  # the encoder stays in eval mode under train()
    # its target is itself: the TD target from the shared pass equals the one through encoder_target
    with torch.no_grad():
        h_next = pol.encoder(batch["next_obs"])
        torch.manual_seed(1)
        a = alg.td_target_from_features(batch["rewards"], batch["terminated"], h_next)
        torch.manual_seed(1)
        b = alg.td_target(batch["rewards"], batch["terminated"], batch["next_obs"])
    assert torch.allclose(a, b)


def test_train_mode_reaches_every_module_that_learns_and_no_target():
    alg = _alg()
    pol = alg.policy
    for mode in (False, True, True, False, True):  # repeated calls skip a subtree already set
        pol.train(mode)
        assert all(m.training == mode for m in [*pol.encoder.modules(), *pol.actor.modules(), *pol.critic.modules()])
        assert not any(m.training for m in pol.encoder_target.modules())
    alg.update(_batch())
    assert all(m.training for m in pol.encoder.modules()) and not any(m.training for m in pol.encoder_target.modules())


def test_actor_warmup_updates_train_the_critic_alone_first():
    alg = _alg(actor_warmup_updates=2)
    actor = _snap(alg.policy.actor)
    batch = _batch()
    for _ in range(2):
        assert "actor_loss" not in alg.update(batch)
    assert not _changed(actor, alg.policy.actor)
    assert "actor_loss" in alg.update(batch) and _changed(actor, alg.policy.actor)


def test_fused_adam_takes_the_same_step_as_the_loop():
    """One update from the same state and batch moves every parameter alike (to float rounding;
    over several updates rounding differences grow through the hard top-k of SCP)."""
    batch = _batch()
    fused, loop = _alg(), _alg(fused_adam=False)
    torch.manual_seed(5)
    fused.update(batch)
    torch.manual_seed(5)
    loop.update(batch)
    moved = 0
    for (name, a), b, init in zip(fused.policy.named_parameters(), loop.policy.parameters(), _alg().policy.parameters()):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6, msg=name)
        moved += not torch.equal(a, init)
    assert moved > 10


def test_the_bc_term_holds_the_actor_near_its_start_and_decays():
    batch = _batch()
    free, held = _alg(), _alg(bc_weight=50.0, bc_decay_updates=10)
    start = held.bc_actor.deterministic(held.policy.encoder(batch["obs"])).detach()
    for _ in range(4):
        free.update(batch)
        held.update(batch)
    with torch.no_grad():
        def drift(alg):
            return (alg.policy.actor.deterministic(alg.policy.encoder(batch["obs"])) - start).abs().mean()
        assert drift(held) < 0.5 * drift(free)
    assert held.bc_scale() == pytest.approx(50.0 * (1 - 4 / 10)) and free.bc_actor is None
    assert "bc_actor" in held.state_dict()


def test_layer_norm_critics_normalise_every_hidden_layer_and_train():
    """``critic_layer_norm`` (RLPD): a LayerNorm after each hidden Linear of both Q heads and their
    targets, none in the actor; built from the config key as the runner builds it."""
    from policies.rl.builders import build_section
    from policies.rl.config import PolicyConfig
    from scenes.configtools import from_dict

    cfg = from_dict(PolicyConfig, {"fusion": "cpu", "fusion_overrides": TINY_FUSION, "latent_dim": 16,
                                   "actor_hidden_dims": [32], "critic_hidden_dims": [32, 16],
                                   "critic_layer_norm": True}, "policy")
    torch.manual_seed(0)
    pol = build_section(cfg, "policy", SPEC, 2)
    for head in (pol.critic.q1, pol.critic.q2, pol.critic_target.q1, pol.critic_target.q2):
        kinds = [type(m).__name__ for m in head]
        assert kinds[:3] == ["Linear", "LayerNorm", "ReLU"] and kinds.count("LayerNorm") == 2 and kinds[-1] == "Linear"
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in pol.actor.modules())
    plain = SACActorCritic(SPEC, 2, fusion="cpu", fusion_overrides=TINY_FUSION, latent_dim=16,
                           actor_hidden_dims=[32], critic_hidden_dims=[32, 16])
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in plain.critic.modules())
    alg = SAC(pol, "cpu", critic_lr=1e-2)
    critic = _snap(pol.critic)
    out = alg.update(_batch())
    assert _changed(critic, pol.critic) and torch.isfinite(torch.tensor(out["critic_loss"]))
