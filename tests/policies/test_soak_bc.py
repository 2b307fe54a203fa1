"""Long commands under faults: BC and dataset collection SIGKILLed at random moments and resumed
(BC: five kills, its end bit-identical to an uninterrupted run; collection: every shard whole and
equal to an uninterrupted collection's, the card right), and a shard write that runs out of space
leaves no shard under its final name."""
import errno

import numpy as np
import pytest

from drivesim.dataset import list_episodes, write_episode
from drivesim.cli.soak_bc import kill_and_resume_bc, kill_and_resume_dataset


@pytest.mark.slow
def test_bc_killed_five_times_ends_bit_identical(tmp_path):
    r = kill_and_resume_bc(tmp_path, kills=5, seed=0)
    assert r["final_exit_code"] == 0 and r["bit_identical"], r
    assert r["killed_mid_run"] == 5 and r["monotonic"] and r["temp_files_left"] == [], r
    assert len(set(r["resume_points_at_restart"])) == 5  # each kill came after one more resume point


@pytest.mark.slow
def test_a_collection_killed_at_random_moments_loses_no_episode(tmp_path):
    r = kill_and_resume_dataset(tmp_path, kills=2, seed=1)
    assert r["final_exit_code"] == 0 and r["killed_mid_run"] == 2, r
    assert r["episodes"] == r["shards_readable"] == r["card_episodes"] == r["episodes_expected"], r
    assert r["same_as_uninterrupted"] and r["temp_files_left"] == [], r


def test_a_shard_write_that_runs_out_of_space_leaves_no_shard(tmp_path, monkeypatch):
    import h5py

    (tmp_path / "episodes").mkdir()
    target = tmp_path / "episodes" / "ep.h5"
    real = h5py.Group.create_dataset

    def full(self, *a, **k):
        if "labels" in self.name:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(h5py.Group, "create_dataset", full)
    with pytest.raises(OSError, match="No space left"):
        write_episode(target, {"rgb": np.zeros((2, 4, 4, 3), np.uint8)}, {"action": np.zeros((2, 2), np.float32)},
                      {"speed": np.zeros(2, np.float32)}, {"steps": 2})
    assert list(tmp_path.rglob("*")) == [tmp_path / "episodes"] and list_episodes(tmp_path) == []
