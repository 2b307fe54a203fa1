"""The two SAC recipes of the shipped configs: SAC as the learner on a frozen pretrained encoder
(no BC actor, no BC term, no prior data) and BC-SAC fine-tuning (RLPD's mix, LayerNorm critics,
many updates per step, a bounded residual on the BC actor)."""
from __future__ import annotations

import dataclasses
import json

import pytest
import torch

from drivesim.cli import train
from policies.pretrain.driving_model import load_bc_model, spec_from_plain
from policies.rl.branched import BranchedActor
from policies.rl.builders import build_section
from policies.rl.networks import ResidualActor



@pytest.fixture(scope="module")
def bc_file(tmp_path_factory):
    """A tiny command-branched BC model of 64 px sensors (two synthetic episodes, 2 updates)."""
    from drivesim.cli.bench_bc_memory import synthetic_dataset
    from drivesim.cli.pretrain_driving import main
    from tests.rl.helpers import TINY_FUSION_64

    root = tmp_path_factory.mktemp("recipe_bc")
    synthetic_dataset(root / "data", episodes=2, steps=24)
    fusion = TINY_FUSION_64
    assert main(["--data", str(root / "data"), "--out", str(root / "bc"), "max_updates=2", "val_fraction=0",
                 "policy.actor_branches=command", "policy.latent_dim=16",
                 "policy.fusion_overrides=" + json.dumps(fusion)]) == 0
    return root / "bc" / "bc.pt", fusion, root / "data"


def _built(name: str, bc_file, *extra: str):
    path, fusion, _ = bc_file
    cfg = train.build_config(train.resolve_config_path(name),
                             [f"train.policy.pretrained={path}", "train.policy.latent_dim=16",
                              "train.policy.fusion_overrides=" + json.dumps(fusion), *extra])
    _, payload = load_bc_model(path)
    # the runner fills the state's layout in from the env; here the BC file's stands in for it
    policy_cfg = dataclasses.replace(cfg.train.policy, state_layout=tuple(payload["state_layout"]))
    policy = build_section(policy_cfg, "policy", spec_from_plain(payload["obs_spec"]), 2)
    algorithm = build_section(cfg.train.algorithm, "algorithm", policy, torch.device("cpu"))
    return cfg, payload, policy, algorithm


def test_the_scratch_recipe_reads_the_encoder_and_nothing_of_the_bc_actor(bc_file):
    cfg, payload, policy, algorithm = _built("lanekeep_frozen_sac_cpu", bc_file)
    pol = cfg.train.policy
    assert pol.freeze_encoder and not pol.pretrained_actor and pol.residual_scale == 0
    assert cfg.train.algorithm.bc_weight == 0 and algorithm.bc_actor is None and algorithm.bc_scale() == 0
    assert not cfg.train.prior_data.paths and cfg.train.prior_data.critic_updates == 0 and cfg.train.random_steps > 0
    bc = {k.removeprefix("policy."): v for k, v in payload["state_dict"].items()}
    encoder = {k: v for k, v in policy.state_dict().items() if k.startswith("encoder.")}
    assert encoder and all(torch.equal(v, bc[k]) for k, v in encoder.items())  # the pretrained encoder, as is
    actor = {k: v for k, v in policy.state_dict().items() if k.startswith("actor.")}
    assert isinstance(policy.actor, BranchedActor) and not isinstance(policy.actor, ResidualActor)
    assert all(k in bc and bc[k].shape == v.shape for k, v in actor.items())  # the BC file has an actor ...
    assert not any(torch.equal(v, bc[k]) for k, v in actor.items() if v.dim() == 2)  # ... and none of it is read
    assert all(not p.requires_grad for p in policy.encoder.parameters())


def test_the_fine_tune_recipe_is_rlpd_on_a_bounded_residual_of_the_bc_actor(bc_file):
    data = str(bc_file[2])
    cfg, payload, policy, algorithm = _built("navigate_finetune_cpu", bc_file, f"train.prior_data.paths=[{data}]")
    t = cfg.train
    assert t.updates_per_step >= 4 and t.prior_data.mix == 0.5 and t.policy.critic_layer_norm
    assert t.policy.freeze_encoder and t.policy.pretrained_actor and 0 < t.policy.residual_scale <= 0.1
    assert isinstance(policy.actor, ResidualActor) and isinstance(policy.actor.base, BranchedActor)
    bc = {k.removeprefix("policy."): v for k, v in payload["state_dict"].items()}
    base = {f"actor.{k}": v for k, v in policy.actor.base.state_dict().items()}
    assert base and all(torch.equal(v, bc[k]) for k, v in base.items())  # it starts from the BC actor
    h = torch.randn(16, policy.encoder.out_dim)  # every branch's head starts exactly at the BC actor's
    assert len(set(policy.actor.base.command(h).tolist())) > 1
    assert torch.equal(policy.actor.deterministic(h), policy.actor.base.deterministic(h))
    # the pull towards BC decays to nothing within the run's updates
    assert algorithm.bc_actor is not None and algorithm.bc_scale() == t.algorithm.bc_weight > 0
    total_updates = cfg.experiment.iterations * t.updates_per_step
    assert 0 < t.algorithm.bc_decay_updates <= total_updates
    algorithm.num_updates = t.algorithm.bc_decay_updates
    assert algorithm.bc_scale() == 0
    assert cfg.env.kwargs["sensors"]["state"] == {"route": "target"}  # the leaderboard's target point, no waypoints
    assert len(set(cfg.env.kwargs["town"])) == 16 and all(t.startswith("random:") for t in cfg.env.kwargs["town"])


@pytest.mark.parametrize("name", ["lanekeep_frozen_sac_cpu", "navigate_finetune_cpu"])
def test_the_recipes_train_on_no_town_they_are_evaluated_on(name, bc_file):
    from drivesim.evaluation.suite import load_suite
    from scenes.presets import town_split

    data = [f"train.prior_data.paths=[{bc_file[2]}]"] if name == "navigate_finetune_cpu" else []
    cfg, *_ = _built(name, bc_file, *data)
    pool = set(cfg.env.kwargs["town"])
    assert {town_split(t) for t in pool} == {"train"}
    assert not pool & {r.town for s in (load_suite("test"), load_suite("dev")) for r in s.routes}
    assert not pool & set(cfg.eval.towns) or not cfg.eval.enabled
