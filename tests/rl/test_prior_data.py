"""Prior data: dataset transitions enter a frozen-encoder run's replay as features (a truncated
episode's last step dropped, a terminated one's kept), returns-to-go are the discounted sums
(with a constant tail after a step-limit cut), and the critic fitted to them starts calibrated."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from drivesim.dataset import write_episode
from policies.rl import GymnasiumVecEnv, OffPolicyRunner
from policies.rl.config import train_config
from policies.rl.prior_data import returns_to_go
from tests.rl.conftest import pendulum_cfg


def _pendulum_episode(rng: np.random.Generator, steps: int) -> dict:
    state = rng.normal(0, 1, (steps, 3)).astype(np.float32)
    applied = rng.uniform(-1, 1, (steps, 1)).astype(np.float32)
    reward = (-np.abs(state[:, 0])).astype(np.float32)  # a reward the features determine
    return {"obs": {"state": state}, "arrays": {"action": applied, "applied_action": applied,
                                                "noisy": np.zeros(steps, bool), "reward": reward},
            "labels": {"speed": np.zeros(steps, np.float32)}}


@pytest.fixture
def pendulum_dataset(tmp_path):
    (tmp_path / "episodes").mkdir()
    rng = np.random.default_rng(0)
    episodes = []
    for i, (steps, ended) in enumerate([(40, True), (60, False)]):
        ep = _pendulum_episode(rng, steps)
        write_episode(tmp_path / "episodes" / f"ep{i}.h5", ep["obs"], ep["arrays"], ep["labels"],
                      {"task": "x", "town": "Town01", "start": 1, "seed": i, "steps": steps, "terminated": ended})
        episodes.append(ep)
    return tmp_path, episodes


def test_returns_to_go_are_discounted_sums_with_a_tail_after_a_cut():
    r = np.array([1.0, 2.0, 3.0])
    assert returns_to_go(r, 0.5, True, 2) == pytest.approx([1 + 0.5 * 2 + 0.25 * 3, 2 + 0.5 * 3, 3])
    tail = 2.5 / 0.5  # the mean of the last two rewards, forever
    assert returns_to_go(r, 0.5, False, 2)[-1] == pytest.approx(3 + 0.5 * tail)


def test_prior_transitions_fill_the_replay_and_calibrate_the_critic(pendulum_dataset):
    root, episodes = pendulum_dataset
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0)
    cfg = pendulum_cfg(learning_starts=50, random_steps=10, policy={"freeze_encoder": True},
                       algorithm={"actor_warmup_updates": 1000, "gamma": 0.9},
                       prior_data={"paths": [str(root)], "critic_updates": 1500, "batch_size": 64})
    runner = OffPolicyRunner(env, cfg, None, "cpu")
    report = runner.load_prior_data()
    for p, tp in zip(runner.policy.critic.parameters(), runner.policy.critic_target.parameters()):
        assert torch.equal(p, tp)  # the target starts from the fitted critic
    runner.learn(5)  # learn() does not load them twice
    assert report["transitions"] == 40 + 59  # the cut episode's last step has no next frame
    buf = runner.replay
    states = [torch.from_numpy(e["obs"]["state"]) for e in episodes]
    # a state-only encoder is the identity: features are the recorded states, next = one step on
    torch.testing.assert_close(buf.obs["features"][:40], states[0])
    torch.testing.assert_close(buf.next_obs["features"][:39], states[0][1:])
    torch.testing.assert_close(buf.obs["features"][40:99], states[1][:59])
    assert buf.terminated[:99, 0].tolist() == [0.0] * 39 + [1.0] + [0.0] * 59
    torch.testing.assert_close(buf.actions[40:99], torch.from_numpy(episodes[1]["arrays"]["applied_action"][:59]))
    assert len(buf) == 99 + 5  # the online steps follow
    fit = report["critic_fit"]
    assert fit["last_loss"] < 0.2 * fit["first_loss"]
    assert fit["q_mean"] == pytest.approx(fit["return_mean"], abs=0.25 * abs(fit["return_mean"]))
    env.close()


def test_prior_data_config_is_checked(tmp_path):
    (tmp_path / "episodes").mkdir()
    with pytest.raises(ValueError, match="prior_data.paths: needs policy.freeze_encoder"):
        train_config({"policy": {"fusion": None}, "prior_data": {"paths": [str(tmp_path)]}})
    with pytest.raises(ValueError, match=r"prior_data.paths\[0\]: not a dataset folder"):
        train_config({"policy": {"fusion": None, "freeze_encoder": True}, "prior_data": {"paths": ["/nonexistent"]}})
    with pytest.raises(ValueError, match="prior_data.critic_updates: needs prior_data.paths"):
        train_config({"prior_data": {"critic_updates": 10}})


def test_prior_transitions_take_the_runs_state_entries_by_name(tmp_path):
    """A run whose state leaves out the acceleration reads datasets recorded with it."""
    from policies.rl.prior_data import PriorDataConfig, load_prior_transitions

    (tmp_path / "episodes").mkdir()
    ep = _pendulum_episode(np.random.default_rng(0), 20)
    full = np.tile(np.arange(4, dtype=np.float32), (20, 1))
    write_episode(tmp_path / "episodes" / "ep0.h5", {"state": full}, ep["arrays"], ep["labels"],
                  {"task": "x", "town": "Town01", "start": 1, "seed": 0, "steps": 20, "terminated": True,
                   "state_layout": ["speed", "steering", "acceleration", "junction_distance"]})
    cfg = PriorDataConfig(paths=[str(tmp_path)])
    prior = load_prior_transitions(cfg, lambda obs: obs["state"], {"state": ((3,), torch.float32)}, 0.9,
                                   torch.device("cpu"), ["speed", "steering", "junction_distance"])
    assert prior["features"].shape == (20, 3) and prior["features"][0].tolist() == [0.0, 1.0, 3.0]
    with pytest.raises(ValueError, match="sensor group 'state'"):  # without the layout: refused by shape
        load_prior_transitions(cfg, lambda obs: obs["state"], {"state": ((3,), torch.float32)}, 0.9,
                               torch.device("cpu"))


def test_a_mix_draws_its_share_of_every_batch_from_the_prior_buffer(pendulum_dataset):
    root, _ = pendulum_dataset
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0)
    cfg = pendulum_cfg(learning_starts=20, random_steps=30, policy={"freeze_encoder": True},
                       algorithm={"batch_size": 32}, prior_data={"paths": [str(root)], "mix": 0.25})
    runner = OffPolicyRunner(env, cfg, None, "cpu")
    runner.learn(30)  # random online steps, then updates on mixed batches
    prior = runner.sampler.prior
    online = runner.total_env_steps
    assert runner.alg.num_updates > 0 and online >= 30
    assert len(prior) == 99 and len(runner.replay) == len(runner.sampler) == online  # kept apart
    marks = {tuple(r.tolist()) for r in prior.obs["features"]}  # the recorded states
    for _ in range(5):
        batch = runner.sampler.sample(32)
        from_prior = sum(tuple(r.tolist()) in marks for r in batch["obs"]["features"])
        assert from_prior == 8 and batch["actions"].shape == (32, 1)  # round(0.25 x 32), counted
    env.close()


def test_a_mix_needs_prior_data_and_a_share_below_one(tmp_path):
    (tmp_path / "episodes").mkdir()
    with pytest.raises(ValueError, match=r"prior_data.mix: must be in \[0, 1\), got 1.0"):
        train_config({"policy": {"fusion": None, "freeze_encoder": True},
                      "prior_data": {"paths": [str(tmp_path)], "mix": 1.0}})
    with pytest.raises(ValueError, match="prior_data.mix: needs prior_data.paths"):
        train_config({"prior_data": {"mix": 0.5}})


@pytest.mark.parametrize("save_at", [130, 230])  # inside the seeded first episode, inside an auto-reset one
def test_a_mixed_run_resumed_mid_episode_continues_bit_identically(pendulum_dataset, tmp_path, save_at):
    """Killed after a checkpoint half-way through an episode and resumed on a fresh runner (one
    thread): the same parameters, temperature and optimiser states as the run that never stopped."""
    root, _ = pendulum_dataset
    over = dict(random_steps=30, learning_starts=30, save_interval=save_at, save_replay=True,
                algorithm={"batch_size": 16}, policy={"freeze_encoder": True},
                prior_data={"paths": [str(root)], "mix": 0.5, "critic_updates": 20})

    def runner(run_dir):
        return OffPolicyRunner(GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0), pendulum_cfg(**over), run_dir, "cpu")

    straight = runner(tmp_path / "straight")
    straight.learn(save_at + 100)  # Pendulum's episodes are 200 steps: the save falls inside one
    runner(tmp_path / "resumed").learn(save_at)
    again = runner(tmp_path / "resumed")
    assert again.resume() is not None and again.iteration == save_at
    again.learn(100)
    a, b = straight.alg, again.alg
    assert again.total_env_steps == straight.total_env_steps and b.num_updates == a.num_updates > save_at
    for (name, p), q in zip(a.policy.state_dict().items(), b.policy.state_dict().values()):
        assert torch.equal(p, q), name
    assert torch.equal(a.log_alpha, b.log_alpha)
    for opt in ("critic_optimizer", "actor_optimizer"):
        for k, state in getattr(a, opt).state_dict()["state"].items():
            for field, value in state.items():
                assert torch.equal(value, getattr(b, opt).state_dict()["state"][k][field]), (opt, k, field)
