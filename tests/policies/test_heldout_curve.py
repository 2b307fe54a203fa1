"""drivesim-eval curve: which checkpoints make the points, the refusals before any driving, the
tables across runs (unfinished runs never counted), and one tiny run driven end to end."""
from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import torch
import yaml

from drivesim.cli import eval as eval_cli
from drivesim.evaluation import curve_report
from policies.heldout_curve import Checkpoint, pick
from policies.rl import checkpoint as ckpt


def _ckpts(*steps: int) -> list[Checkpoint]:
    return [Checkpoint(Path(f"model_{s:08d}.pt"), s, s) for s in steps]


def test_pick_takes_the_first_checkpoint_past_each_mark_and_the_newest():
    got = [c.env_steps for c in pick(_ckpts(3000, 6000, 9000, 12000, 15000, 17000), 5000)]
    assert got == [6000, 12000, 15000, 17000]  # 5k -> 6k, 10k -> 12k, 15k -> 15k, then the newest
    assert [c.env_steps for c in pick(_ckpts(1000, 2000), None)] == [1000, 2000]
    assert [c.env_steps for c in pick(_ckpts(1000, 2000), 50_000)] == [2000]  # the newest, always


def _fake_run(root: Path, name: str, trained_towns: list[str], steps: list[int], iterations: int) -> Path:
    run = root / name
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yaml").write_text(yaml.safe_dump({
        "experiment": {"iterations": iterations}, "env": {"id": "DriveSim-LaneKeep-v0"},
        "eval": {"towns": ["random:2000000"], "starts": [1], "max_episode_steps": 20}}))
    for s in steps:
        torch.save({"format": ckpt.FORMAT, "algorithm": {}, "iteration": s, "total_env_steps": s, "config": {},
                    "obs_spec": {}, "num_actions": 2, "rng": {},
                    "env_cfg": {"env_id": "DriveSim-LaneKeep-v0", "town": trained_towns}},
                   run / "checkpoints" / f"model_{s:08d}.pt")
    return run


@pytest.mark.parametrize("argv, message", [
    (["--every", "0"], "--every must be >= 1"),
    (["--target", "1.5"], "--target must be in (0, 1]"),
    (["--baselines", "bogus"], "--baselines: invalid choice: 'bogus'"),
])
def test_bad_options_are_refused_in_one_line(tmp_path, capsys, argv, message):
    run = _fake_run(tmp_path, "r", ["random:0"], [10], 10)
    with pytest.raises(SystemExit) as stop:
        eval_cli.main(["curve", str(run), "--out", str(tmp_path / "o"), *argv])
    assert stop.value.code == 2 and message in capsys.readouterr().err


def test_a_town_the_run_trained_on_is_refused_before_driving(tmp_path, capsys):
    run = _fake_run(tmp_path, "r", ["random:0", "random:2000000"], [10, 20], 20)
    assert eval_cli.main(["curve", str(run), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "run r trained or was selected on random:2000000" in err and err.count("\n") == 1
    assert not (tmp_path / "o" / "curve.json").exists()


def test_a_directory_without_a_run_is_named(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert eval_cli.main(["curve", str(tmp_path / "empty"), "--out", str(tmp_path / "o")]) == 2
    assert "empty: no config.yaml" in capsys.readouterr().err


def test_two_runs_with_one_name_need_labels(tmp_path, capsys):
    a = _fake_run(tmp_path / "a", "run", ["random:0"], [10], 10)
    b = _fake_run(tmp_path / "b", "run", ["random:0"], [10], 10)
    with pytest.raises(SystemExit):
        eval_cli.main(["curve", str(a), str(b), "--out", str(tmp_path / "o")])
    assert "two runs share a label" in capsys.readouterr().err


def test_a_run_labelled_like_the_baselines_folder_is_refused(tmp_path, capsys):
    run = _fake_run(tmp_path, "r", ["random:0"], [10], 10)
    with pytest.raises(SystemExit) as stop:
        eval_cli.main(["curve", f"baselines={run}", "--out", str(tmp_path / "o")])
    assert stop.value.code == 2 and "may not be labelled 'baselines'" in capsys.readouterr().err


def _point(folder: Path, steps: int, completions: list[float]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"policy": "p", "town": "t", "start": range(1, len(completions) + 1), "episodes": 1,
                  "route_completion": completions, "driving_score": completions, "collision_free": 1.0,
                  "success": [float(c == 1) for c in completions]}).to_csv(folder / f"step_{steps:09d}.csv")


def test_the_summary_counts_finished_runs_only_at_their_shared_steps(tmp_path):
    _point(tmp_path / "s0", 10, [0.2, 0.4]), _point(tmp_path / "s0", 20, [0.9, 0.9])
    _point(tmp_path / "s1", 10, [0.5, 0.5]), _point(tmp_path / "s1", 20, [0.7, 0.7])
    _point(tmp_path / "s2", 10, [1.0, 1.0])  # unfinished: best at 10, must not lift the mean
    frame = curve_report.curve_frame(tmp_path, {"s0": True, "s1": True, "s2": False})
    summary = curve_report.across_runs(frame, "route_completion", 0.8)
    assert summary["env_steps"].tolist() == [10, 20] and summary["runs"].tolist() == [2, 2]
    assert summary["mean"].tolist() == pytest.approx([0.4, 0.8])
    assert summary["reach"].tolist() == [0, 1]
    assert curve_report.first_reach(frame[frame["finished"]], "route_completion", 0.8) == {"s0": 20, "s1": None}
    md = curve_report.markdown(frame, "grid", 0.8, {"s2": "at 10 of 40 iterations"})
    assert "Unfinished, not a result" in md and "s2 (at 10 of 40 iterations)" in md
    assert "| 20 | 2 | 80.0% | 70.0% | 90.0% | 1 of 2 |" in md


def test_the_baselines_sit_beside_the_points_and_an_expert_below_target_is_called_out(tmp_path):
    """The expert's row on the curve's own grid is the ceiling: when a step cap keeps it below the
    target, the report says so (no run could reach the target there)."""
    _point(tmp_path / "s0", 10, [0.2, 0.4])
    (tmp_path / "baselines").mkdir()
    for name, completions in (("expert", [0.7, 0.78]), ("random", [0.0, 0.1])):
        _point(tmp_path / "tmp", 0, completions)
        (tmp_path / "tmp" / "step_000000000.csv").rename(tmp_path / "baselines" / f"{name}.csv")
    csv, md, png = curve_report.write_curve(tmp_path, {"s0": False}, "grid", 0.8, {"s0": "at 10 of 40 iterations"})
    text = md.read_text()
    assert "## Baselines on the same grid" in text and "| expert | 2 | 74.0% | 0.740 |" in text
    assert "| random | 2 | 5.0% |" in text
    assert "The expert completes 74.0% here, below the 80% target" in text
    assert png is not None and png.stat().st_size > 1000
    assert "below the" not in curve_report.markdown(curve_report.curve_frame(tmp_path, {"s0": False}), "grid", 0.7,
                                                   {}, curve_report.baseline_rows(tmp_path))


@pytest.mark.slow
def test_a_tiny_run_driven_point_by_point_and_resumed(tmp_path, capsys):
    from drivesim.cli import train
    from tests.rl.helpers import tiny_lanekeep_config

    cfg = tiny_lanekeep_config(12, {"random_steps": 4, "learning_starts": 4, "log_interval": 4, "save_interval": 4,
                                    "keep_checkpoints": 0, "algorithm": {"batch_size": 4}},
                               {"towns": ["Town02"], "starts": [1], "max_episode_steps": 8, "baselines": []})
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(cfg))
    run, out = tmp_path / "run", tmp_path / "curve"
    assert train.main([str(tmp_path / "tiny.yaml"), "--run-dir", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    # --every 8: the checkpoints at 8 and the newest (12) are the points; 4 is not
    assert eval_cli.main(["curve", f"s0={run}", "--every", "8", "--baselines", "random", "--out", str(out),
                          "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "2 point(s) to drive on 1 town(s) x 1 start(s) x 1 episode(s)" in printed
    random_row = out / "baselines" / "random.csv"
    assert random_row.is_file() and "| random | 1 |" in (out / "curve.md").read_text()
    driven_at = random_row.stat().st_mtime_ns
    assert sorted(p.name for p in (out / "s0").glob("step_*.csv")) == ["step_000000008.csv", "step_000000012.csv"]
    frame = pd.read_csv(out / "curve.csv")
    assert frame["env_steps"].tolist() == [8, 12] and frame["finished"].all() and (frame["episodes"] == 1).all()
    assert frame["route_completion"].between(0, 1).all()
    assert (out / "s0" / "curve.csv").is_file() and (out / "curve.png").stat().st_size > 1000
    # again: nothing left to drive (the baseline neither), the same tables
    assert eval_cli.main(["curve", f"s0={run}", "--every", "8", "--baselines", "random", "--out", str(out),
                          "--no-progress"]) == 0
    assert "0 point(s) to drive" in capsys.readouterr().out and random_row.stat().st_mtime_ns == driven_at
    assert pd.read_csv(out / "curve.csv").equals(frame)
    # another grid in the same --out is refused, naming it
    assert eval_cli.main(["curve", f"s0={run}", "--towns", "Town03", "--out", str(out)]) == 2
    assert "holds points of another grid" in capsys.readouterr().err
