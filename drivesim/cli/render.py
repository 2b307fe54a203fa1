"""drivesim-render: offline pictures of a town.

Writes a top-down map (lanes, junctions, starts, routes) and, from each chosen start, the
forward camera's RGB and a colour-mapped depth image with its range in the legend.

    drivesim-render --towns Town01                   # map + all four starts
    drivesim-render --towns random:42 --starts 2     # a random town, one start
    drivesim-render --towns Town01 Town02 my_town.yaml --out pics
    drivesim-render --towns Town01 --starts 1 --sensors   # + the env's RGB / depth / LiDAR (PNG, PLY)
    drivesim-render dataset --out data/lk      # expert episodes with the sensors
    drivesim-render video --policy expert --out videos
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from drivesim.cli.output_paths import require_writable
from drivesim.cli.program import dispatch, lazy_main, program_parser, start_point


def _parse(argv: list[str] | None) -> argparse.Namespace:
    p = program_parser("drivesim-render", __doc__, {name: line for name, (line, _) in SUBCOMMANDS.items()},
                       usage="drivesim-render [{dataset,video,routes}] [options]")
    p.add_argument("--towns", nargs="+", default=["Town01"],
                   help="presets (Town01..Town04), 'random:SEED' or TownSpec .yaml files (default Town01)")
    p.add_argument("--starts", nargs="+", type=start_point, default=[1, 2, 3, 4], help="start points 1-4 (default all)")
    p.add_argument("--out", default="outputs/render", help="output folder (a sub-folder per town is made)")
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=320)
    p.add_argument("--fov", type=float, default=90.0, help="vertical field of view in degrees")
    p.add_argument("--camera-height", type=float, default=1.6, help="camera height above the road in metres")
    p.add_argument("--max-depth", type=float, default=100.0, help="upper end of the depth colour map in metres")
    p.add_argument("--no-map", action="store_true", help="skip the top-down map")
    p.add_argument("--sensors", action="store_true",
                   help="also write what the env's sensors see from each start: RGB, depth, LiDAR (PNG + PLY)")
    args = p.parse_args(argv)
    for key in ("width", "height"):
        if getattr(args, key) <= 0:
            p.error(f"--{key} must be positive")
    if not 0 < args.fov < 180:
        p.error("--fov must be in (0, 180) degrees")
    return args


def save_depth_png(depth: np.ndarray, path: Path, max_depth: float, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = np.where(np.isfinite(depth), depth, np.nan)
    fig, ax = plt.subplots(figsize=(5.2, 4.4))
    cmap = plt.get_cmap("turbo").copy()
    cmap.set_bad("black")
    im = ax.imshow(shown, cmap=cmap, vmin=0.0, vmax=max_depth)
    finite = depth[np.isfinite(depth)]
    rng = f"{finite.min():.1f}-{finite.max():.1f} m" if finite.size else "no hits"
    ax.set_title(f"{title}\ndepth {rng} (black: no hit)", fontsize=9)
    ax.axis("off")
    fig.colorbar(im, ax=ax, label="depth [m]", fraction=0.046, pad=0.04)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)


def world_marks(town) -> dict:
    """The map's marks for the switchable world: signal heads and zebra crossings (drawn whether
    or not an env turns them on)."""
    from drivesim.world.pedestrians import PedestrianConfig, Pedestrians
    from drivesim.world.traffic_lights import TrafficLightConfig, signal_approaches

    _, approaches = signal_approaches(town, TrafficLightConfig(enabled=True))
    heads = np.array([a.head_xy for a in approaches]).reshape(-1, 2)
    crossings = np.array([r.frame(r.crossing)[0] for r in Pedestrians(town, PedestrianConfig(enabled=True)).roads])
    return {"signal heads (world.traffic_lights)": (heads, "#ff4040", "s"),
            "zebra crossings (world.pedestrians)": (crossings.reshape(-1, 2), "#ffffff", "D")}


def render_sensors(town: str, start: int, prefix: Path) -> list[Path]:
    """Reset DriveSim-LaneKeep-v0 at ``start`` and write its default sensor suite's observation and
    the radar's and the semantic camera's: ``_rgb.png``, ``_depth.png``, ``_semantic.png`` (the
    class palette), ``_lidar.ply`` (open3d, ego frame) and ``_overview.png`` (the LiDAR from above
    with the radar's detections coloured by velocity)."""
    import gymnasium as gym
    import imageio.v2 as imageio
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import open3d as o3d
    import torch

    import drivesim  # noqa: F401

    from drivesim.sensors.semantic import colourise

    env = gym.make("DriveSim-LaneKeep-v0", town=town, start=start, sensors={"radar": True, "semantic": True})
    obs, _ = env.reset(seed=0)
    for _ in range(10):  # moving, so that the radar's velocities show
        obs, *_ = env.step(torch.tensor([[0.0, 0.6]]))
    rgb = obs["rgb"][0].cpu().numpy()
    depth = obs["depth"][0].cpu().numpy()
    semantic = colourise(obs["semantic"][0].cpu().numpy())
    pts = obs["lidar"][0].cpu().numpy()
    radar = obs["radar"][0].cpu().numpy()
    radar = radar[radar[:, 0] > 0]
    cfg = env.unwrapped.sensor_cfg
    far, radar_mount = cfg.depth.far, cfg.radar.mount_xyz
    env.close()
    paths = [Path(f"{prefix}_rgb.png"), Path(f"{prefix}_depth.png"), Path(f"{prefix}_lidar.ply"),
             Path(f"{prefix}_overview.png"), Path(f"{prefix}_semantic.png")]
    imageio.imwrite(paths[0], rgb)
    imageio.imwrite(paths[4], semantic)
    save_depth_png(np.where(depth >= far, np.inf, depth), paths[1], 100.0, f"{town} Start {start} (env depth)")
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts.astype(np.float64)))
    o3d.io.write_point_cloud(str(paths[2]), cloud)
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.8))
    ax[0].imshow(rgb)
    ax[0].set_title(f"RGB {rgb.shape[1]}x{rgb.shape[0]}")
    im = ax[1].imshow(np.where(depth >= far, np.nan, depth), cmap="turbo", vmin=0, vmax=100)
    ax[1].set_title("depth [m]")
    fig.colorbar(im, ax=ax[1], fraction=0.046)
    for a in ax[:2]:
        a.axis("off")
    sc = ax[2].scatter(pts[:, 0], pts[:, 1], c=pts[:, 2], s=1.5, cmap="viridis", vmin=-1.8, vmax=4.0)
    r, az, alt = radar[:, 0], radar[:, 1], radar[:, 2]
    rx, ry = radar_mount[0] + r * np.cos(alt) * np.cos(az), radar_mount[1] + r * np.cos(alt) * np.sin(az)
    rs = ax[2].scatter(rx, ry, c=radar[:, 3], s=28, marker="x", cmap="coolwarm", vmin=-10, vmax=10)
    fig.colorbar(rs, ax=ax[2], fraction=0.046, label="radar radial velocity [m/s]")
    ax[2].plot([0], [0], marker=">", color="red", ms=10)
    ax[2].set_aspect("equal")
    ax[2].set_xlim(-50, 50)
    ax[2].set_ylim(-50, 50)
    ax[2].set_title(f"LiDAR {len(pts)} points (colour = z [m]), radar {len(radar)} detections (x),\n"
                    "ego frame (x fwd, y left)")
    fig.colorbar(sc, ax=ax[2], fraction=0.046)
    fig.tight_layout()
    fig.savefig(paths[3], dpi=90)
    plt.close(fig)
    return paths


#: sub-command -> (what it writes, its main)
SUBCOMMANDS = {
    "dataset": ("expert (or DAgger) episodes with the sensors, for BC", lazy_main("drivesim.cli.dataset")),
    "video": ("an episode as MP4: a chase view beside the sensors", lazy_main("drivesim.cli.episode_video")),
    "routes": ("each start's route: its length, junction commands and where they lie",
               lazy_main("drivesim.cli.route_table")),
}


def main(argv: list[str] | None = None) -> int:
    return dispatch("drivesim-render", __doc__, sys.argv[1:] if argv is None else argv, SUBCOMMANDS, _render)


def _render(argv: list[str]) -> int:
    args = _parse(argv)
    require_writable("drivesim-render", "--out", args.out)
    from scenes import load_town

    t0 = time.time()
    towns = []
    for name in args.towns:  # every town is checked before any picture is drawn
        try:
            towns.append((name, load_town(name)))
        except (ValueError, OSError) as exc:
            print(f"drivesim-render: error: --towns: {exc}", file=sys.stderr)
            return 2
    print(f"[render] {len(towns)} town(s) built in {time.time() - t0:.1f} s")
    for name, town in towns:
        _render_town(name, town, args)
    print(f"[render] done in {time.time() - t0:.1f} s; pictures in {os.path.abspath(Path(args.out))}")
    return 0


def _render_town(name: str, town, args: argparse.Namespace) -> None:
    """The map and each start's pictures of one town, in its own sub-folder of ``--out``."""
    import imageio.v2 as imageio

    from drivesim.offline import OfflineRenderer
    from scenes.topdown import draw_map

    out = Path(args.out) / town.name.replace(":", "_")
    out.mkdir(parents=True, exist_ok=True)
    tris = sum(town.triangle_counts().values())
    print(f"[render] {town.name}: {len(town.lanes)} lanes, {len(town.obstacles)} obstacles, {tris} triangles "
          f"in {len(town.meshes)} meshes")
    if not args.no_map:
        print(f"[render] map -> {draw_map(town, out / 'map.png', marks=world_marks(town))}")
    renderer = OfflineRenderer(town, args.width, args.height, args.fov)
    for i, k in enumerate(args.starts, 1):
        start = town.start(k)
        frame = renderer.render(start.position, start.yaw, height=args.camera_height)
        tag = f"start{k}"
        imageio.imwrite(out / f"{tag}_rgb.png", frame.rgb)
        save_depth_png(frame.depth, out / f"{tag}_depth.png", args.max_depth, f"{town.name} {start.name}")
        print(f"[render] {start.name} ({i}/{len(args.starts)}): {out / f'{tag}_rgb.png'}, {out / f'{tag}_depth.png'}")
    if args.sensors:
        for i, k in enumerate(args.starts, 1):
            paths = render_sensors(name, k, out / f"start{k}_sensors")
            print(f"[render] sensors from Start {k} ({i}/{len(args.starts)}): {', '.join(str(p) for p in paths)}")


if __name__ == "__main__":
    sys.exit(main())
