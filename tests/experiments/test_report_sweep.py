"""A grid's sweep (a generalisation curve): each model's score per axis value, the steps between
values and the paired difference between models, as a table and a figure."""
import pandas as pd
import pytest

from drivesim.experiments.config import grid_config
from drivesim.experiments.report_sweep import sweep_lines, sweep_table


def _grid(tmp_path, **extra):
    variants = {f"{model}_towns{n}": {"policy": "expert", "sweep": [model, n]}
                for model in ("fusion", "rgb") for n in (1, 4)}
    variants["random"] = {"policy": "random", "seeds": [0]}
    return grid_config({"name": "sweep", "seeds": [1, 2, 3], "out": str(tmp_path / "g"),
                        "evaluation": {"suite": "dev"}, "variants": variants, "sweep_axis": "training towns", **extra})


def _rows():
    """fusion: 0.2 / 0.5 at 1 / 4 towns, rgb 0.1 below it at each, seed 3 of rgb at 4 towns above
    fusion; two routes, seed s adds 0.01 * s."""
    rows = []
    for model, base in (("fusion", 0.0), ("rgb", -0.1)):
        for n, level in ((1, 0.2), (4, 0.5)):
            for seed in (1, 2, 3):
                bump = 0.2 if (model, n, seed) == ("rgb", 4, 3) else 0.0
                for route in ("dev-000", "dev-001"):
                    score = level + base + 0.01 * seed + bump
                    rows.append({"variant": f"{model}_towns{n}", "seed": seed, "town": "random:2000000", "start": route,
                                 "episodes": 3, "driving_score": score, "route_completion": min(1.0, score + 0.2)})
    rows += [{"variant": "random", "seed": 0, "town": "random:2000000", "start": r, "episodes": 3,
              "driving_score": 0.01, "route_completion": 0.02} for r in ("dev-000", "dev-001")]
    return pd.DataFrame(rows)


def test_the_table_gives_each_point_its_change_and_the_paired_difference(tmp_path):
    table = sweep_table(_rows(), _grid(tmp_path), "driving_score").set_index("training towns")
    assert list(table.index) == ["1", "4"]
    assert table.loc["1", "fusion"] == "0.220 (3 seeds: 0.210–0.230)"
    assert table.loc["4", "fusion change"] == "+0.300" and table.loc["1", "fusion change"] == "–"
    assert table.loc["1", "fusion − rgb"].startswith("+0.100, 3 of 3 seeds higher (not tested (3 seeds")
    assert table.loc["4", "fusion − rgb"].startswith("+0.033, 2 of 3 seeds higher, 1 lower (not tested")


def test_the_section_draws_the_figure_and_names_the_references(tmp_path):
    lines = sweep_lines(_rows(), _grid(tmp_path), tmp_path / "report")
    text = "\n".join(lines)
    assert "## Along the sweep: training towns" in text and "References (not swept): random 0.010." in text
    assert "![training towns](report_sweep.png)" in text and (tmp_path / "report_sweep.png").stat().st_size > 10_000
    assert sweep_lines(_rows(), grid_config({"name": "plain", "variants": {"a": {"policy": "expert"}}}), tmp_path) == []


@pytest.mark.parametrize("change, message", [
    (lambda g: g.update(sweep_axis=""), "sweep_axis: must name what variants.fusion_towns1.sweep measures"),
    (lambda g: g["variants"]["fusion_towns1"].update(sweep=["fusion", 0]), r"fusion_towns1.sweep: must be \[model, value > 0\]"),
    (lambda g: [v.pop("sweep", None) for v in g["variants"].values()], "sweep_axis: no variant has a sweep"),
])
def test_a_bad_sweep_is_refused_naming_the_key(tmp_path, change, message):
    data = {"name": "sweep", "evaluation": {"suite": "dev"}, "sweep_axis": "training towns",
            "variants": {"fusion_towns1": {"policy": "expert", "sweep": ["fusion", 1]}}}
    change(data)
    with pytest.raises(ValueError, match=message):
        grid_config(data)
