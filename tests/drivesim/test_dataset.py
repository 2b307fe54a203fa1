"""Expert datasets: shards round-trip, noise bursts carry the expert's clean action as the label,
collection resumes after SIGKILL without duplicated or lost episodes, and the torch Dataset reads
the shards with SAC's augmentation."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml

from drivesim.dataset import (DatasetConfig, NoiseConfig, ShardError, collect, dataset_config, list_episodes,
                              read_episode, read_meta, write_episode)
from drivesim.dataset.noise import BurstNoise
from drivesim.dataset.path_labels import PATH_LABELS, path_lateral
from drivesim.expert import ExpertConfig, ScriptedExpert

REPO = Path(__file__).resolve().parents[2]
TINY = {"rgb": {"width": 16, "height": 16}, "depth": {"width": 16, "height": 16}, "lidar": {"enabled": False}}
STEPS = 60


def tiny_config(**over) -> DatasetConfig:
    data = {"starts": [1], "seeds": [0], "max_episode_steps": STEPS, "sensors": TINY,
            "noise": {"probability": 0.15, "duration_steps": [5, 10]}}
    data.update(over)
    return dataset_config(data)


def test_shard_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(0)
    obs = {"rgb": rng.integers(0, 256, (40, 8, 8, 3), dtype=np.uint8),
           "depth": rng.random((40, 8, 8)).astype(np.float16), "state": rng.random((40, 8)).astype(np.float32)}
    arrays = {"action": rng.random((40, 2)).astype(np.float32), "noisy": rng.random(40) < 0.3}
    labels = {"command": rng.integers(0, 4, 40), "speed": rng.random(40).astype(np.float32)}
    path = write_episode(tmp_path / "ep.h5", obs, arrays, labels, {"steps": 40, "town": "Town01"})
    back = read_episode(path)
    assert back["meta"] == {"steps": 40, "town": "Town01"}
    for group, ref in (("obs", obs), ("labels", labels)):
        for k, v in ref.items():
            assert back[group][k].dtype == v.dtype and np.array_equal(back[group][k], v), (group, k)
    for k, v in arrays.items():
        assert back[k].dtype == v.dtype and np.array_equal(back[k], v), k
    assert not list(tmp_path.glob("*.tmp"))
    (tmp_path / "junk.h5").write_bytes(b"\x89HDF not really")
    with pytest.raises(ShardError, match="junk.h5"):
        read_meta(tmp_path / "junk.h5")


def test_noise_bursts_are_short_triangles():
    noise = BurstNoise(NoiseConfig(probability=0.1, duration_steps=(5, 10), steer=0.4, pedal=0.2), seed=3)
    draws = [noise() for _ in range(2000)]
    flags = np.array([f for _, f in draws])
    values = np.stack([d for d, _ in draws])
    assert 0.2 < flags.mean() < 0.6
    assert np.all(values[~flags] == 0.0) and np.all(np.abs(values[flags]).max(0) <= [0.4, 0.2])
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, flags.astype(int), 0])))[::2]
    assert runs.min() >= 5  # bursts may chain back to back, never shorter than the minimum
    assert BurstNoise(NoiseConfig(probability=0.0), 0)()[1] is False


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds")
    card = collect(root, tiny_config(), workers=1, show_progress=False)
    return root, card


@pytest.mark.slow
def test_noisy_steps_carry_the_clean_expert_action(tiny_dataset):
    """Replaying the executed actions in a fresh env gives back the states of the recording: the
    expert asked there gives exactly the recorded label, and in the bursts the executed action
    differs from it by the injected noise."""
    root, card = tiny_dataset
    ep = read_episode(list_episodes(root)[0])
    assert card["episodes"] == 1 and card["frames"] == ep["meta"]["steps"] == STEPS
    noisy = ep["noisy"]
    assert 0.05 < noisy.mean() < 0.9
    diff = np.abs(ep["applied_action"] - ep["action"]).max(1)
    assert np.all(diff[~noisy] == 0.0) and np.all(diff[noisy] > 0.0)
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, num_envs=1, sensors=tiny_config().sensors,
                   max_episode_steps=STEPS)
    obs, _ = env.reset(seed=0)
    expert = ScriptedExpert(env.unwrapped)
    poses = []
    for t in range(STEPS):
        poses.append(env.unwrapped.vehicle.state[0, :3].double().numpy().copy())
        assert np.array_equal(obs["rgb"][0].numpy(), ep["obs"]["rgb"][t]), t
        action, target_speed = expert.plan()
        assert np.array_equal(action[0].numpy(), ep["action"][t]), t
        assert float(target_speed[0]) == pytest.approx(float(ep["labels"]["target_speed"][t])), t
        obs, *_ = env.step(torch.as_tensor(ep["applied_action"][t:t + 1]))
    env.close()
    assert ep["obs"]["state"].shape == (STEPS, 8)  # command mode: no waypoints in the state
    assert set(ep["labels"]) == {"lateral_error", "heading_error", "speed", "command", "junction_distance",
                                 "lead_distance", "lead_relative_speed", "curvature_ahead", "light_red",
                                 "target_speed", *PATH_LABELS}
    # the path labels derived from the recorded state are the simulator's own path ahead
    truth = path_lateral(np.stack(poses))
    assert np.abs(np.stack([ep["labels"][k] for k in PATH_LABELS], 1) - truth).max() < 0.01
    assert np.allclose(ep["labels"]["speed"], ep["obs"]["state"][:, 0])
    # the pedal steers towards the target speed: pedal = gain x (target - speed) wherever it is not saturated
    pedal, speed, target = ep["action"][:, 1], ep["labels"]["speed"], ep["labels"]["target_speed"]
    free = (pedal > 0.0) & (pedal < 1.0)
    assert free.sum() > 10
    assert np.allclose(pedal[free], ExpertConfig().speed_gain * (target[free] - speed[free]), atol=1e-4)


@pytest.mark.slow
def test_torch_dataset_reads_frames_with_the_sac_augmentation(tiny_dataset):
    from policies.pretrain.driving import DrivingDataset

    root, _ = tiny_dataset
    ds = DrivingDataset(list_episodes(root), random_shift_pad=2)
    assert len(ds) == STEPS
    obs, action, labels = ds[5]
    assert obs["rgb"].shape == (16, 16, 3) and obs["rgb"].dtype == torch.uint8 and action.shape == (2,)
    loader = torch.utils.data.DataLoader(ds, batch_size=8, shuffle=True, collate_fn=ds.collate)
    obs, action, labels = next(iter(loader))
    assert obs["rgb"].shape == (8, 3, 16, 16) and obs["rgb"].dtype == torch.float32  # as SAC's update sees it
    assert obs["depth"].shape == (8, 1, 16, 16) and action.shape == (8, 2) and labels["command"].dtype == torch.int64
    batch_obs, _, _ = ds.batch(torch.arange(8))
    assert batch_obs["rgb"].shape == (8, 3, 16, 16)


@pytest.mark.slow
def test_a_dataset_folder_refuses_another_config(tiny_dataset):
    from drivesim.dataset.collect import prepare_root

    root, _ = tiny_dataset
    with pytest.raises(ValueError, match="dataset.yaml: holds another dataset config"):
        prepare_root(root, tiny_config(seeds=[0, 1]))


@pytest.mark.parametrize("over,key", [({"tasks": ["DriveSim-Fly-v0"]}, "tasks[0]"), ({"starts": [5]}, "starts[0]"),
                                      ({"noise": {"probability": 2}}, "noise.probability"),
                                      ({"sensors": {"state": {"route": "waypoints"}}}, "sensors.state.route"),
                                      ({"env_kwargs": {"town": "Town02"}}, "env_kwargs.town"),
                                      ({"seeds": [0], "colour": 1}, "colour: unknown key")])
def test_bad_dataset_config_names_the_key(over, key):
    with pytest.raises(ValueError, match=key.replace("[", r"\[").replace("]", r"\]")):
        dataset_config(over)


@pytest.mark.slow
def test_collection_resumes_after_sigkill_without_duplicates_or_losses(tmp_path):
    out = tmp_path / "ds"
    args = [sys.executable, "-m", "drivesim.cli.dataset", "seeds=[0,1,2]", "starts=[1]", f"max_episode_steps={STEPS}",
            f"sensors={yaml.safe_dump(TINY, default_flow_style=True).strip()}", "--out", str(out), "--workers", "1",
            "--no-progress"]
    env = {**os.environ, "OMP_WAIT_POLICY": "PASSIVE"}
    proc = subprocess.Popen(args, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 300
    while not list_episodes(out) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    first = {p.name for p in list_episodes(out)}
    assert 1 <= len(first) < 3, first  # killed after the first episode, before the last
    done = subprocess.run(args, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    episodes = list_episodes(out)
    assert sorted(read_meta(p)["seed"] for p in episodes) == [0, 1, 2]
    assert first <= {p.name for p in episodes} and not list((out / "episodes").glob("*.tmp"))
    assert "| episodes | 3 |" in (out / "card.md").read_text()


def weaving_driver(path: str):
    """A stand-in for a learned policy (``driver_loader``): full pedal and a constant left steer."""
    return lambda obs, env: torch.tensor([[0.6, 0.5]])


@pytest.mark.slow
def test_dagger_collection_labels_the_drivers_states_with_the_expert(tmp_path):
    """With ``driver.policy`` the driver's action is executed on about 1 - expert_probability of the
    steps, the expert's elsewhere; the label is the expert's clean action at the states the mixture
    reached (checked by replaying the executed actions in a fresh env)."""
    cfg = tiny_config(noise={"probability": 0.0}, driver={"policy": "weaver", "expert_probability": 0.4})
    with pytest.raises(ValueError, match="driver.policy: set, but no driver_loader"):
        collect(tmp_path, cfg, workers=1, show_progress=False)
    collect(tmp_path, cfg, workers=1, show_progress=False, driver_loader=weaving_driver)
    ep = read_episode(list_episodes(tmp_path)[0])
    by_expert = ep["expert_driven"]
    assert ep["meta"]["driver"] == "weaver" and 0.2 < by_expert.mean() < 0.6
    assert np.allclose(ep["applied_action"][~by_expert], [0.6, 0.5])
    assert np.array_equal(ep["applied_action"][by_expert], ep["action"][by_expert])
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, num_envs=1, sensors=cfg.sensors,
                   max_episode_steps=STEPS)
    env.reset(seed=0)
    expert = ScriptedExpert(env.unwrapped)
    for t in range(len(by_expert)):
        action, target_speed = expert.plan()
        assert np.array_equal(action[0].numpy(), ep["action"][t]), t
        assert float(target_speed[0]) == pytest.approx(float(ep["labels"]["target_speed"][t])), t
        env.step(torch.as_tensor(ep["applied_action"][t:t + 1]))
    env.close()
    assert np.abs(ep["action"][~by_expert, 0] - 0.6).mean() > 0.1  # the expert steers against the weave


@pytest.mark.slow
def test_takeover_mixing_lets_the_driver_stray_to_the_threshold_and_the_expert_bring_it_back(tmp_path):
    """``mixing: takeover`` with beta 0: the weaving driver executes every step it is not taken
    over, and only at states within the thresholds; the expert drives ``hold_steps`` after each
    takeover; the shard and the card count them."""
    takeover = {"lateral_m": 0.4, "heading_rad": 0.2, "hold_steps": 8}
    cfg = tiny_config(noise={"probability": 0.0}, max_episode_steps=120,
                      driver={"policy": "weaver", "expert_probability": 0.0, "mixing": "takeover", "takeover": takeover})
    card = collect(tmp_path, cfg, workers=1, show_progress=False, driver_loader=weaving_driver)
    ep = read_episode(list_episodes(tmp_path)[0])
    by_expert, meta = ep["expert_driven"], ep["meta"]
    assert meta["mixing"] == "takeover" and meta["takeovers"] >= 2, meta
    assert meta["takeovers"] == sum(meta[f"takeovers_{k}"] for k in ("lateral", "heading", "overspeed", "stall"))
    assert 0.05 < by_expert.mean() < 0.95
    driver = ~by_expert
    assert np.allclose(ep["applied_action"][driver], [0.6, 0.5])
    assert np.all(np.abs(ep["labels"]["lateral_error"][driver]) <= 0.4)
    assert np.all(np.abs(ep["labels"]["heading_error"][driver]) <= 0.2)
    starts = np.flatnonzero(by_expert & ~np.r_[False, by_expert[:-1]])
    for s in starts:  # every run of expert steps is whole holds (a car still off is taken over again)
        run = np.argmax(~by_expert[s:]) if not by_expert[s:].all() else len(by_expert) - s
        assert run % 8 == 0 or s + run == len(by_expert), (s, run)
    assert card["takeovers"]["total"] == meta["takeovers"]
    assert "| expert takeovers |" in (tmp_path / "card.md").read_text()


def test_dagger_driver_config_is_checked():
    with pytest.raises(ValueError, match="driver.expert_probability"):
        dataset_config({"driver": {"policy": "x.pt", "expert_probability": 1.5}})


def test_a_waypoints_dataset_needs_the_privileged_opt_in():
    cfg = dataset_config({"sensors": {"state": {"route": "waypoints"}}, "privileged": True})
    assert cfg.privileged and cfg.sensors["state"]["route"] == "waypoints"
