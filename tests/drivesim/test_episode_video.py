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
