"""drivesim-eval pair: two suite evaluations paired by (route, traffic seed), tested over
hand-made evaluation folders whose differences are known."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from drivesim.cli.eval_pair import main
from drivesim.experiments.pairing import load_side, pair

SUITE = {"suite": "dev", "version": 2, "suite_sha256": "ab" * 32}
RECORD = {"collisions_pedestrian": 0, "collisions_vehicle": 0, "collisions_static": 0, "red_lights": 0,
          "held_out_weather": False, "route_length_m": 1000.0, "ended_at": "bend"}


def write_eval(folder: Path, label: str, scores: dict[tuple[str, int], float], suite: dict = SUITE) -> Path:
    """A suite evaluation folder of one policy: route completion = driving score = the given score."""
    (folder / "episodes" / label).mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps({**suite, "policies": {label: {"source": f"{label}.pt",
                                                                               "sha256": "cd" * 32}}}))
    for (route, seed), score in scores.items():
        ended = "success" if score == 1.0 else "collision"
        rec = {**RECORD, "policy": label, "route_id": route, "traffic_seed": seed, "route_completion": score,
               "driving_score": score, "ended_by": ended, "collisions_vehicle": int(ended == "collision")}
        with open(folder / "episodes" / label / f"{route}.jsonl", "a") as f:
            f.write(json.dumps(rec) + "\n")
    return folder


def test_pairs_by_route_and_traffic_seed_and_tests_over_routes(tmp_path):
    keys = [(f"dev-{r:03d}", s) for r in range(6) for s in range(3)]
    base = write_eval(tmp_path / "a", "base", {k: 0.2 for k in keys})
    # the candidate is 0.3 better on routes 0-4, 0.3 worse on route 5, and drove one extra episode
    better = {k: (0.5 if k[0] != "dev-005" else 0.0) for k in keys} | {("dev-000", 9): 1.0}
    cand = write_eval(tmp_path / "b", "cand", better)
    out = pair(load_side(str(base)), load_side(str(cand)))
    assert out["episodes"] == 18 and out["routes"] == 6 and out["unpaired"] == {"base": 0, "candidate": 1}
    ds = out["metrics"]["driving_score"]
    assert ds["base"] == pytest.approx(0.2) and ds["candidate"] == pytest.approx(5 * 0.5 / 6)
    assert ds["difference"] == pytest.approx((5 * 0.3 - 0.2) / 6)
    assert (ds["routes_up"], ds["routes_down"]) == (5, 1)
    assert ds["sign_p"] == pytest.approx(14 / 64)  # two-sided exact binomial, 1 of 6 down
    # the flips with |mean| >= observed: none, the -0.2's alone, and their mirrors
    assert ds["permutation_p"] == pytest.approx(4 / 64)
    assert out["totals"]["base"]["per_km"]["collisions_vehicle"] == pytest.approx(18 / 3.6)


def test_the_same_evaluation_paired_with_itself_differs_by_nothing(tmp_path):
    side = write_eval(tmp_path / "a", "base", {("dev-000", 0): 0.4, ("dev-001", 0): 0.9})
    out = pair(load_side(str(side)), load_side(str(side)))
    assert out["metrics"]["route_completion"]["difference"] == 0.0
    assert out["metrics"]["route_completion"]["sign_p"] == 1.0


def test_the_command_writes_the_page_and_the_figures(tmp_path, capsys):
    base = write_eval(tmp_path / "a", "base", {("dev-000", 0): 0.2, ("dev-001", 0): 0.4})
    cand = write_eval(tmp_path / "b", "cand", {("dev-000", 0): 0.6, ("dev-001", 0): 0.4})
    assert main([str(base), f"{cand}:cand", "--out", str(tmp_path / "p")]) == 0
    page = (tmp_path / "p" / "pair.md").read_text()
    assert "| driving_score | 0.300 | 0.500 | +0.200 | 1 / 0 |" in page and page in capsys.readouterr().out
    assert "say nothing about the spread over training seeds" in page
    assert json.loads((tmp_path / "p" / "pair.json").read_text())["episodes"] == 2


@pytest.mark.parametrize("case, needle", [("suite", "different suites"), ("label", "no policy 'nope'"),
                                          ("folder", "no run.json"), ("disjoint", "no episode")])
def test_unpairable_sides_exit_2_in_one_line(case, needle, tmp_path, capsys):
    base = write_eval(tmp_path / "a", "base", {("dev-000", 0): 0.2})
    other = {("dev-000", 0): 0.3}
    cand = {"suite": lambda: write_eval(tmp_path / "b", "cand", other, {**SUITE, "version": 3}),
            "label": lambda: f"{write_eval(tmp_path / 'b', 'cand', other)}:nope",
            "folder": lambda: tmp_path / "missing",
            "disjoint": lambda: write_eval(tmp_path / "b", "cand", {("dev-001", 0): 0.3})}[case]()
    assert main([str(base), str(cand)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err
