"""The seed table: per-run town means are episode-weighted over the starts, the spread across runs
is the sample standard deviation with the worst run beside it, and foreign files are named."""
import pandas as pd
import pytest

from drivesim.evaluation.seeds import across_runs, per_run, read_runs, seed_tables_markdown
from drivesim.cli import seed_table


def _cells(path, policy: str, completions: list[float], collision_free: list[float], episodes: int = 2):
    rows = [{"policy": policy, "town": "Town01", "start": s + 1, "episodes": episodes, "route_completion": rc,
             "collision_free": cf, "driving_score": rc * cf} for s, (rc, cf) in enumerate(zip(completions, collision_free))]
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_runs_and_spread_over_seeds(tmp_path):
    a = _cells(tmp_path / "s0.csv", "sac", [1.0, 0.8, 0.6, 0.4], [1.0, 1.0, 0.5, 0.0])
    b = _cells(tmp_path / "s1.csv", "sac", [0.5, 0.5, 0.5, 0.5], [1.0, 1.0, 1.0, 1.0])
    runs = per_run(read_runs([a, b], group="SAC"))
    assert list(runs.run) == ["s0:sac", "s1:sac"] and list(runs.start2) == [0.8, 0.5]
    assert runs.route_completion.tolist() == pytest.approx([0.7, 0.5])
    assert runs.collision_free.tolist() == pytest.approx([0.625, 1.0]) and runs.episodes.tolist() == [8, 8]
    s = across_runs(runs).iloc[0]
    assert s.runs == 2 and s.route_completion_mean == pytest.approx(0.6)
    assert s.route_completion_std == pytest.approx(pd.Series([0.7, 0.5]).std()) and s.route_completion_min == 0.5
    text = seed_tables_markdown(runs, across_runs(runs))
    assert "| SAC | Town01 | 2 | 60.0% ± 14.1%, 50.0% |" in text


def test_cli_filters_policies_and_names_foreign_files(tmp_path, capsys):
    a = _cells(tmp_path / "s0.csv", "sac", [1.0] * 4, [1.0] * 4)
    (tmp_path / "other.csv").write_text("x,y\n1,2\n")
    assert seed_table.main([str(a), "--policy", "sac", "--out", str(tmp_path / "t"), "--name", "sac"]) == 0
    assert sorted(p.name for p in (tmp_path / "t").iterdir()) == ["sac.md", "sac_runs.csv", "sac_summary.csv"]
    assert (tmp_path / "t" / "sac.md").read_text().count("| sac |") == 2
    assert seed_table.main([str(a), "--policy", "bc"]) == 2
    assert "no evaluation rows" in capsys.readouterr().err
    assert seed_table.main([str(tmp_path / "other.csv")]) == 2
    assert "other.csv: not a drivesim-eval cell table" in capsys.readouterr().err


def test_follow_gap_shares_are_carried_per_run_and_across_runs(tmp_path):
    a = _cells(tmp_path / "s0.csv", "bc", [0.5] * 4, [1.0] * 4, episodes=1)
    b = _cells(tmp_path / "s1.csv", "bc", [0.5] * 4, [1.0] * 4, episodes=3)
    for path, band in ((a, [0.9, 0.8, 0.7, 0.6]), (b, [0.5, 0.5, 0.5, 0.5])):
        df = pd.read_csv(path)
        df = df.assign(safe_band_fraction=band, too_close_fraction=0.0, too_far_fraction=[1 - x for x in band])
        df.to_csv(path, index=False)
    runs = per_run(read_runs([a, b], group="BC"))
    assert runs.safe_band_fraction.tolist() == pytest.approx([0.75, 0.5])
    s = across_runs(runs).iloc[0]
    assert (s.safe_band_fraction_min, s.safe_band_fraction_max) == pytest.approx((0.5, 0.75))
    assert s.too_far_fraction_max == pytest.approx(0.5)
    text = seed_tables_markdown(runs, across_runs(runs))
    assert "in the gap (episode mean)" in text and "62.5% ± 17.7%, 50.0%–75.0% |" in text
    # a LaneKeep table has no such columns, and none appear
    c = _cells(tmp_path / "lk.csv", "sac", [1.0] * 4, [1.0] * 4)
    assert "in the gap" not in seed_tables_markdown(per_run(read_runs([c])), across_runs(per_run(read_runs([c]))))


def test_a_suite_runs_cell_table_is_tabulated_with_a_column_per_route(tmp_path):
    from drivesim.evaluation.suite_report import suite_cells

    base = dict(episode_return=1.0, steps=100, collisions_vehicle=0, collisions_static=0, lane_invasions=0,
                off_road=False, success=True, red_lights=0, collisions_pedestrian=0, ended_by="success", extra={})
    files = []
    for seed in range(2):
        records = [dict(policy="bc", route_id=f"test-{k:03d}", traffic_seed=t, town=f"random:{900 + k % 2}",
                        route_completion=0.5 + 0.1 * k + 0.05 * seed, driving_score=0.5, **base)
                   for k in range(3) for t in range(3)]
        files.append(tmp_path / f"s{seed}.csv")
        suite_cells(records).to_csv(files[-1], index=False)
    assert seed_table.main([*map(str, files), "--out", str(tmp_path / "t")]) == 0
    text = (tmp_path / "t" / "seed_table.md").read_text()
    assert "| Start test-000 | Start test-001 | Start test-002 |" in text
    assert "| bc | s0:bc | random:900 | 0.50 |  | 0.70 | 60.0% | 100% of 6 | 0.50 |" in text
