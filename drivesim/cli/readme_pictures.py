"""The README's pictures of the world: one junction of Town01 from the driver's seat at noon,
dusk, night and in fog, with its traffic light and walkers, and the same frame's semantic
classes and radar detections (drawn over the RGB, coloured by radial velocity).
``python -m drivesim.cli.readme_pictures --out docs`` (writes ``docs/junction_weather.png``)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from drivesim.cli.program import program_parser

#: the file it writes in --out (docs/sensors.md shows it)
PICTURE = "junction_weather.png"
WEATHERS = {"noon, shadows": {"enabled": True, "time_of_day_h": 12.0, "shadows": True},
            "dusk (17.5 h), shadows": {"enabled": True, "time_of_day_h": 17.5, "shadows": True},
            "night (23 h)": {"enabled": True, "time_of_day_h": 23.0},
            "fog (40 m)": {"enabled": True, "fog_visibility_m": 40.0}}


def radar_overlay(rgb: np.ndarray, detections: np.ndarray, rgb_cfg, radar_cfg) -> np.ndarray:
    """The radar's detections (N, 4: range, azimuth + left, altitude + up, radial velocity) as
    dots on the forward camera's picture: red closing in, blue receding, white standing still.
    Both mounts must look straight ahead (no roll, pitch or yaw), as they do by default."""
    import cv2

    from drivesim.sensors.radar import ALTITUDE, AZIMUTH, RANGE, VELOCITY

    if any(getattr(rgb_cfg, "mount_rpy_deg", (0.0,) * 3)) or any(getattr(radar_cfg, "mount_rpy_deg", (0.0,) * 3)):
        raise ValueError("radar_overlay: the camera and the radar must look straight ahead")

    img = np.ascontiguousarray(rgb.copy())
    h, w = img.shape[:2]
    f = (h / 2.0) / np.tan(np.radians(rgb_cfg.fov_deg) / 2.0)  # square pixels: one focal length
    hits = detections[detections[:, RANGE] > 0]
    r, az, el = hits[:, RANGE], hits[:, AZIMUTH], hits[:, ALTITUDE]
    point = np.asarray(radar_cfg.mount_xyz) + np.stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az),
                                                         r * np.sin(el)], 1)
    rel = point - np.asarray(rgb_cfg.mount_xyz)
    for (x, y, z), v in zip(rel, hits[:, VELOCITY]):
        if x <= 0.5:
            continue
        u, row = int(round(w / 2 - f * y / x)), int(round(h / 2 - f * z / x))
        k = float(np.clip(abs(v) / 10.0, 0.0, 1.0))  # full colour at 10 m/s
        pale = int(255 * (1 - k))
        colour = (255, pale, pale) if v < 0 else (pale, pale, 255)
        cv2.circle(img, (u, row), 2, colour, -1, cv2.LINE_AA)
    return img


def junction_frames(width: int = 320, height: int = 240) -> list[tuple[str, np.ndarray]]:
    """(caption, RGB) per weather, the semantic picture and the radar over the noon frame, 14 m
    before a signalised junction."""
    import gymnasium as gym
    import torch

    import drivesim  # noqa: F401
    from drivesim.sensors.semantic import colourise
    from drivesim.world.vehicle import SPEED

    frames = []
    for name, weather in WEATHERS.items():
        env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=2.0,
                       world={"weather": weather, "traffic_lights": {"enabled": True, "random_offsets": False},
                              "pedestrians": {"enabled": True, "count": 24}},
                       sensors={"rgb": {"width": width, "height": height}, "depth": {"width": width, "height": height},
                                "lidar": {"enabled": False},
                                "semantic": {"enabled": name.startswith("noon"), "width": width, "height": height},
                                "radar": {"enabled": name.startswith("noon"), "num_detections": 160,
                                          "horizontal_fov_deg": 60.0, "cols": 64, "rows": 12}})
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
        if "radar" in obs:  # at 10 m/s, so the standing world closes in and the traffic differs from it
            u.vehicle.state[:, SPEED] = 10.0
            obs, *_ = env.step(torch.tensor([[0.0, 0.0]]))
            cfg = u.sensor_cfg
            frames.append(("radar, ego at 10 m/s (red: closing)",
                           radar_overlay(obs["rgb"][0].cpu().numpy()[..., :3].astype(np.uint8),
                                         obs["radar"][0].cpu().numpy(), cfg.rgb, cfg.radar)))
        env.close()
    return frames


def main(argv: list[str] | None = None) -> int:
    p = program_parser("python -m drivesim.cli.readme_pictures", __doc__)
    p.add_argument("--out", type=Path, default=Path("docs"), help="output folder (default docs)")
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
    args.out.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(args.out / PICTURE, np.concatenate(rows, 0))
    print(f"wrote {args.out / PICTURE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
