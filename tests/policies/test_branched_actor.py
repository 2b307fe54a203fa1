"""The command-branched actor (CIL): each command's samples go to their own head."""
import json

import pytest
import torch

from policies.rl.branched import BranchedActor, command_offset
from policies.rl.networks import SACActorCritic
from tests.policies.helpers import COMMAND_LAYOUT

SPEC = {"state": ((8,), torch.float32)}


def _state(command: int, batch: int = 3) -> torch.Tensor:
    s = torch.randn(batch, 8)
    s[:, 3:7] = 0.0
    s[:, 3 + command] = 1.0
    return s


def test_each_command_is_routed_to_its_own_branch():
    torch.manual_seed(0)
    policy = SACActorCritic(SPEC, 2, fusion=None, actor_hidden_dims=[16], critic_hidden_dims=[16],
                            actor_branches="command", state_layout=COMMAND_LAYOUT)
    actor = policy.actor
    assert isinstance(actor, BranchedActor) and len(actor.heads) == 4 and actor.command_at == 3
    for k in range(4):
        h = policy.encoder({"state": _state(k)})
        assert torch.equal(actor.command(h), torch.full((3,), k))
        assert torch.allclose(actor.raw(h), actor.heads[k](h))  # exactly branch k's output
        actor.zero_grad()
        actor.sample(h)[0].sum().backward()
        grads = [any(p.grad is not None and p.grad.abs().sum() > 0 for p in head.parameters())
                 for head in actor.heads]
        assert grads == [i == k for i in range(4)]  # only its branch learns from it
    a = policy.act_inference({"state": torch.cat([_state(0, 1), _state(2, 1)])})
    assert a.shape == (2, 2) and a.abs().max() <= 1
    mixed = policy.encoder({"state": torch.cat([_state(3, 2), _state(0, 1), _state(3, 1), _state(1, 1)])})
    rows = actor.raw(mixed)  # each row from its own head, whatever the batch's other commands
    for i, k in enumerate([3, 3, 0, 3, 1]):
        assert torch.allclose(rows[i], actor.heads[k](mixed[i:i + 1])[0], atol=1e-6)


def test_the_layout_must_hold_the_command_one_hot():
    assert command_offset(COMMAND_LAYOUT, 8, 40) == 35  # after 32 sensor features and 3 ego entries
    with pytest.raises(ValueError, match="policy.actor_branches: command branches need the state's command"):
        SACActorCritic(SPEC, 2, fusion=None, actor_branches="command", state_layout=[f"x{i}" for i in range(8)])
    with pytest.raises(ValueError, match="policy.state_layout: names 3 entries but the state has 8"):
        SACActorCritic(SPEC, 2, fusion=None, actor_branches="command", state_layout=COMMAND_LAYOUT[:3])
    with pytest.raises(ValueError, match="policy.actor_branches: must be one of none, command"):
        SACActorCritic(SPEC, 2, fusion=None, actor_branches="turns", state_layout=COMMAND_LAYOUT)


TARGET_LAYOUT = ["speed", "steering", "acceleration", "target_x", "target_y", "command_follow", "command_left",
                 "command_straight", "command_right", "junction_distance"]


def test_the_follow_branch_can_be_kept_from_the_target_point(tmp_path):
    torch.manual_seed(0)
    spec = {"state": ((10,), torch.float32)}
    kw = dict(fusion=None, actor_hidden_dims=[16], critic_hidden_dims=[16], actor_branches="command",
              state_layout=TARGET_LAYOUT)
    blind, sees = SACActorCritic(spec, 2, follow_target=False, **kw), SACActorCritic(spec, 2, **kw)
    sees.actor.load_state_dict(blind.actor.state_dict())
    state = torch.zeros(2, 10)
    state[:, 3:5] = torch.tensor([[20.0, 25.0], [20.0, -25.0]])  # the target far left, then far right
    for command in range(4):
        state[:, 5:9] = 0.0
        state[:, 5 + command] = 1.0
        h = blind.encoder({"state": state})
        moved = [not torch.allclose(p.actor.raw(h)[0], p.actor.raw(h)[1]) for p in (blind, sees)]
        # the follow branch reads no target (both rows alike); every turn branch and the default read it
        assert moved == [command != 0, True]
    with pytest.raises(ValueError, match="policy.follow_target: false needs the target point in the state"):
        SACActorCritic(SPEC, 2, follow_target=False, **{**kw, "state_layout": COMMAND_LAYOUT})
    from policies.rl.config import PolicyConfig

    with pytest.raises(ValueError, match="policy.follow_target: false needs policy.actor_branches=command"):
        PolicyConfig(fusion=None, follow_target=False).validate()
    # a SAC actor started from such a BC actor must hide the target too, or it drives otherwise
    from policies.rl.bc_file import FORMAT, BCFileError, load_pretrained_into

    path = tmp_path / "bc.pt"
    torch.save({"format": FORMAT, "policy_config": {"follow_target": False}, "obs_spec": {}, "num_actions": 2,
                "state_dict": {f"policy.{k}": v for k, v in blind.state_dict().items()}}, path)
    load_pretrained_into(SACActorCritic(spec, 2, follow_target=False, **kw), path, actor=True)
    with pytest.raises(BCFileError, match="trained with policy.follow_target=false; set the same"):
        load_pretrained_into(SACActorCritic(spec, 2, **kw), path, actor=True)


def test_bc_trains_a_branched_model_that_a_policy_spec_loads(tmp_path):
    from policies.evaluation import resolve_policy
    from tests.rl.helpers import TINY_FUSION
    from drivesim.cli.bench_bc_memory import synthetic_dataset
    from drivesim.cli.pretrain_driving import main

    data = tmp_path / "data"
    synthetic_dataset(data, episodes=2, steps=24)
    fusion = {**TINY_FUSION, "vit": {**TINY_FUSION["vit"], "image_size": 64},
              "densenet": {**TINY_FUSION["densenet"], "image_size": 64}}
    assert main(["--data", str(data), "--out", str(tmp_path / "bc"), "max_updates=2", "val_fraction=0",
                 "policy.actor_branches=command", "policy.latent_dim=16",
                 "policy.fusion_overrides=" + json.dumps(fusion)]) == 0
    spec = resolve_policy(str(tmp_path / "bc" / "bc.pt"))
    assert isinstance(spec.policy.model.policy.actor, BranchedActor)


class CommandEnv:
    """States with a command one-hot that changes every 4 steps; the env names its layout."""

    num_envs, num_actions, state_layout = 2, 2, COMMAND_LAYOUT

    def __init__(self) -> None:
        self.t = 0
        self.obs = self._draw()

    def _draw(self):
        from tensordict import TensorDict

        s = torch.randn(2, 8)
        s[:, 3:7] = 0.0
        s[:, 3 + (self.t // 4) % 4] = 1.0
        return TensorDict({"state": s}, batch_size=[2])

    def get_observations(self):
        return self.obs

    def step(self, actions):
        self.t += 1
        self.obs = self._draw()
        extras = {"time_outs": torch.zeros(2, dtype=torch.bool)}
        return self.obs, torch.ones(2), torch.zeros(2, dtype=torch.long), extras


def test_sac_learns_a_branched_actor_and_its_checkpoint_rebuilds_it(tmp_path):
    from policies.rl import OffPolicyRunner
    from policies.rl.builders import load_inference_policy

    cfg = {"seed": 0, "random_steps": 8, "learning_starts": 8, "log_interval": 100, "save_interval": 10**6,
           "algorithm": {"batch_size": 4}, "replay": {"capacity": 100},
           "policy": {"fusion": None, "actor_hidden_dims": [16], "critic_hidden_dims": [16],
                      "actor_branches": "command"}}
    runner = OffPolicyRunner(CommandEnv(), cfg, None, "cpu")
    assert isinstance(runner.policy.actor, BranchedActor) and runner.cfg.policy.state_layout == tuple(COMMAND_LAYOUT)
    runner.learn(16)
    path = runner.save(tmp_path / "model_00000016.pt")
    act, payload = load_inference_policy(path)
    assert payload["config"]["policy"]["state_layout"] == COMMAND_LAYOUT
    obs = {"state": torch.cat([_state(1, 1), _state(3, 1)])}
    assert torch.allclose(act(obs), runner.policy.act_inference(obs))
