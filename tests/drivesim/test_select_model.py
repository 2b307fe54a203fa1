"""Choosing a model on a dev suite: the choice records what it read, a test suite is refused."""
import json

import pytest
import yaml

from drivesim.evaluation.suite import SUITE_DIR
from drivesim.cli.select_model import choose


def test_the_best_driving_score_wins_and_ties_go_to_the_first():
    scores = {"a": {"driving_score": 0.5, "route_completion": 0.9},
              "b": {"driving_score": 0.7, "route_completion": 0.1},
              "c": {"driving_score": 0.7, "route_completion": 0.1}}
    assert choose(scores) == "b"
    assert choose({"x": {"driving_score": 0.2, "route_completion": 0.3},
                   "y": {"driving_score": 0.2, "route_completion": 0.4}}) == "y"


def test_a_test_suite_is_never_read_to_choose(tmp_path, capsys):
    from drivesim.cli import eval as eval_cli

    assert eval_cli.main(["select", "--suite", "test", "--policy", "expert", "--out", str(tmp_path)]) == 2
    assert "is a test suite: models are chosen on a dev suite" in capsys.readouterr().err
    assert not (tmp_path / "selection.json").exists()


@pytest.mark.slow
def test_a_selection_on_a_dev_suite_records_what_it_read(tmp_path):
    from drivesim.evaluation.suite_routes import draw
    from drivesim.cli import eval as eval_cli

    data = yaml.safe_load((SUITE_DIR / "dev.yaml").read_text())
    start = draw("random:2000000", 0, (60.0, 120.0))
    data.update(route_length_m=[60.0, 120.0], max_episode_steps=300, traffic_seeds=[0],
                routes=[{"id": "d0", "town": "random:2000000", "route_seed": 0, "weather": "clear_noon",
                         "traffic_density": 1.0, "length_m": round(start.route.length, 1),
                         "start_xy": [round(float(v), 2) for v in start.position]}])
    path = tmp_path / "dev_tiny.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "select"
    assert eval_cli.main(["select", "--suite", str(path), "--policy", "random", "expert", "--out", str(out)]) == 0
    record = json.loads((out / "selection.json").read_text())
    assert record["chosen"] == "expert" and [r["purpose"] for r in record["read"]] == ["dev"]
    assert record["read"][0]["version"] == data["version"] and set(record["candidates"]) == {"random", "expert"}
