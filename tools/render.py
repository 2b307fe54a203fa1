"""drivesim-render: offline pictures of a town.

Writes a top-down map (lanes, junctions, starts, routes) and, from each chosen start, the
forward camera's RGB and a colour-mapped depth image with its range in the legend.

    drivesim-render --town Town01                 # map + all four starts
    drivesim-render --town random:42 --start 2    # a random town, one start
    drivesim-render --town my_town.yaml --out pics
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np


def _parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="drivesim-render", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--town", default="Town01", help="preset (Town01..Town04), 'random:SEED' or a TownSpec .yaml")
    p.add_argument("--start", default="all", help="start point 1-4 or 'all' (default)")
    p.add_argument("--out", default="outputs/render", help="output folder (a sub-folder per town is made)")
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=320)
    p.add_argument("--fov", type=float, default=90.0, help="vertical field of view in degrees")
    p.add_argument("--camera-height", type=float, default=1.6, help="camera height above the road in metres")
    p.add_argument("--max-depth", type=float, default=100.0, help="upper end of the depth colour map in metres")
    p.add_argument("--no-map", action="store_true", help="skip the top-down map")
    args = p.parse_args(argv)
    if args.start != "all":
        try:
            args.start = int(args.start)
        except ValueError:
            p.error(f"--start must be 1-4 or 'all', got {args.start!r}")
        if not 1 <= args.start <= 4:
            p.error(f"--start must be 1-4 or 'all', got {args.start}")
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


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    import imageio.v2 as imageio

    from drivesim.offline import OfflineRenderer
    from scenes import load_town
    from scenes.topdown import draw_map

    t0 = time.time()
    try:
        town = load_town(args.town)
    except (ValueError, OSError) as exc:
        print(f"drivesim-render: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out) / town.name.replace(":", "_")
    out.mkdir(parents=True, exist_ok=True)
    tris = sum(town.triangle_counts().values())
    print(f"[render] {town.name}: {len(town.lanes)} lanes, {len(town.obstacles)} obstacles, {tris} triangles "
          f"in {len(town.meshes)} meshes (built in {time.time() - t0:.1f} s)")
    written = []
    if not args.no_map:
        written.append(draw_map(town, out / "map.png"))
        print(f"[render] map -> {written[-1]}")
    starts = range(1, 5) if args.start == "all" else [args.start]
    renderer = OfflineRenderer(town, args.width, args.height, args.fov)
    for i, k in enumerate(starts, 1):
        start = town.start(k)
        frame = renderer.render(start.position, start.yaw, height=args.camera_height)
        tag = f"start{k}"
        imageio.imwrite(out / f"{tag}_rgb.png", frame.rgb)
        save_depth_png(frame.depth, out / f"{tag}_depth.png", args.max_depth, f"{town.name} {start.name}")
        written += [out / f"{tag}_rgb.png", out / f"{tag}_depth.png"]
        print(f"[render] {start.name} ({i}/{len(starts)}): {written[-2]}, {written[-1]}")
    print(f"[render] done in {time.time() - t0:.1f} s; pictures in {os.path.abspath(out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
