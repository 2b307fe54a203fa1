"""The README's pictures of the world: one junction of Town01 from the driver's seat at noon,
dusk, night and in fog, with its traffic light and walkers, and the same frame's semantic
classes. ``python -m tools.readme_pictures --out docs/junction_weather.png``."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

WEATHERS = {"noon": {"enabled": True, "time_of_day_h": 12.0}, "dusk (17.5 h)": {"enabled": True, "time_of_day_h": 17.5},
            "night (23 h)": {"enabled": True, "time_of_day_h": 23.0},
            "fog (40 m)": {"enabled": True, "fog_visibility_m": 40.0}}


def junction_frames(width: int = 320, height: int = 240) -> list[tuple[str, np.ndarray]]:
    """(caption, RGB) per weather and the semantic picture, 14 m before a signalised junction."""
    import gymnasium as gym
    import torch

    import drivesim  # noqa: F401
    from drivesim.sensors.semantic import colourise

    frames = []
    for name, weather in WEATHERS.items():
        env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=2.0,
                       world={"weather": weather, "traffic_lights": {"enabled": True, "random_offsets": False},
                              "pedestrians": {"enabled": True, "count": 24}},
                       sensors={"rgb": {"width": width, "height": height}, "depth": {"width": width, "height": height},
                                "lidar": {"enabled": False},
                                "semantic": {"enabled": name == "noon", "width": width, "height": height}})
        env.reset(seed=1)
        u = env.unwrapped
        lane = u.town.lanes.lanes[u.lights.approaches[0].lanes[0]]
        xy, yaw = u.town.lanes.pose_at(lane.index, lane.length - 14.0)
        u.vehicle.reset(torch.arange(1), torch.tensor([xy]), torch.tensor([yaw]))
        for _ in range(60):  # the walkers spread out, the traffic moves
            obs, *_ = env.step(torch.tensor([[0.0, -1.0]]))
        frames.append((name, obs["rgb"][0].cpu().numpy()[..., :3].astype(np.uint8)))
        if "semantic" in obs:
            frames.append(("semantic classes (noon)", colourise(obs["semantic"][0].cpu().numpy())))
        env.close()
    return frames


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.readme_pictures", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("docs/junction_weather.png"))
    args = p.parse_args(argv)
    import cv2
    import imageio.v2 as imageio

    tiles = []
    for caption, img in junction_frames():
        img = np.ascontiguousarray(img)
        cv2.putText(img, caption, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(img)
    while len(tiles) % 3:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.concatenate(tiles[i:i + 3], 1) for i in range(0, len(tiles), 3)]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(args.out, np.concatenate(rows, 0))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
