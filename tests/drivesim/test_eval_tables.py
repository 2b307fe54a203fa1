"""Evaluation tables: a task's extra per-episode metric (Follow's safe-gap share) gets its own
grid section, a CSV column, and a step-weighted share in each cell and in the summary."""
from __future__ import annotations

import pandas as pd

from drivesim.evaluation.rollout import EXTRA_METRICS, EpisodeResult
from drivesim.evaluation.tables import EXTRA_SECTIONS, write_tables


def _episode(start: int, steps: int, share: float | None) -> EpisodeResult:
    return EpisodeResult(town="Town01", start=start, seed=0, episode_return=1.0, steps=steps, route_completion=0.5,
                         driving_score=0.5, collisions_vehicle=0, collisions_static=0, lane_invasions=0,
                         off_road=False, success=False,
                         extra={} if share is None else {"safe_band_fraction": share})


def test_follow_safe_gap_share_is_tabulated_per_cell_and_weighted_by_steps(tmp_path):
    results = {"bc": [_episode(1, 100, 0.9), _episode(1, 300, 0.5), _episode(2, 200, 1.0)]}
    md, csv = write_tables(results, ["Town01"], [1, 2], tmp_path / "follow")
    text = md.read_text()
    assert "## Steps in the safe gap" in text
    assert "| bc | Town01 | 0.60 | 1.00 |" in text  # (0.9*100 + 0.5*300) / 400 steps, not the episodes' mean 0.7
    # the summary: (0.9*100 + 0.5*300 + 1.0*200) / 600 steps = 73.3 %
    assert text.splitlines()[-1].endswith(" 73.3% |")
    cells = pd.read_csv(csv)
    assert cells.safe_band_fraction.tolist() == [0.6, 1.0] and cells.steps.tolist() == [400, 200]


def test_tasks_without_the_metric_keep_the_plain_tables(tmp_path):
    md, csv = write_tables({"expert": [_episode(1, 100, None)]}, ["Town01"], [1], tmp_path / "lanekeep")
    assert "safe gap" not in md.read_text() and "safe_band_fraction" not in pd.read_csv(csv).columns


def test_every_metric_the_rollout_records_has_a_table_section():
    assert tuple(EXTRA_SECTIONS) == EXTRA_METRICS


def test_the_too_close_and_too_far_shares_get_their_own_sections(tmp_path):
    ep = _episode(1, 100, 0.5)
    ep.extra.update(too_close_fraction=0.2, too_far_fraction=0.3)
    text = write_tables({"bc": [ep]}, ["Town01"], [1], tmp_path / "follow")[0].read_text()
    assert "## Steps closer than the safe gap" in text and "## Steps further than the safe gap" in text
    assert text.splitlines()[-1].endswith(" 50.0% | 20.0% | 30.0% |")
