"""Shared pieces of the drivesim tests: a tiny benchmark suite and a random policy for it."""
from pathlib import Path

import yaml

from drivesim.evaluation.suite import SUITE_DIR


def write_suite(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "suite.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def tiny_suite(**overrides) -> dict:
    """A two-route suite on Town02 with short routes and episodes (the tests' own)."""
    data = yaml.safe_load((SUITE_DIR / "test.yaml").read_text())
    data.update(route_length_m=[60.0, 120.0], max_episode_steps=120, traffic_seeds=[0, 1])
    from drivesim.evaluation.suite_routes import draw

    data["routes"] = []
    for seed, weather in ((0, "clear_noon"), (1, "night")):
        start = draw("Town02", seed, (60.0, 120.0))
        data["routes"].append({"id": f"tiny-{seed}", "town": "Town02", "route_seed": seed, "weather": weather,
                               "traffic_density": 2.0, "length_m": round(start.route.length, 1),
                               "start_xy": [round(float(v), 2) for v in start.position]})
    data.update(overrides)
    return data


def random_spec(spec, device, seed):
    from drivesim.evaluation.rollout import NO_SENSORS, PolicySpec, RandomPolicy

    return PolicySpec(RandomPolicy(seed), {"sensors": NO_SENSORS}, "random")
