"""Streamed BC data: the same frames as in memory, a block-shuffled epoch, bounded memory."""
import pytest
import torch

from policies.pretrain.driving import DrivingDataset, select_episodes
from policies.pretrain.streaming import StreamingDrivingDataset
from drivesim.cli.bench_bc_memory import LAYOUT, peak_rss, synthetic_dataset


@pytest.fixture(scope="module")
def shards(tmp_path_factory):
    root = tmp_path_factory.mktemp("stream_data")
    synthetic_dataset(root, episodes=6, steps=40)
    return root


def test_a_streamed_batch_holds_the_frames_an_in_memory_one_does(shards):
    paths = select_episodes(shards)
    layout = [n for n in LAYOUT if n != "acceleration"]
    memory = DrivingDataset(paths, state_layout=layout)
    streamed = StreamingDrivingDataset(paths, state_layout=layout, window=2)
    assert len(streamed) == len(memory) == 240 and streamed.obs_spec() == memory.obs_spec()
    assert torch.equal(streamed.action, memory.action)
    index = torch.tensor([5, 239, 0, 120, 121, 41, 200, 5])
    (obs_m, act_m, lab_m), (obs_s, act_s, lab_s) = memory.batch(index), streamed.batch(index)
    assert obs_s.keys() == obs_m.keys() and all(torch.equal(obs_s[g], obs_m[g]) for g in obs_m)
    assert obs_s["state"].shape[1] == 7 and torch.equal(act_s, act_m)
    assert all(torch.equal(lab_s[k], lab_m[k]) for k in lab_m)


def test_an_epoch_is_a_block_shuffle_and_holds_few_episodes_decoded(shards):
    paths = select_episodes(shards)
    ds = StreamingDrivingDataset(paths, window=2)
    order = ds.epoch_order(torch.Generator().manual_seed(0))
    assert sorted(order.tolist()) == list(range(240))  # every frame once
    episodes = ds.episode_index[order]
    blocks = [set(episodes[i:i + 80].tolist()) for i in range(0, 240, 80)]
    assert all(len(b) == 2 for b in blocks) and set().union(*blocks) == set(range(6))  # 2 episodes per window
    for start in range(0, 240, 16):
        ds.batch(order[start:start + 16])
        assert len(ds._cache) <= 4
    assert ds.decoded <= 1 + 6 + 2  # each episode decoded about once an epoch
    weighted = ds.epoch_order(torch.Generator().manual_seed(0), torch.ones(240))
    assert len(weighted) == 240 and set(ds.episode_index[weighted[:80]].tolist()) <= set(episodes[:80].tolist())


def test_bc_trains_on_streamed_data(shards, tmp_path):
    from drivesim.cli.pretrain_driving import main

    assert main(["--data", str(shards), "--out", str(tmp_path), "max_updates=3", "val_fraction=0.2",
                 "stream_window=2", "policy.fusion=cpu", "policy.latent_dim=16", "--threads", "1"]) == 0
    assert (tmp_path / "bc.pt").is_file()


@pytest.mark.slow
def test_training_memory_stays_bounded_as_the_dataset_doubles(tmp_path):
    """Peak RSS of BC on 8 and 16 episodes: in memory it grows with the decoded frames; streamed
    it does not (the test would fail if streaming decoded everything)."""
    small, large = tmp_path / "small", tmp_path / "large"
    growth = synthetic_dataset(large, 16, 200) - synthetic_dataset(small, 8, 200)
    runs = {(name, w): peak_rss(data, tmp_path / f"bc_{name}_{w}", w, 10)
            for name, data in (("small", small), ("large", large)) for w in (0, 2)}
    assert all(r["code"] == 0 for r in runs.values())
    rss = {key: r["peak_rss_mib"] for key, r in runs.items()}
    growth_mib = growth / 2**20
    assert rss["large", 0] - rss["small", 0] > 0.6 * growth_mib
    assert rss["large", 2] - rss["small", 2] < 0.25 * growth_mib
