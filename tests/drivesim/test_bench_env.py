"""drivesim-bench env: runs an env config and splits the step time."""
import json

import pytest

from drivesim.cli.bench_env import main


@pytest.mark.slow
def test_bench_reports_a_consistent_split(tmp_path, capsys):
    small = ["sensors.rgb.width=32", "sensors.rgb.height=32", "sensors.depth=false", "sensors.lidar=false"]
    assert main(["--steps", "5", "--warmup", "1", "--json", str(tmp_path / "env.json"), *small]) == 0
    assert "steps/s" in capsys.readouterr().out
    r = json.loads((tmp_path / "env.json").read_text())
    assert r["steps"] == 5 and r["torch_threads"] == 1
    assert r["render_ms"] > 0 and r["rest_ms"] > 0
    assert abs(r["render_ms"] + r["rest_ms"] - r["ms_per_step"]) < 1e-6
    assert abs(r["steps_per_s"] * r["ms_per_step"] - 1000) < 1e-6
    parts = r["rest_parts_ms"]
    assert parts["lidar"] == parts["traffic"] == 0.0 and parts["other"] > 0  # no LiDAR, no town in Empty
    assert abs(sum(parts.values()) - r["rest_ms"]) < 1e-6
    median_split = (r["median_ms_per_step"] - r["median_render_only_ms"]) / r["median_ms_per_step"]
    assert abs(r["median_beyond_render_fraction"] - median_split) < 1e-9


def test_bench_rejects_bad_kwargs(capsys):
    assert main(["town"]) == 2
    assert "KEY=VALUE: town: an override must look like" in capsys.readouterr().err
    assert main(["--compare", "sensors..rgb=1"]) == 2
    assert "--compare: sensors..rgb" in capsys.readouterr().err


@pytest.mark.slow
def test_bench_compares_two_configs_side_by_side(tmp_path):
    small = {"sensors": {"rgb": {"width": 32, "height": 32}, "depth": False, "lidar": False}}
    larger = {"sensors": {"rgb": {"width": 256, "height": 256}, "depth": False, "lidar": False}}
    assert main(["--steps", "30", "--warmup", "2", "--json", str(tmp_path / "cmp.json"),
                 "sensors.rgb.width=32", "sensors.rgb.height=32", "sensors.depth=false", "sensors.lidar=false",
                 "--compare", "sensors.rgb.width=256", "--compare", "sensors.rgb.height=256"]) == 0
    r = json.loads((tmp_path / "cmp.json").read_text())
    assert r["a"] == small and r["b"] == larger and r["median_ms_a"] > 0
    assert r["steps_per_s_ratio_b_over_a"] == pytest.approx(r["median_ms_a"] / r["median_ms_b"])
