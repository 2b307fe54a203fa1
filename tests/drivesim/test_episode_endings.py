"""What ended an episode is recorded per episode and tabulated: the first flag that holds at the
last step (a collision before leaving the road), else the step limit."""
from __future__ import annotations

import gymnasium as gym
import pandas as pd
import torch

from drivesim.evaluation import NO_SENSORS, EpisodeResult, write_tables
from drivesim.evaluation.rollout import ENDINGS, ending, followed_safely, run_episode

FALSE, TRUE = torch.tensor([False]), torch.tensor([True])


def test_the_first_flag_that_holds_names_the_ending():
    assert ending({"success": FALSE, "off_road": FALSE}) == "timeout"
    assert ending({"collision_vehicle": TRUE, "off_road": TRUE}) == "collision"
    assert ending({"collision_static": FALSE, "off_road": FALSE, "off_route": TRUE}) == "off_route"
    assert ending({"lead_lost": TRUE}) == "lead_lost" and ending({"blocked": TRUE}) == "blocked"
    assert ending({"success": TRUE}) == "success"


def test_steering_hard_left_ends_the_episode_off_the_road_or_route():
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0, sensors=NO_SENSORS,
                   max_episode_steps=400)
    try:
        result = run_episode(env, lambda obs, e: torch.tensor([[-1.0, 0.6]]), seed=0)
    finally:
        env.close()
    assert result.ended_by in ("off_road", "off_route", "collision"), result
    assert result.steps < 400


def _episode(start: int, ended_by: str) -> EpisodeResult:
    return EpisodeResult(town="Town01", start=start, seed=0, episode_return=1.0, steps=10, route_completion=0.5,
                         driving_score=0.5, collisions_vehicle=0, collisions_static=0, lane_invasions=0,
                         off_road=ended_by == "off_road", success=ended_by == "success", ended_by=ended_by)


def test_the_endings_are_shares_per_cell_and_in_the_summary(tmp_path):
    results = {"bc": [_episode(1, "off_route"), _episode(1, "off_road"), _episode(1, "off_route"),
                      _episode(2, "success")]}
    md, csv = write_tables(results, ["Town01"], [1, 2], tmp_path / "t")
    cells = pd.read_csv(csv)
    assert [f"ended_{n}" for n in ENDINGS] == [c for c in cells.columns if c.startswith("ended_")]
    assert cells.ended_off_route.round(3).tolist() == [0.667, 0.0]
    assert cells.ended_success.tolist() == [0.0, 1.0]
    assert "| off route 50%, success 25%, off road 25% |" in md.read_text().splitlines()[-1]


def test_follow_succeeds_only_when_the_lead_is_kept_to_the_end_without_a_collision():
    """Standing still collides with nothing but loses the lead: that is a failure, not "collision-free"."""
    env = gym.make("DriveSim-Follow-v0", town="Town01", start=1, sensors=NO_SENSORS, max_episode_steps=400)
    try:
        result = run_episode(env, lambda obs, e: torch.tensor([[0.0, -1.0]]), seed=0)
    finally:
        env.close()
    assert result.ended_by == "lead_lost" and result.collision_free and result.steps < 400
    assert result.extra["followed_safely"] == 0.0
    kept = _episode(1, "timeout")
    assert followed_safely(kept) and not followed_safely(_episode(1, "lead_lost"))
    assert not followed_safely(_episode(1, "off_road")) and followed_safely(_episode(1, "success"))
    crashed = _episode(1, "collision")
    crashed.collisions_vehicle = 1
    assert not followed_safely(crashed)


def test_a_cells_share_of_steps_weights_its_episodes_by_their_steps(tmp_path):
    long, short = _episode(1, "timeout"), _episode(1, "lead_lost")
    long.steps, short.steps = 90, 10
    long.extra, short.extra = {"safe_band_fraction": 0.0, "followed_safely": 1.0}, \
        {"safe_band_fraction": 1.0, "followed_safely": 0.0}
    _, csv = write_tables({"bc": [long, short]}, ["Town01"], [1], tmp_path / "t")
    cell = pd.read_csv(csv).iloc[0]
    assert cell.safe_band_fraction == 0.1 and cell.steps == 100 and cell.followed_safely == 0.5
