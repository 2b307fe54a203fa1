"""``drivesim-experiment rebuild``: a recorded run whose run directory was lost gets its model made
again by its own training steps, checked against the ledger (the same bytes, else the same
evaluation table); a model that drives otherwise is said, and a bad run name is refused in one line."""
import json
import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml

from drivesim.experiments import ledger
from drivesim.experiments.config import grid_config
from drivesim.experiments.provenance import file_digest
from drivesim.experiments.rebuild import made_files, rebuild_run, to_rebuild
from drivesim.experiments.runner import LocalBackend, plan, run_grid

EVAL = {"env_id": "DriveSim-LaneKeep-v0", "towns": ["Town02"], "starts": [1], "traffic_seed": 100, "episodes": 1,
        "max_episode_steps": 8}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A one-run grid (a two-update BC of synthetic frames, then its evaluation), run to the end."""
    from drivesim.cli.bench_bc_memory import synthetic_dataset
    from tests.rl.helpers import TINY_FUSION_64

    root = tmp_path_factory.mktemp("rebuild")
    synthetic_dataset(root / "data", episodes=2, steps=24)
    fusion = TINY_FUSION_64
    step = ["drivesim-pretrain", "--dataset", "drivesim", "--data", str(root / "data"), "--out", "{run_dir}/bc",
            "--threads", "1", "max_updates=2", "val_fraction=0", "seed={seed}", "policy.latent_dim=16",
            "policy.fusion_overrides=" + json.dumps(fusion).replace("{", "{{").replace("}", "}}")]  # not placeholders
    spec = {"name": "tiny_rebuild", "out": str(root / "grid"), "results": str(root / "ledger"), "seeds": [1],
            "evaluation": EVAL, "variants": {"bc": {"policy": "{run_dir}/bc/bc.pt", "steps": [step]},
                                             "expert": {"policy": "expert"}}}
    (root / "grid.yaml").write_text(yaml.safe_dump(spec))
    grid = grid_config(spec)
    assert set(run_grid(grid, LocalBackend(1), log=lambda _: None, allow_dirty=True).values()) == {"done"}
    return grid, root


@pytest.mark.slow
def test_a_lost_model_is_made_again_with_the_digest_its_evaluation_read(finished):
    grid, _ = finished
    run = next(r for r in plan(grid) if r.variant == "bc")
    model = Path(run.run_dir) / "bc" / "bc.pt"
    files = made_files(grid, run)
    assert list(files) == [str(model)] and files[str(model)] == file_digest(model)
    assert rebuild_run(grid, run, log=lambda _: None).state == "present"
    shutil.rmtree(run.run_dir)  # the run directory is lost; the ledger stays
    result = rebuild_run(grid, run, log=lambda _: None)
    # the BC file records its own wall time, so its bytes differ; the weights drive the same episodes
    assert result.state in ("rebuilt", "repeats") and result.ok
    if result.state == "rebuilt":  # the same bytes: the evaluation in the ledger is not run again
        assert file_digest(model) == files[str(model)] and not (Path(run.run_dir) / "eval").exists()
    expert = next(r for r in plan(grid) if r.variant == "expert")
    assert rebuild_run(grid, expert).state == "nothing"
    assert to_rebuild(grid) == plan(grid)


@pytest.mark.slow
def test_a_model_made_otherwise_is_said_and_fails_the_rebuild(finished, capsys, monkeypatch):
    from drivesim.cli.experiment import main

    grid, root = finished
    run = next(r for r in plan(grid) if r.variant == "bc")
    entry = ledger.entry_dir(grid, run) / ledger.RUN_FILE
    held = json.loads(entry.read_text())
    model = str(Path(run.run_dir) / "bc" / "bc.pt")
    held["inputs"][-1][model] = "0" * 64  # as if the ledger's model had been made by other code ...
    entry.write_text(json.dumps(held))
    table = ledger.entry_dir(grid, run) / ledger.EVAL_FILE
    rows = pd.read_csv(table)
    assert len(rows) == 1
    rows["route_completion"] += 0.25  # ... and driven otherwise
    rows.to_csv(table, index=False)
    result = rebuild_run(grid, run, log=lambda _: None)
    assert result.state == "differs" and not result.ok
    assert result.differing == {model: (file_digest(Path(model)), "0" * 64)}
    assert result.table_changes == ("Town02 1: driving_score +0.0000, route_completion -0.2500",)
    monkeypatch.chdir(root)
    assert main(["rebuild", str(root / "grid.yaml"), "--runs", "bc/seed7"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--runs: bc/seed7 is not a run of tiny_rebuild" in err
