"""``train.overlap_collection``: the env steps in a background thread while the updates run in the
main thread, at the same time; the replay holds the env's true transitions, the counts and the
checkpoint contract are those of the sequential runner (one iteration of update lag), and the
acting copy takes the learner's weights at each iteration's start."""
from __future__ import annotations

import threading
import time

import pytest
import torch

from policies.rl import GymnasiumVecEnv, OffPolicyRunner
from policies.rl import distributed as dist_utils
from policies.rl.overlap import OverlappedCollection
from tests.rl.conftest import pendulum_cfg, pendulum_runner, record_steps

SMALL = dict(random_steps=20, learning_starts=20, overlap_collection=True, algorithm={"batch_size": 8})


def test_the_env_steps_beside_the_updates_in_another_thread():
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0)
    runner = OffPolicyRunner(env, pendulum_cfg(**SMALL), None, "cpu")
    spans: dict[str, list] = {"step": [], "update": []}
    threads: dict[str, set] = {"step": set(), "update": set()}
    step, update = env.step, runner.alg.update

    def timed(kind, fn, *args):
        threads[kind].add(threading.current_thread().name)
        t0 = time.perf_counter()
        time.sleep(0.02)  # long enough for the other thread to be inside its own call
        out = fn(*args)
        spans[kind].append((t0, time.perf_counter()))
        return out

    env.step = lambda actions: timed("step", step, actions)
    runner.alg.update = lambda batch: timed("update", update, batch)
    runner.learn(30)
    assert threads["update"] == {"MainThread"} and len(threads["step"]) == 1
    assert threads["step"] != threads["update"]
    # an update and a step were under way at once in (nearly) every iteration that updated
    together = sum(any(s0 < u1 and u0 < s1 for s0, s1 in spans["step"]) for u0, u1 in spans["update"])
    assert len(spans["update"]) == 10 and together >= 9


def test_the_replay_holds_the_true_transitions_and_the_counts_add_up():
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0)
    runner = OffPolicyRunner(env, pendulum_cfg(**SMALL), None, "cpu")
    states, _ = record_steps(env)
    runner.learn(30)
    buf = runner.replay
    assert runner.total_env_steps == 30 and len(buf) == 30
    # an iteration's updates run before its own transition is in the replay: from iteration 21 on
    assert runner.alg.num_updates == 10
    torch.testing.assert_close(buf.next_obs["state"][:30], torch.cat(states))
    torch.testing.assert_close(buf.obs["state"][1:30], buf.next_obs["state"][:29])


def test_the_acting_copy_takes_the_learners_weights_and_shares_none():
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0)
    runner = OffPolicyRunner(env, pendulum_cfg(**SMALL), None, "cpu")
    overlap = OverlappedCollection(runner)
    try:
        with torch.no_grad():
            for p in runner.policy.parameters():
                p.add_(1.0)
        assert overlap.synced == ("encoder", "actor")  # what acting reads; the critics are the learner's
        learner, acting = runner.policy.state_dict(), overlap.acting.state_dict()
        assert all(not torch.equal(learner[k], acting[k]) for k in learner if learner[k].is_floating_point())
        overlap.sync()
        for k in learner:
            assert torch.equal(learner[k], acting[k]) == k.startswith(("encoder.", "actor.")), k
        learner_storage = {p.data_ptr() for p in runner.policy.parameters()}
        assert not learner_storage & {p.data_ptr() for p in overlap.acting.parameters()}
    finally:
        overlap.close()


def test_a_resumed_overlapped_run_continues_from_its_checkpoint(tmp_path):
    first = pendulum_runner(tmp_path, overlap_collection=True)
    first.learn(80)  # checkpoints at 40 and 80
    assert first.iteration == 80 and first.total_env_steps == 80
    again = pendulum_runner(tmp_path, overlap_collection=True)
    assert again.resume() is not None and again.iteration == 80 and again.alg.num_updates == first.alg.num_updates
    again.learn(40)
    assert again.iteration == 120 and again.total_env_steps == 120


def test_several_ranks_are_refused_naming_the_key(monkeypatch):
    monkeypatch.setattr(dist_utils, "world_size", lambda: 2)
    with pytest.raises(ValueError, match="train.overlap_collection"):
        OffPolicyRunner(GymnasiumVecEnv("Pendulum-v1", num_envs=1), pendulum_cfg(**SMALL), None, "cpu")


@pytest.mark.slow
@pytest.mark.parametrize("freeze_encoder", [False, True])
def test_lanekeep_trains_with_the_renderer_in_the_collector_thread(tmp_path, freeze_encoder):
    """The SAPIEN scene, built in the main thread, renders from the collector thread; with a frozen
    encoder (feature replay, as the `*_cmd_cpu` configs train) and without."""
    import yaml

    from policies.rl.run_log import read_csv
    from tests.rl.helpers import TINY_FUSION, TINY_SENSORS
    from drivesim.cli import train

    cfg = {"experiment": {"name": "overlap", "iterations": 24, "device": "cpu"},
           "env": {"id": "DriveSim-LaneKeep-v0", "num_envs": 1,
                   "kwargs": {"town": "Town01", "start": 1, "max_episode_steps": 10, "sensors": TINY_SENSORS}},
           "train": {"random_steps": 8, "learning_starts": 8, "log_interval": 8, "save_interval": 24,
                     "overlap_collection": True, "algorithm": {"batch_size": 4, "random_shift_pad": 2},
                     "policy": {"fusion": "cpu", "fusion_overrides": TINY_FUSION, "latent_dim": 16,
                                "actor_hidden_dims": [32], "critic_hidden_dims": [32],
                                "freeze_encoder": freeze_encoder},
                     "replay": {"capacity": 100, "memory_budget_gb": 0.1}},
           "eval": {"enabled": False}}
    path = tmp_path / "overlap.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert train.main([str(path), "--run-dir", str(tmp_path / "run"), "--no-progress"]) == 0
    last = read_csv(tmp_path / "run" / "metrics.csv")[-1]
    # iterations 9..24 update, on the transitions of the iterations before each
    assert int(last["env_steps"]) == 24 and int(last["updates"]) == 16 and int(last["episodes"]) == 2
    assert float(last["critic_loss"]) >= 0 and float(last["route_completion"]) >= 0


@pytest.mark.slow
def test_the_training_benchmark_puts_the_variants_side_by_side(tmp_path, capsys):
    from tests.rl.conftest import pendulum_yaml
    from drivesim.cli import bench_train

    config = pendulum_yaml(tmp_path / "p.yaml", 100, random_steps=20, learning_starts=20, log_interval=20,
                           algorithm={"batch_size": 8})
    assert bench_train.main([config, "--iterations", "100", "--rounds", "1",
                             "--variant", "overlap=train.overlap_collection=true"]) == 0
    out = capsys.readouterr().out
    assert "| base |" in out and "| overlap |" in out and out.rstrip().endswith("x |")
    rows = tmp_path / "m.csv"
    rows.write_text("iteration,env_steps,updates,wall_time_s\n20,20,0,1.0\n40,40,10,2.0\n60,60,30,4.0\n")
    assert bench_train.steady_rates(rows) == (10.0, 10.0)  # rows 40 -> 60: 20 steps and 20 updates in 2 s
