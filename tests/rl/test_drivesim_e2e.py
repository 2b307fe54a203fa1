"""End to end on DriveSim-LaneKeep-v0 with tiny sensors and a tiny fusion model: drivesim-train
for a few iterations (ending with its evaluation table), then drivesim-eval on the checkpoint."""
from __future__ import annotations

import csv

import pytest
import yaml

from policies.rl import checkpoint as ckpt
from policies.rl.run_log import read_csv
from tests.rl.helpers import TINY_SENSORS, tiny_lanekeep_config
from drivesim.cli import eval as eval_cli
from drivesim.cli import train


@pytest.mark.slow
def test_tiny_lanekeep_train_then_eval(tmp_path, capsys):
    cfg = tiny_lanekeep_config(24, {"random_steps": 8, "learning_starts": 8, "log_interval": 4, "save_interval": 12,
                                    "algorithm": {"batch_size": 4, "random_shift_pad": 2}},
                               {"towns": ["Town01"], "starts": [1], "max_episode_steps": 15, "baselines": ["random"]})
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(cfg))
    run = tmp_path / "run"
    assert train.main([str(path), "--run-dir", str(run), "--no-progress"]) == 0
    out = capsys.readouterr().out
    rows = read_csv(run / "metrics.csv")
    assert [int(r["iteration"]) for r in rows] == [4, 8, 12, 16, 20, 24]
    last = rows[-1]
    assert int(last["updates"]) == 17 and float(last["critic_loss"]) >= 0  # iterations 8..24
    assert int(last["episodes"]) == 2 and last["route_completion"] != ""  # 10-step episodes, metrics logged
    assert float(last["env_steps_per_s"]) > 0 and float(last["updates_per_s"]) > 0
    # the summary ends with the evaluation table (trained vs random) and says where things are
    assert "| trained | Town01 |" in out and "| random | Town01 |" in out
    assert out.rstrip().splitlines()[-1].startswith("learning curve:")
    assert (run / "eval.md").exists() and (run / "learning_curve.png").stat().st_size > 1000
    newest = ckpt.list_checkpoints(run / "checkpoints")[-1]
    assert ckpt.load(newest)["env_cfg"]["sensors"] == TINY_SENSORS

    # drivesim-eval: the checkpoint and the expert in one table, with a video per cell, in --out
    out = tmp_path / "ev"
    assert eval_cli.main(["--policy", f"fusion={run}", "expert", "--towns", "Town01", "--starts", "1",
                          "--max-episode-steps", "15", "--out", str(out), "--video", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert f"policy fusion: {newest} (iteration {ckpt.load(newest)['iteration']}," in printed  # which file runs
    assert sorted(p.name for p in out.iterdir()) == ["eval.csv", "eval.md", "videos"]
    with open(out / "eval.csv") as f:
        cells = {r["policy"]: r for r in csv.DictReader(f)}
    assert set(cells) == {"fusion", "expert"}
    for r in cells.values():
        assert r["town"] == "Town01" and r["start"] == "1" and 0 <= float(r["route_completion"]) <= 1
    # the expert drives its route: at 15 steps it has made progress and not crashed
    assert float(cells["expert"]["route_completion"]) > 0 and float(cells["expert"]["collision_free"]) == 1.0
    md = (out / "eval.md").read_text()
    assert "Maximum episode reward" in md and "| policy | town | Start 1 |" in md
    videos = sorted(p.name for p in (out / "videos").glob("*.mp4"))
    assert videos == ["expert_Town01_start1.mp4", "fusion_Town01_start1.mp4"]


@pytest.mark.slow
def test_eval_expert_and_random_one_cell(tmp_path, capsys):
    assert eval_cli.main(["--policy", "expert", "random", "--towns", "Town01", "--starts", "2",
                          "--max-episode-steps", "200", "--out", str(tmp_path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    with open(tmp_path / "eval.csv") as f:
        cells = {r["policy"]: r for r in csv.DictReader(f)}
    expert, rand = cells["expert"], cells["random"]
    # the scripted expert beats uniform random actions on reward and progress
    assert float(expert["max_return"]) > float(rand["max_return"])
    assert float(expert["route_completion"]) > float(rand["route_completion"])
    assert "| expert | Town01 |" in out and "| random | Town01 |" in out and "Route completion" in out
    # infractions per cell: the expert keeps its lane and hits nothing
    assert float(expert["lane_invasions"]) == 0.0 and float(expert["collisions_vehicle"]) == 0.0
    assert "Lane invasions per episode" in out
