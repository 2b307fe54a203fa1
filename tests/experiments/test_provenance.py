"""A grid is tied to its code and its data: a dirty tree is refused (or recorded when allowed),
code other than the pin is refused (or flagged in the report when allowed), every step records
its code and the digests of what it read, and a variant may not learn from DAgger data another
variant's policy drove."""
import json
import os
import re
import subprocess
from pathlib import Path

import pandas as pd
import pytest
import yaml

from drivesim.experiments.config import grid_config
from drivesim.experiments.provenance import ProvenanceError, code_state, input_digests, pin
from drivesim.experiments.report import write_report
from drivesim.experiments.runner import LocalBackend, execute, plan, run_grid

EVAL = {"env_id": "DriveSim-LaneKeep-v0", "towns": ["Town02"], "starts": [1], "episodes": 1, "max_episode_steps": 8}


def _repo(path: Path) -> Path:
    path.mkdir()
    for args in (["init", "-q"], ["config", "user.email", "t@t"], ["config", "user.name", "t"]):
        subprocess.run(["git", *args], cwd=path, check=True)
    (path / "code.py").write_text("x = 1\n")
    subprocess.run(["git", "add", "."], cwd=path, check=True)
    subprocess.run(["git", "commit", "-qm", "one"], cwd=path, check=True)
    return path


def test_a_dirty_tree_is_refused_or_recorded_and_other_code_is_refused(tmp_path, monkeypatch):
    repo = _repo(tmp_path / "repo")
    monkeypatch.chdir(repo)
    results = repo / "ledger"
    clean = code_state([results])
    assert not clean["dirty"] and len(clean["commit"]) == 40
    (results / "rgb").mkdir(parents=True)
    (results / "rgb" / "eval.csv").write_text("a\n")  # the grid's own outputs are not code
    assert not code_state([results])["dirty"]
    (repo / "code.py").write_text("x = 2\n")
    dirty = code_state([results])
    assert dirty["dirty"] and dirty["changed"] == ["code.py"] and dirty["diff_sha256"]
    with pytest.raises(ProvenanceError, match=r"uncommitted changes \(code\.py\).*--allow-dirty"):
        pin(results, dirty)
    assert not (results / "grid.json").exists()  # refused before anything was written
    pinned = pin(results, dirty, allow_dirty=True)
    assert pinned["dirty"] and pinned["diff_sha256"] == dirty["diff_sha256"]
    (repo / "code.py").write_text("x = 3\n")  # another diff on the same commit is other code
    with pytest.raises(ProvenanceError, match="pinned to .* \\+ diff .*git worktree add"):
        pin(results, code_state([results]), allow_dirty=True)
    assert pin(results, code_state([results]), allow_dirty=True, allow_other_code=True) == pinned


def _finished_by_hand(grid, run, code: dict, k: int, expert: str = "ab" * 32) -> None:
    run.run_dir.mkdir(parents=True)
    from drivesim.experiments.runner import step_commands

    for i, command in enumerate(step_commands(grid, run)):
        (run.run_dir / f"step{i}.done").write_text(json.dumps({
            "command": command, "seconds": 1.0, "code": code, "code_unchanged": True,
            "inputs": {f"{grid.grid_dir}/data/expert": expert}}))
    pd.DataFrame([{"policy": run.variant, "town": "Town02", "start": 1, "episodes": 1, "steps": 8,
                   "route_completion": 0.1 * k}]).to_csv(run.run_dir / "eval.csv", index=False)


def test_the_report_names_the_pin_and_flags_a_run_made_by_other_code(tmp_path):
    from drivesim.experiments.runner import archive

    grid = grid_config({"name": "g", "out": str(tmp_path / "grid"), "results": str(tmp_path / "ledger"),
                        "seeds": [1, 2], "evaluation": EVAL, "variants": {"bc": {"policy": "expert"}}})
    ours = {"commit": "a" * 40, "dirty": False, "diff_sha256": None, "changed": []}
    theirs = {"commit": "b" * 40, "dirty": True, "diff_sha256": "c" * 64, "changed": ["x.py"]}
    pin(grid.results_dir, ours)
    for k, (run, code) in enumerate(zip(plan(grid), (ours, theirs))):
        _finished_by_hand(grid, run, code, k)
        assert archive(grid, run)
    entry = json.loads((grid.results_dir / "bc" / "seed2" / "run.json").read_text())
    assert entry["code"][0] == theirs and entry["inputs"][0] == {f"{grid.grid_dir}/data/expert": "ab" * 32}
    text = write_report(grid, tmp_path / "report", "test").read_text()
    assert f"Pinned to `{'a' * 10}`, a clean tree" in text
    assert "1 of 2 finished runs ran on the pinned code; flagged: bc/seed2." in text
    assert f"| bc/seed2 | **other code: {'b' * 10} + diff cccccccc** | `{{grid_dir}}/data/expert` abababab" in text


def test_runs_that_read_shared_data_of_different_digests_are_named(tmp_path):
    from drivesim.experiments.runner import archive

    grid = grid_config({"name": "g", "out": str(tmp_path / "grid"), "results": str(tmp_path / "ledger"),
                        "seeds": [1, 2, 3], "evaluation": EVAL, "variants": {"bc": {"policy": "expert"}}})
    ours = {"commit": "a" * 40, "dirty": False, "diff_sha256": None, "changed": []}
    pin(grid.results_dir, ours)
    for k, (run, expert) in enumerate(zip(plan(grid), ("ab" * 32, "ab" * 32, "cd" * 32))):
        _finished_by_hand(grid, run, ours, k, expert)
        assert archive(grid, run)
    text = write_report(grid, tmp_path / "report", "test").read_text()
    assert ("**`{grid_dir}/data/expert` was read with 2 different digests**: ababababab by bc/seed1, bc/seed2; "
            "cdcdcdcdcd by bc/seed3.") in text


def test_data_made_again_digests_the_same_though_each_file_records_its_wall_time(tmp_path):
    import numpy as np

    from drivesim.dataset.shards import write_episode
    from drivesim.experiments.provenance import path_digest

    def make(root: Path, seconds: float, pixel: int = 0) -> Path:
        (root / "episodes").mkdir(parents=True)
        rgb = np.zeros((4, 3, 8, 8), np.uint8)
        rgb[0, 0, 0, 0] = pixel
        write_episode(root / "episodes" / "ep0.h5", {"rgb": rgb}, {"action": np.zeros((4, 2), np.float32)},
                      {"command": np.zeros(4, np.int64)}, {"steps": 4, "seed": 0, "collection_seconds": seconds})
        (root / "dataset.yaml").write_text("seeds: [0]\n")
        return root

    first, again = make(tmp_path / "first", 17.1), make(tmp_path / "again", 47.9)
    assert (first / "episodes" / "ep0.h5").read_bytes() != (again / "episodes" / "ep0.h5").read_bytes()
    assert path_digest(first) == path_digest(again)
    assert path_digest(first / "episodes" / "ep0.h5") == path_digest(again / "episodes" / "ep0.h5")
    assert path_digest(make(tmp_path / "other", 17.1, pixel=1)) != path_digest(first)  # one pixel differs


def test_every_step_records_its_code_and_the_digests_of_what_it_read(tmp_path, monkeypatch):
    data = tmp_path / "data"
    data.mkdir()
    (data / "ep0.h5").write_bytes(b"frames")
    (data / "card.json").write_text("{}")  # timings: not part of the digest
    digests = input_digests(["drivesim.cli.pretrain", "--data", str(data), "--out", str(tmp_path), "seed=1"])
    assert list(digests) == [str(data)]
    (data / "card.json").write_text('{"wall": 3}')
    assert input_digests(["drivesim.cli.pretrain", "--data", str(data)]) == digests
    (data / "ep0.h5").write_bytes(b"other frames")
    assert input_digests(["drivesim.cli.pretrain", "--data", str(data)]) != digests

    grid = grid_config({"name": "g", "out": str(tmp_path / "grid"), "seeds": [1], "evaluation": EVAL,
                        "variants": {"random": {"policy": "random"}}})
    calls = []
    monkeypatch.setattr("drivesim.experiments.runner._call", lambda argv, out, env: calls.append(argv) or 0)
    monkeypatch.setattr("drivesim.experiments.runner.archive", lambda grid, run: True)
    run = plan(grid)[0]
    assert execute(grid, run, log=lambda _: None) == "done" and len(calls) == 1
    marker = json.loads((run.run_dir / "step0.done").read_text())
    assert marker["code"] == code_state([grid.grid_dir, grid.results_dir]) and marker["code_unchanged"] is True


def test_a_grid_whose_dagger_driver_is_another_variants_policy_is_refused(tmp_path):
    shared = [["drivesim-render", "dataset", "driver.policy={grid_dir}/prepare/bc0/bc.pt", "--out", "{grid_dir}/dagger"]]
    reads = {"policy": "{run_dir}/bc/bc.pt", "steps": [
        ["drivesim-pretrain", "--data", "{grid_dir}/expert", "{grid_dir}/dagger", "--out", "{run_dir}/bc"]]}
    base = {"name": "g", "out": str(tmp_path / "grid"), "evaluation": EVAL, "prepare": shared}
    with pytest.raises(ValueError, match=re.escape("variants.rgb.steps[0]: trains on {grid_dir}/dagger, DAgger data "
                                                   "driven by {grid_dir}/prepare/bc0/bc.pt")):
        grid_config({**base, "variants": {"rgb": reads}})
    other = {"policy": "{run_dir}/sac", "steps": [
        ["drivesim-train", "x", "train.prior_data.paths=[{grid_dir}/expert,{grid_dir}/dagger]"]]}
    with pytest.raises(ValueError, match=re.escape("variants.rgb.steps[0]")):
        grid_config({**base, "variants": {"rgb": other}})
    # named as a deliberate design, it loads; its own policy's data always does
    grid_config({**base, "variants": {"rgb": {**reads, "shared_dagger_driver": "one driver for all, by design"}}})
    own = {"policy": "{run_dir}/bc/bc.pt", "steps": [
        ["drivesim-render", "dataset", "driver.policy={run_dir}/bc0/bc.pt", "--out", "{run_dir}/dagger"],
        ["drivesim-pretrain", "--data", "{run_dir}/dagger", "--out", "{run_dir}/bc"]]}
    grid_config({**base, "prepare": [], "variants": {"rgb": own}})


def test_data_from_outside_the_grid_driven_by_another_policy_is_refused_before_the_step(tmp_path, monkeypatch):
    outside = tmp_path / "make_run_dagger"
    outside.mkdir()
    (outside / "dataset.yaml").write_text(yaml.safe_dump({"driver": {"policy": "runs/make_run/bc0/bc.pt"}}))
    grid = grid_config({"name": "g", "out": str(tmp_path / "grid"), "seeds": [1], "evaluation": EVAL,
                        "variants": {"bc": {"policy": "{run_dir}/bc/bc.pt", "steps": [
                            ["drivesim-pretrain", "--data", str(outside), "--out", "{run_dir}/bc"]]}}})
    monkeypatch.setattr("drivesim.experiments.runner._call", lambda *a, **kw: pytest.fail("the step ran"))
    lines = []
    states = run_grid(grid, LocalBackend(1), log=lines.append, allow_dirty=True)
    assert set(states.values()) == {"failed"}
    failed = json.loads((plan(grid)[0].run_dir / "failed.json").read_text())
    assert "driven by runs/make_run/bc0/bc.pt" in failed["refused"] and any("refused" in line for line in lines)


def test_the_cli_refuses_a_dirty_tree_in_one_line_before_any_work(tmp_path):
    repo = _repo(tmp_path / "repo")
    (repo / "code.py").write_text("x = 2\n")
    grid = {"name": "g", "out": str(tmp_path / "grid"), "results": str(tmp_path / "ledger"), "seeds": [1],
            "evaluation": EVAL, "variants": {"random": {"policy": "random"}}}
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid))
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": str(root)}
    out = subprocess.run([os.sys.executable, "-m", "drivesim.cli.experiment", "run", str(path)], cwd=repo, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "uncommitted changes (code.py)" in out.stderr
    assert not (tmp_path / "ledger").exists()  # no pin written
    assert [p.name for p in (tmp_path / "grid").iterdir()] == [".drivesim.lock"]  # only the released lock
    assert (tmp_path / "grid" / ".drivesim.lock").read_text() == ""


def test_at_pin_runs_the_steps_with_the_pinned_commits_code_from_a_later_checkout(tmp_path, monkeypatch):
    from drivesim.experiments.provenance import pinned_checkout
    from drivesim.experiments.runner import step_argv

    repo = _repo(tmp_path / "repo")
    (repo / "probe.py").write_text("import pathlib; print(pathlib.Path(__file__).resolve().parent.name, 'one')\n")
    subprocess.run(["git", "add", "."], cwd=repo, check=True)
    subprocess.run(["git", "commit", "-qm", "probe"], cwd=repo, check=True)
    monkeypatch.chdir(repo)
    results = repo / "ledger"
    with pytest.raises(ProvenanceError, match="no pin yet"):
        pinned_checkout(results, repo / "runs" / "code")
    pinned = pin(results, code_state([results]))
    (repo / "probe.py").write_text("print('two')\n")  # a later commit
    subprocess.run(["git", "commit", "-qam", "later"], cwd=repo, check=True)
    checkout = pinned_checkout(results, repo / "runs" / "code")
    assert checkout == repo / "runs" / "code" / pinned["commit"][:12]
    assert pinned_checkout(results, repo / "runs" / "code") == checkout  # made once
    assert code_state([], checkout)["commit"] == pinned["commit"] and not code_state([], checkout)["dirty"]
    argv, env = step_argv(["probe"], checkout)
    out = subprocess.run(argv, env=env, capture_output=True, text=True, check=True).stdout.split()
    assert out == [checkout.name, "one"]  # the pinned code ran, not the working directory's probe.py


def test_a_checkout_from_before_the_programs_moved_runs_and_matches_its_old_ledger(tmp_path):
    """A grid pinned to a commit whose programs were the top-level ``tools`` package: its steps run
    those modules there, and the commands its ledger recorded under the old names still count."""
    from drivesim.experiments.config import canonical_commands, module_in_checkout
    from drivesim.experiments.runner import step_argv

    old, new = tmp_path / "old", tmp_path / "new"
    (old / "tools").mkdir(parents=True)
    (new / "drivesim" / "cli").mkdir(parents=True)
    assert module_in_checkout("drivesim.cli.pretrain", old) == "tools.pretrain"
    assert module_in_checkout("drivesim.cli.pretrain", new) == "drivesim.cli.pretrain"
    assert module_in_checkout("drivesim.cli.pretrain", None) == "drivesim.cli.pretrain"
    assert step_argv(["drivesim.cli.eval", "--towns", "Town01"], old)[0][-3:] == ["tools.eval", "--towns", "Town01"]
    recorded = [["tools.pretrain", "seed=1"], ["tools.eval", "--out", "x"]]
    assert canonical_commands(recorded) == [["drivesim.cli.pretrain", "seed=1"], ["drivesim.cli.eval", "--out", "x"]]
    assert canonical_commands([["tools.soak", "x"]]) == [["tools.soak", "x"]]  # only the programs a step may run


def test_each_making_of_the_prepare_models_and_data_is_recorded_with_its_digests(tmp_path):
    from drivesim.experiments.ledger import prepare_history, record_prepare

    from drivesim.experiments.runner import prepare_commands

    steps = [["drivesim-pretrain", "--out", "{grid_dir}/bc0"], ["drivesim-render", "dataset", "--out", "{grid_dir}/data"]]
    grid = grid_config({"name": "tiny", "out": str(tmp_path / "grid"), "seeds": [1, 2], "evaluation": EVAL,
                        "variants": {"a": {"policy": "expert"}}, "results": str(tmp_path / "ledger"), "prepare": steps})
    commands = prepare_commands(grid)
    made = tmp_path / "prepare"
    (made / "bc0").mkdir(parents=True)
    (made / "bc0" / "bc.pt").write_bytes(b"weights")
    (made / "step0.log").write_text("timings differ every time")
    (made / "step0.done").write_text(json.dumps({"command": commands[0], "seconds": 90.0}))
    data = grid.grid_dir / "data"
    data.mkdir(parents=True)
    (data / "ep0.h5").write_bytes(b"frames")
    for _ in range(2):
        assert record_prepare(grid, made, commands)["same_as_first"]
    assert "same digests each time" in write_report(grid, tmp_path / "report", "test").read_text()
    (data / "ep0.h5").write_bytes(b"other frames")  # the same models, other data
    assert record_prepare(grid, made, commands)["same_as_first"] is False
    (made / "bc0" / "bc.pt").write_bytes(b"other weights")
    assert record_prepare(grid, made, [["drivesim.cli.pretrain", "--other"]])["same_as_first"]  # other commands: a new history
    assert record_prepare(grid, made, commands)["same_as_first"] is False
    history = prepare_history(grid, commands)
    assert len(history) == 4 and list(history[0]["files"]) == ["bc0/bc.pt"] and len(prepare_history(grid)) == 5
    assert list(history[0]["outputs"]) == [str(data)]
    assert history[0]["seconds"] == [90.0, 0.0]  # each step's wall time, from its marker
    assert "**not** identical" in write_report(grid, tmp_path / "report", "test").read_text()


def test_a_making_with_nothing_to_compare_is_not_called_identical(tmp_path):
    from drivesim.experiments.ledger import PREPARE_FILE
    from drivesim.experiments.runner import prepare_commands

    steps = [["drivesim-render", "dataset", "--out", "{grid_dir}/data"]]
    grid = grid_config({"name": "tiny", "out": str(tmp_path / "grid"), "seeds": [1, 2], "evaluation": EVAL,
                        "variants": {"a": {"policy": "expert"}}, "results": str(tmp_path / "ledger"), "prepare": steps})
    # two makings by older code: no models, no data digests, and a stored verdict of true
    old = {"commands": prepare_commands(grid), "files": {}, "same_as_first": True}
    grid.results_dir.mkdir(parents=True)
    (grid.results_dir / PREPARE_FILE).write_text(json.dumps([old, old]))
    text = write_report(grid, tmp_path / "report", "test").read_text()
    assert "cannot show that runs of different sittings started from the same data" in text
    assert "same digests each time" not in text
