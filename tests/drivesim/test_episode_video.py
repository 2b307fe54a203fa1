"""drivesim-render video: an episode as MP4, each frame the chase view beside the sensor panels."""
import json

import imageio.v2 as imageio
import pytest

from drivesim.cli.episode_video import PANEL
from drivesim.cli.render import main

SENSORS = {"rgb": {"width": 32, "height": 32}, "depth": {"width": 32, "height": 32},
           "lidar": {"num_points": 256, "channels": 8, "ring_width": 32, "ring_height": 8}, "semantic": True}


@pytest.mark.slow
def test_an_episode_video_has_a_frame_per_step_with_the_panels(tmp_path):
    assert main(["video", "--policy", "expert", "--max-episode-steps", "6", f"sensors={json.dumps(SENSORS)}",
                 "world.traffic_lights.enabled=true", "--seeds", "3", "--out", str(tmp_path)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["LaneKeep_Town01_start1_seed3.mp4"]
    frames = [f for f in imageio.get_reader(tmp_path / "LaneKeep_Town01_start1_seed3.mp4")]  # (list() asks its length: unknown for MP4)
    assert len(frames) == 6
    chase_w, chase_h = 512, 384  # the default chase camera
    assert frames[0].shape == (chase_h + 28, chase_w + 2 * PANEL, 3)  # four panels in two columns, a caption


def test_a_bad_video_argument_is_refused(capsys):
    with pytest.raises(SystemExit):
        main(["video", "--starts", "7"])
    assert "--starts: must be 1-4 or random, got '7'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["video", "world.weather"])
    assert "KEY=VALUE: world.weather: an override must look like" in capsys.readouterr().err


@pytest.mark.slow
def test_a_suite_route_is_driven_as_the_suite_evaluation_drives_it(tmp_path, capsys):
    from drivesim.evaluation.suite import load_suite
    from drivesim.evaluation.suite_run import read_episodes, run_suite, start_run
    from tests.drivesim.helpers import random_spec, tiny_suite, write_suite

    path = write_suite(tmp_path, tiny_suite())
    suite = load_suite(str(path))
    start_run(tmp_path / "run", suite, {"random": {"source": "random", "sha256": None}})
    run_suite(suite, {"random": "random"}, tmp_path / "run", random_spec)
    record = next(r for r in read_episodes(tmp_path / "run") if (r["route_id"], r["traffic_seed"]) == ("tiny-1", 1))
    out = tmp_path / "videos"
    assert main(["video", "--policy", "random", "--suite", str(path), "--routes", "tiny-1", "--seeds", "1",
                 "--sheet", "3", f"sensors={json.dumps(SENSORS)}", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["test_tiny-1_seed1.mp4", "test_tiny-1_seed1.png"]
    frames = [f for f in imageio.get_reader(out / "test_tiny-1_seed1.mp4")]
    assert len(frames) == record["steps"]  # the same episode, step for step
    assert f"ended by {record['ended_by']};" in capsys.readouterr().out
    sheet = imageio.imread(out / "test_tiny-1_seed1.png")
    assert sheet.shape == (frames[0].shape[0] // 2, 4 * (frames[0].shape[1] // 2), 3)  # 3 frames and a blank


def test_a_suite_video_refuses_what_the_suite_fixes_and_unknown_routes(capsys):
    with pytest.raises(SystemExit):
        main(["video", "--suite", "dev", "--towns", "Town01"])
    assert "--towns: a suite fixes its routes and step limit" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["video", "--routes", "dev-001"])
    assert "--routes needs --suite" in capsys.readouterr().err
    assert main(["video", "--suite", "dev", "--routes", "dev-999"]) == 2
    assert "--routes: 'dev-999' is not a route of suite dev@2" in capsys.readouterr().err
