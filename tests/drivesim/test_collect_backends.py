"""Collection backends: local processes and Ray tasks write the same shards."""
import pytest

from drivesim.dataset import collect, dataset_config
from drivesim.dataset.backends import run_cells
from drivesim.dataset.shards import list_episodes, read_episode

TINY = {"towns": ["Town02"], "starts": [1, 2], "seeds": [0], "max_episode_steps": 40,
        "sensors": {"rgb": {"enabled": False}, "depth": {"enabled": False}, "lidar": {"enabled": False}}}


def test_an_unknown_backend_is_refused():
    with pytest.raises(ValueError, match="backend: must be one of local, ray, got 'slurm'"):
        run_cells(print, [], backend="slurm")


@pytest.mark.slow
def test_ray_tasks_collect_the_episodes_local_processes_do(tmp_path):
    ray = pytest.importorskip("ray", reason="the [ray] extra (tools/setup.sh installs it)")
    cfg = dataset_config(TINY)
    local = collect(tmp_path / "local", cfg, workers=1, show_progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)  # one Ray for both collections
    try:
        _compare_on_ray(tmp_path, cfg, local)
    finally:
        ray.shutdown()
    assert not ray.is_initialized()


def _compare_on_ray(tmp_path, cfg, local):
    on_ray = collect(tmp_path / "ray", cfg, show_progress=False, backend="ray")
    assert local["episodes"] == on_ray["episodes"] == 2 and local["frames"] == on_ray["frames"]
    for a, b in zip(list_episodes(tmp_path / "local"), list_episodes(tmp_path / "ray")):
        ea, eb = read_episode(a), read_episode(b)
        assert a.name == b.name and (ea["action"] == eb["action"]).all()
        assert all((ea["obs"][g] == eb["obs"][g]).all() for g in ea["obs"])
    again = collect(tmp_path / "ray", cfg, show_progress=False, backend="ray")  # nothing left: no episode redone
    assert again["last_run"]["episodes"] == 0
