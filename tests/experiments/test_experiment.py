"""drivesim-experiment: a grid's config is checked, its runs go end to end on the local backend
(killed half way and run again, finishing the rest without redoing finished runs) and on the Ray
backend, a crashing step is retried once and reported, and the statistics match a hand
computation."""
import re
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from drivesim.experiments.config import grid_config, load_grid
from drivesim.experiments.report import collect, write_report
from drivesim.experiments.runner import LocalBackend, plan, run_grid, run_state, step_commands

REPO = Path(__file__).resolve().parents[2]
EVAL = {"env_id": "DriveSim-LaneKeep-v0", "towns": ["Town02"], "starts": [1], "traffic_seed": 100, "episodes": 1,
        "max_episode_steps": 8, "train_cells": [["Town02", 1]]}


def _grid(tmp_path: Path, variants: dict, seeds=(1, 2), **extra) -> dict:
    return {"name": "tiny", "out": str(tmp_path / "grid"), "seeds": list(seeds), "evaluation": EVAL,
            "variants": variants, **extra}


@pytest.mark.parametrize("variants, key", [
    ({"a": {"policy": "expert", "steps": [["rm", "-rf", "/"]]}}, "variants.a.steps[0]"),
    ({"a": {"policy": "{run_dir}/{secret}"}}, "variants.a.policy"),
    ({"a": {"policy": "expert", "stepz": []}}, "variants.a.stepz"),
    ({"a b": {"policy": "expert"}}, "variants.a b")])
def test_bad_grids_are_refused_naming_the_key(variants, key, tmp_path):
    with pytest.raises(ValueError, match="^" + re.escape(key)):
        grid_config(_grid(tmp_path, variants))
    with pytest.raises(ValueError, match="^seeds"):
        grid_config(_grid(tmp_path, {"a": {"policy": "expert"}}, seeds=(1, 1)))


def test_steps_fill_their_placeholders_and_end_with_the_evaluation(tmp_path):
    grid = grid_config(_grid(tmp_path, {"bc": {"policy": "{run_dir}/bc/bc.pt", "steps": [
        ["drivesim-pretrain", "--out", "{run_dir}/bc", "seed={seed}"]]}}))
    run = plan(grid)[1]
    commands = step_commands(grid, run)
    assert commands[0] == ["drivesim.cli.pretrain", "--out", f"{run.run_dir}/bc", "seed=2"]
    assert commands[1][0] == "drivesim.cli.eval" and f"bc={run.run_dir}/bc/bc.pt" in commands[1]


def test_a_reading_of_models_not_there_yet_is_refused_before_any_work(tmp_path, capsys):
    """A variant with no steps names another grid's models: a missing one is said in one line, exit 2,
    before the grid pins or prepares anything; once the files are there the check passes."""
    from drivesim.cli.experiment import _absent_model, main

    model = tmp_path / "other" / "seed{seed}" / "bc.pt"
    grid = _grid(tmp_path, {"reading": {"policy": f"{model}#blind=rgb"}, "expert": {"policy": "expert"}})
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid))
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"variants.reading.policy: {tmp_path}/other/seed1/bc.pt does not exist" in err
    assert not (tmp_path / "grid").exists()
    for seed in (1, 2):
        (tmp_path / "other" / f"seed{seed}").mkdir(parents=True)
        (tmp_path / "other" / f"seed{seed}" / "bc.pt").touch()
    assert _absent_model(grid_config(grid)) is None


@pytest.mark.slow
def test_a_crashing_step_is_retried_once_and_reported(tmp_path, capsys):
    from drivesim.cli.experiment import main

    broken = {"policy": "{run_dir}/bc/bc.pt", "steps": [["drivesim-pretrain", "--data", str(tmp_path), "no_such_key=1"]]}
    grid = _grid(tmp_path, {"broken": broken, "expert": {"policy": "expert"}}, seeds=(1,))
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid))
    assert main(["run", str(path), "--allow-dirty"]) == 1
    err = capsys.readouterr().err
    assert "broken/seed1 failed" in err
    failed = json.loads((tmp_path / "grid" / "broken" / "seed1" / "failed.json").read_text())
    assert failed["step"] == 0 and failed["exit_code"] != 0
    assert Path(failed["log"]).read_text().count("# attempt") == 2  # the first try and one retry
    assert run_state(load_grid(path), plan(load_grid(path))[1]) == "done"
    assert main(["status", str(path)]) == 0
    assert "1 done, 0 running, 0 left, 1 failed" in capsys.readouterr().out


@pytest.mark.slow
def test_a_killed_grid_finishes_the_rest_without_redoing_finished_runs(tmp_path):
    grid = _grid(tmp_path, {"expert": {"policy": "expert"}, "random": {"policy": "random"}}, seeds=(1,))
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid))
    cmd = [sys.executable, "-m", "drivesim.cli.experiment", "run", str(path), "--allow-dirty"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    first = tmp_path / "grid" / "expert" / "seed1" / "step0.done"
    deadline = time.time() + 240
    while not first.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert first.exists(), "the first run did not finish"
    os.killpg(proc.pid, signal.SIGKILL)  # the grid and the run it was in
    proc.wait()
    stamp = first.stat().st_mtime_ns
    cfg = load_grid(path)
    assert any(run_state(cfg, r) == "left" for r in plan(cfg))
    assert subprocess.run(cmd, cwd=REPO, capture_output=True).returncode == 0
    assert all(run_state(cfg, r) == "done" for r in plan(cfg))
    assert first.stat().st_mtime_ns == stamp  # finished before the kill: not run again
    assert (first.parent / "step0.log").read_text().count("# attempt") == 1
    # the finished grid's report: every run's cell, the training cell marked, the paired comparison
    df = collect(cfg)
    assert len(df) == 2 and set(df["variant"]) == {"expert", "random"}
    text = write_report(cfg, tmp_path / "report", "drivesim-experiment run tiny").read_text()
    assert "| expert | Town02 | 0.0" in text and "(1 seed)*" in text and "| random | expert | 1 |" in text  # 1 seed each
    assert "not tested (1 seed, 1 traffic seed(s) per cell" in text and "(1 seed)" in text
    assert "## Compute" in text
    assert re.search(r"\| expert \| 1 \| [0-9.]+ \| [0-9.]+ – [0-9.]+ \| eval [0-9.]+ \|", text)
    assert "## Where the routes turn" in text
    assert re.search(r"\| Town02 \| 1\* \| [a-z@0-9. ]+ \| 0\.\d\d \| 0\.\d\d \|", text)
    assert "## How the episodes ended" in text and "| expert | training cells | 1 | 1 | timeout 100% |" in text
    again = run_grid(cfg, LocalBackend(2), log=lambda _: None, allow_dirty=True)  # nothing left: nothing redone
    assert set(again.values()) == {"done"} and first.stat().st_mtime_ns == stamp


@pytest.mark.slow
def test_the_ray_backend_runs_a_grid(tmp_path):
    ray = pytest.importorskip("ray", reason="the [ray] extra (tools/setup.sh installs it)")
    from drivesim.experiments.runner import RayBackend

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        grid = grid_config(_grid(tmp_path, {"expert": {"policy": "expert"}, "random": {"policy": "random"}}, seeds=(1,)))
        states = run_grid(grid, RayBackend(), log=lambda _: None, allow_dirty=True)
        assert set(states.values()) == {"done"} and len(collect(grid)) == 2
    finally:
        ray.shutdown()


def test_the_shipped_grids_load_and_their_steps_parse(tmp_path):
    """Every pretraining and training step's items resolve to a valid config (the files the grid
    makes on the way stand in as empty ones)."""
    from drivesim.cli.pretrain_driving import load_config
    from drivesim.cli.train import build_config, resolve_config_path

    made = tmp_path / "bc.pt"
    made.touch()
    for path in sorted((REPO / "drivesim" / "experiments" / "grids").glob("*.yaml")):
        grid = load_grid(path.stem)
        runs = plan(grid)
        assert len({r.run_dir for r in runs}) == len(runs) >= 3 * 2
        for run in runs:
            for command in step_commands(grid, run)[:-1]:
                items = [a for a in command if "=" in a and not a.startswith("-")]
                if command[0] == "drivesim.cli.pretrain":
                    load_config(items)
                elif command[0] == "drivesim.cli.train":
                    items = [f"train.policy.pretrained={made}" if a.startswith("train.policy.pretrained=") else a
                             for a in items if not a.startswith("train.prior_data.paths=")]
                    # the prior data is made on the way: none stands in, and with it no mix of it
                    build_config(resolve_config_path(command[1]), [*items, "train.prior_data.paths=[]",
                                                                    "train.prior_data.critic_updates=0",
                                                                    "train.prior_data.mix=0"])


def test_prepare_steps_run_once_before_the_runs_and_stop_the_grid_when_they_fail(tmp_path):
    bad = ["drivesim-pretrain", "--data", "{grid_dir}/none", "no_such_key=1"]
    with pytest.raises(ValueError, match=re.escape("prepare[0][1]: unknown placeholder {run_dir}")):
        grid_config(_grid(tmp_path, {"a": {"policy": "expert"}}, prepare=[["drivesim-eval", "{run_dir}"]]))
    grid = grid_config(_grid(tmp_path, {"a": {"policy": "expert"}}, prepare=[bad]))
    with pytest.raises(RuntimeError, match="prepare step 0"):
        run_grid(grid, LocalBackend(1), log=lambda _: None, allow_dirty=True)
    log = grid.grid_dir / "prepare" / "step0.log"
    assert log.read_text().count("# attempt") == 2 and not (grid.grid_dir / "a").exists()  # no run started


def test_the_report_gathers_each_runs_offline_errors_over_seeds(tmp_path):
    """Runs whose steps are done (markers and tables written by hand): the offline table holds the
    last epoch's errors per validation set, averaged over the seeds."""
    grid = grid_config(_grid(tmp_path, {"bc": {"policy": "expert", "metrics": "{run_dir}/metrics.csv"}},
                             seeds=(1, 2, 3)))
    for k, run in enumerate(plan(grid)):
        run.run_dir.mkdir(parents=True)
        (run.run_dir / "step0.done").write_text(json.dumps({"command": step_commands(grid, run)[0], "seconds": 1.0}))
        pd.DataFrame([{"epoch": 1, "val_mae_steer": 9.0, "town_mae_steer": 9.0},
                      {"epoch": 2, "val_mae_steer": 0.1 * (k + 1), "town_mae_steer": 0.5}]).to_csv(
            run.run_dir / "metrics.csv", index=False)
        pd.DataFrame([{"policy": "bc", "town": "Town02", "start": 1, "route_completion": 0.5 + 0.1 * k,
                       "safe_band_fraction": 0.7}]).to_csv(run.run_dir / "eval.csv", index=False)
    text = write_report(grid, tmp_path / "report", "test").read_text()
    assert "| bc | val | 3 | 0.200 (3 seeds: 0.100–0.300) |" in text
    assert "| bc | town | 3 | 0.500 (3 seeds: 0.500–0.500) |" in text
    assert "| bc | Town02 | 0.600 (3 seeds: 0.500–0.700)* |" in text and "95 % CI" not in text
    # a Follow evaluation's share of steps in the safe gap gets its own tables
    assert "## Steps in the safe gap (Follow)" in text and "| bc | Town02 | 0.700 (3 seeds: 0.700–0.700)* |" in text


def test_the_report_says_what_ended_the_episodes_of_the_runs_that_recorded_it(tmp_path):
    """Seed 1 was evaluated before endings were recorded (no ``ended_*`` columns): it is left out."""
    from drivesim.evaluation.rollout import ENDINGS

    evaluation = {**EVAL, "towns": ["Town01", "Town02"]}
    grid = grid_config({**_grid(tmp_path, {"bc": {"policy": "expert"}}, seeds=(1, 2, 3)), "evaluation": evaluation})
    for k, run in enumerate(plan(grid)):
        run.run_dir.mkdir(parents=True)
        (run.run_dir / "step0.done").write_text(json.dumps({"command": step_commands(grid, run)[0], "seconds": 1.0}))
        rows = [{"policy": "bc", "town": town, "start": 1, "route_completion": 0.5} for town in ("Town01", "Town02")]
        if k:
            ends = ("success", "off_route") if k == 1 else ("success", "off_road")
            for row, end in zip(rows, ends):  # Town02 Start 1 is the training cell
                row.update({f"ended_{n}": float(n == end) for n in ENDINGS})
        pd.DataFrame(rows).to_csv(run.run_dir / "eval.csv", index=False)
    text = write_report(grid, tmp_path / "report", "test").read_text()
    assert "## Steps in the safe gap" not in text  # LaneKeep's tables have no Follow column
    assert "| bc | training cells | 2 | 2 | off road 50%, off route 50% |" in text
    assert "| bc | other cells | 2 | 2 | success 100% |" in text
    assert "**1 run(s) recorded no endings** (evaluated before endings were recorded; left out above): bc/seed1." in text


@pytest.mark.slow
def test_a_step_whose_command_changed_runs_again(tmp_path):
    grid = grid_config(_grid(tmp_path, {"expert": {"policy": "expert"}}, seeds=(1,)))
    assert set(run_grid(grid, LocalBackend(1), log=lambda _: None, allow_dirty=True).values()) == {"done"}
    run = plan(grid)[0]
    stamp = (run.run_dir / "step0.done").stat().st_mtime_ns
    edited = grid_config(_grid(tmp_path, {"expert": {"policy": "expert"}}, seeds=(1,),
                               evaluation={**EVAL, "max_episode_steps": 9}))
    assert run_state(edited, run) == "left" and run_state(grid, run) == "done"
    lines = []
    assert set(run_grid(edited, LocalBackend(1), log=lines.append, allow_dirty=True, allow_other_code=True).values()) == {"done"}
    assert any("has another command than when it ran" in line for line in lines)
    assert (run.run_dir / "step0.done").stat().st_mtime_ns != stamp
    assert "--max-episode-steps 9" in " ".join(json.loads((run.run_dir / "step0.done").read_text())["command"])


def _finish_by_hand(grid, run, k: int) -> None:
    """A run's steps marked done with its tables and training log written as the steps would."""
    run.run_dir.mkdir(parents=True)
    for i, command in enumerate(step_commands(grid, run)):
        (run.run_dir / f"step{i}.done").write_text(json.dumps({"command": command, "seconds": 10.0 + i}))
    pd.DataFrame([{"policy": run.variant, "town": "Town02", "start": 1, "route_completion": 0.5 + 0.1 * k}]).to_csv(
        run.run_dir / "eval.csv", index=False)
    steps = np.arange(0, 1000, 50)
    pd.DataFrame({"iteration": steps, "env_steps": steps, "route_completion": steps / 1000 * (k + 1) / 3,
                  "critic_loss": 1.0}).to_csv(run.run_dir / "log.csv", index=False)


def test_the_ledger_keeps_finished_runs_for_a_fresh_checkout(tmp_path):
    """Finished runs are recorded in the ledger; with the run directories gone (a fresh clone)
    they still count as done, the grid neither prepares nor reruns anything, and the report with
    its learning curves is rebuilt from the ledger alone. An edited command, its own or a prepare
    step's, voids an entry."""
    import shutil

    from drivesim.experiments.runner import archive

    variants = {"sac": {"policy": "expert", "steps": [["drivesim-pretrain", "seed={seed}"]],
                        "curve": "{run_dir}/log.csv"}}
    failing_prepare = [["drivesim-pretrain", "--data", "{grid_dir}/none", "no_such_key=1"]]
    data = _grid(tmp_path, variants, seeds=(1, 2, 3), results=str(tmp_path / "ledger"), prepare=failing_prepare)
    grid = grid_config(data)
    for k, run in enumerate(plan(grid)):
        _finish_by_hand(grid, run, k)
        assert archive(grid, run)
    entry = tmp_path / "ledger" / "sac" / "seed2"
    assert json.loads((entry / "run.json").read_text())["seconds"] == [10.0, 11.0]
    assert list(pd.read_csv(entry / "curve.csv").columns) == ["iteration", "env_steps", "route_completion"]
    shutil.rmtree(grid.grid_dir)
    assert all(run_state(grid, r) == "done" for r in plan(grid))
    assert set(run_grid(grid, LocalBackend(1), log=lambda _: None, allow_dirty=True).values()) == {"done"}  # prepare would fail
    assert not (grid.grid_dir / "prepare").exists()
    text = write_report(grid, tmp_path / "report", "test").read_text()
    assert "| sac | Town02 | 0.600 (3 seeds: 0.500–0.700)* |" in text and "wall time of the finished steps 0.02 h" in text
    assert "![learning curves](report_curves.png)" in text and (tmp_path / "report_curves.png").is_file()
    curve = pd.read_csv(tmp_path / "report_curves.csv")
    last = curve[curve["env_steps"] == curve["env_steps"].max()].iloc[0]
    assert last["seeds"] == 3 and last["low"] <= last["mean"] <= last["high"]
    edited = grid_config({**data, "variants": {"sac": {**variants["sac"], "steps": [["drivesim-pretrain", "seed=9"]]}}})
    assert all(run_state(edited, r) == "left" for r in plan(edited))
    other_data = grid_config({**data, "prepare": [["drivesim-pretrain", "--data", "{grid_dir}/more"]]})
    assert all(run_state(other_data, r) == "left" for r in plan(other_data))  # trained on other data


def test_the_headline_reads_the_main_metric_where_trained_and_unseen_in_the_words_the_seeds_allow(tmp_path):
    """Three seeds of two variants on a trained and an unseen town: means with the seeds' range,
    "k of n seeds", no interval and no verdict of significance; Follow's success leads when present."""
    evaluation = {**EVAL, "towns": ["Town01", "Town02"], "train_cells": [["Town01", 1]], "episodes": 3}
    grid = grid_config({**_grid(tmp_path, {"rgb": {"policy": "expert"}, "fusion": {"policy": "expert"}},
                                seeds=(1, 2, 3)), "evaluation": evaluation})
    for k, run in enumerate(plan(grid)):
        run.run_dir.mkdir(parents=True)
        (run.run_dir / "step0.done").write_text(json.dumps({"command": step_commands(grid, run)[0], "seconds": 1.0}))
        gain = 0.1 if run.variant == "fusion" else 0.0
        pd.DataFrame([{"policy": run.variant, "town": t, "start": 1, "episodes": 3, "steps": 300,
                       "route_completion": 0.2 + 0.1 * run.seed + gain, "followed_safely": 0.5 + gain,
                       "collision_free": 1.0}
                      for t in ("Town01", "Town02")]).to_csv(run.run_dir / "eval.csv", index=False)
    text = write_report(grid, tmp_path / "report", "test").read_text()
    head = text[text.index("## Headline"):text.index("## Provenance")]
    assert "`followed_safely`" in head and "| rgb | 0.500 (3 seeds: 0.500–0.500) | 0.500 (3 seeds" in head
    assert "- fusion − rgb, unseen towns: +0.100, 3 of 3 seeds higher; no interval; not tested (3 seeds" in head
    assert "collision-free" not in text.lower()  # Follow's success replaces it
    assert "95 % CI" not in text and "significant" not in head.replace("not tested", "")


@pytest.mark.slow
def test_sigterm_stops_a_grid_gracefully_and_the_next_run_goes_on(tmp_path):
    """SIGTERM to the grid passes on to the running BC step, which saves its resume point and
    exits; the grid exits 128 + 15 without marking the step done or the run failed, and run
    again it resumes the step and finishes."""
    from drivesim.cli.soak_bc import TINY_BC, synthetic_dataset

    data = synthetic_dataset(tmp_path / "data", episodes=3, steps=40)
    (tmp_path / "bc.yaml").write_text(yaml.safe_dump({**TINY_BC, "epochs": 60, "save_interval": 5}))
    step = ["drivesim-pretrain", "--dataset", "drivesim", "--data", str(data), str(tmp_path / "bc.yaml"),
            "--out", "{run_dir}/bc", "--resume-or-start"]
    grid = _grid(tmp_path, {"bc": {"policy": "random", "steps": [step]}}, seeds=(1,))
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid))
    cmd = [sys.executable, "-m", "drivesim.cli.experiment", "run", str(path), "--allow-dirty"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    run_dir = tmp_path / "grid" / "bc" / "seed1"
    deadline = time.time() + 240
    while not (run_dir / "bc" / "resume.pt").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert (run_dir / "bc" / "resume.pt").exists(), "the BC step saved no resume point"
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, out
    assert "stopped by SIGTERM" in out and not (run_dir / "failed.json").exists() and not (run_dir / "step0.done").exists()
    log = (run_dir / "step0.log").read_text()
    assert "stopped by SIGTERM at update" in log and log.count("# attempt") == 1  # saved, not retried
    cfg = load_grid(path)
    assert run_state(cfg, plan(cfg)[0]) == "left"
    again = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "resumed at epoch" in (run_dir / "step0.log").read_text() and run_state(cfg, plan(cfg)[0]) == "done"


def test_a_runs_evaluation_csv_is_read_from_eval_out_or_a_pinned_checkouts_stem(tmp_path):
    from drivesim.experiments.runner import eval_csv

    assert eval_csv(tmp_path) == tmp_path / "eval" / "eval.csv"  # today's drivesim-eval --out <run_dir>/eval
    (tmp_path / "eval.csv").write_text("a\n")  # an older checkout read --out as a file stem
    assert eval_csv(tmp_path) == tmp_path / "eval.csv"
    (tmp_path / "eval").mkdir()
    (tmp_path / "eval" / "eval.csv").write_text("a\n")
    assert eval_csv(tmp_path) == tmp_path / "eval" / "eval.csv"


def test_a_grid_evaluated_on_a_suite_drives_its_routes_and_reports_each_route(tmp_path):
    suite_eval = {"suite": "dev"}
    with pytest.raises(ValueError, match="^evaluation.train_cells: a suite is held out"):
        grid_config({**_grid(tmp_path, {"bc": {"policy": "expert"}}), "evaluation": {**suite_eval, "train_cells": [["Town02", 1]]}})
    with pytest.raises(ValueError, match="^evaluation.suite"):
        grid_config({**_grid(tmp_path, {"bc": {"policy": "expert"}}), "evaluation": {"suite": "no_such_suite"}})
    grid = grid_config({**_grid(tmp_path, {"bc": {"policy": "expert"}}, seeds=(1, 2, 3)), "evaluation": suite_eval})
    run = plan(grid)[0]
    assert step_commands(grid, run)[-1] == ["drivesim.cli.eval", "--suite", "dev", "--policy", "bc=expert", "--workers",
                                            "1", "--no-progress", "--out", str(run.run_dir / "eval")]
    for k, run in enumerate(plan(grid)):  # suite runs' cell tables, as drivesim-eval --suite writes them
        (run.run_dir / "eval").mkdir(parents=True)
        (run.run_dir / "step0.done").write_text(json.dumps({"command": step_commands(grid, run)[0], "seconds": 1.0}))
        pd.DataFrame([{"policy": "bc", "town": town, "start": route, "episodes": 3, "route_completion": rc + 0.1 * k,
                       "driving_score": 0.5} for town, route, rc in (("random:900", "dev-000", 0.5),
                                                                      ("Town02", "dev-001", 0.2))]
                     ).to_csv(run.run_dir / "eval" / "eval.csv", index=False)
    text = write_report(grid, tmp_path / "report", "test").read_text()
    assert "| bc | random:900 | dev-000 | 0.600 (3 seeds: 0.500–0.700) | 3 |" in text
    assert "| bc | Town02 | dev-001 | 0.300 (3 seeds: 0.200–0.400) | 3 |" in text
    assert "suite dev: every route" in text and "Where the routes turn" not in text and "*" not in text.split("## ")[-1]


def test_the_evaluation_section_is_validated_with_the_grid(tmp_path):
    with pytest.raises(ValueError, match=r"^evaluation.starts\[0\]: must be 1-4, got 7"):
        grid_config({**_grid(tmp_path, {"bc": {"policy": "expert"}}), "evaluation": {**EVAL, "starts": [7]}})
