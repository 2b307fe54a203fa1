"""The command-line tools: drivesim-pretrain and the model benchmark."""
from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from policies.configs import get_config, parse_overrides
from policies.fusion import FusionModel
from drivesim.cli import bench_model, pretrain

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("main", [pretrain.main, bench_model.main])
def test_help(main, capsys) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    assert "--threads" in capsys.readouterr().out


def test_pretrain_cli_writes_metrics_and_loadable_weights(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    rc = pretrain.main(["--encoder", "pointnet2", "--dataset", "synthetic", "--epochs", "2",
                        "--num-train", "64", "--num-test", "32", "--no-progress", "--out", str(out),
                        "pointnet2.num_points=128",
                        "pointnet2.levels=[{npoint: 16, radius: 0.4, nsample: 8, mlp: [16]},"
                                 "{npoint: 4, radius: 0.8, nsample: 4, mlp: [16]}]"])
    assert rc == 0
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    assert [int(r["epoch"]) for r in rows] == [1, 2]
    assert set(rows[0]) >= {"test_top1", "test_overall_acc", "test_mean_class_acc"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["epochs_run"] == 2 and 0.0 <= summary["test_top1"] <= 1.0
    # the fusion model with the same encoder sizes takes the weights by modality name
    cfg = get_config("cpu", parse_overrides([
        "modalities=[lidar]", "fusion=baseline", "pointnet2.num_points=128",
        "pointnet2.levels=[{npoint: 16, radius: 0.4, nsample: 8, mlp: [16]},"
        "{npoint: 4, radius: 0.8, nsample: 4, mlp: [16]}]", f"pointnet2.weights={summary['weights']}"]))
    model = FusionModel.from_config(cfg)
    saved = torch.load(summary["weights"], weights_only=True)["state_dict"]
    assert torch.equal(model.encoders["lidar"].head[-1].weight, saved["head.0.weight"])


def test_pretrain_cli_reports_bad_input(tmp_path, capsys) -> None:
    assert pretrain.main(["--encoder", "vit", "--dataset", "modelnet40", "--out", str(tmp_path)]) == 2
    assert "no 'rgb' data" in capsys.readouterr().err
    assert pretrain.main(["--encoder", "vit", "vit.patch_size=7", "--out", str(tmp_path)]) == 2
    assert "vit.patch_size" in capsys.readouterr().err


def test_bench_model_reports_every_part(tmp_path) -> None:
    js = tmp_path / "bench.json"
    rc = bench_model.main(["--configs", "cpu", "--batch-sizes", "1", "--min-time", "0", "--min-reps", "1",
                           "--fps", "2", "256", "32", "--json", str(js), "--csv", str(tmp_path / "b.csv")])
    assert rc == 0
    data = json.loads(js.read_text())
    parts = {r["part"] for r in data["rows"]}
    assert parts == {"vit", "densenet", "pointnet2", "fusion[full]"}
    for r in data["rows"]:
        assert r["params"] > 0 and r["forward_ms"] > 0 and r["forward_backward_ms"] > 0  # no timing relations: load varies
    fusion = next(r for r in data["rows"] if r["part"] == "fusion[full]")
    assert fusion["params"] == sum(p.numel() for p in FusionModel.from_config("cpu").parameters())
    assert data["fps_ms_min"] > 0
    assert len(list(csv.DictReader((tmp_path / "b.csv").open()))) == 4


BENCH_WITHOUT_THE_RENDERER = """
import sys
for name in ("sapien", "mani_skill", "open3d"):  # as on a GPU machine without drivesim's sensor stack
    sys.modules[name] = None
from drivesim.cli.bench_sac import main
sys.exit(main(["lanekeep_cpu", "--variant", "base=", "--rounds", "1", "--updates", "1", *sys.argv[1:]]))
"""


def test_bench_sac_runs_on_a_given_observation_layout_without_the_renderer() -> None:
    from drivesim.cli import bench_sac

    spec = bench_sac.observation_spec({"rgb": {"width": 64, "height": 64}, "depth": {"width": 64, "height": 64},
                                       "lidar": {"num_points": 512}, "state": {"num_waypoints": 10}})
    layout = bench_sac.format_spec(spec)
    assert layout == "rgb=64x64x3:uint8 depth=64x64 lidar=512x3 state=23"
    assert bench_sac.parse_spec(layout.split()) == spec
    obs = [arg for item in layout.split() for arg in ("--obs", item)]
    run = subprocess.run([sys.executable, "-c", BENCH_WITHOUT_THE_RENDERER, *obs], capture_output=True, text=True,
                         timeout=300, cwd=REPO)
    assert run.returncode == 0, run.stderr[-2000:]
    assert f"observations: {layout}" in run.stdout and "| base (stored geometry) |" in run.stdout
    bad = subprocess.run([sys.executable, "-c", BENCH_WITHOUT_THE_RENDERER, "--obs", "rgb=64xa"], capture_output=True,
                         text=True, timeout=300, cwd=REPO)
    assert bad.returncode == 2 and "--obs 'rgb=64xa'" in bad.stderr.strip().splitlines()[-1]


def test_bench_sac_times_each_variant_beside_its_textbook_twin(capsys, monkeypatch) -> None:
    from policies.fusion import rta
    from policies.rl import augment, textbook_forms
    from drivesim.cli import bench_sac

    calls = []
    explicit = textbook_forms.explicit_channel_attention

    def counted(*args):
        calls.append(1)
        return explicit(*args)

    monkeypatch.setattr(textbook_forms, "explicit_channel_attention", counted)
    assert bench_sac.main(["lanekeep_cpu", "--variant", "base=", "--rounds", "1", "--updates", "1", "--textbook"]) == 0
    rows = [line.split("|")[1].strip() for line in capsys.readouterr().out.splitlines() if line.startswith("| base")]
    assert rows == ["base", "base (stored geometry)", "base (textbook forms)",
                    "base (stored geometry) (textbook forms)"]
    assert calls  # the twins ran the explicit attention ...
    assert rta.channel_attention.__module__ == "policies.fusion.rta"  # ... and the fast forms are back
    assert augment.random_shift.__module__ == "policies.rl.augment"
