"""drivesim-render video: episodes of any policy as MP4s, the chase view beside the sensors.

    drivesim-render video --policy expert --env-id DriveSim-Navigate-v0 --towns Town03 --starts random
    drivesim-render video --policy runs/lanekeep_cmd_cpu --towns Town01 Town02 --starts 3 --out videos
    drivesim-render video --policy bc.pt world.weather.enabled=true world.weather.time_of_day_h=19
    drivesim-render video --policy bc.pt --suite dev --routes dev-001 --seeds 0 1 --sheet 8

One episode per town, start and seed, each written to ``--out`` as
``<task>_<town>_start<k>_seed<s>.mp4``. Positional ``key=value`` items are dotted ``gym.make``
kwargs (values read as YAML), laid over the policy's own sensors.

``--suite NAME`` drives a benchmark suite's routes instead (``--routes``, default all), each
exactly as ``drivesim-eval --suite`` drives it (its town, weather, traffic, route and step
limit; ``--seeds`` are traffic seeds, default the suite's first): ``<suite>_<route>_seed<s>.mp4``,
and the episode's ending, to see where and how a policy failed. ``--sheet K`` also writes
``<name>.png``, K frames of the episode evenly spaced up to its last, in one image.

Each frame: the chase camera on the left; on the right the policy's sensors, top to bottom:
RGB, depth (turbo colour map, 0-100 m), the semantic classes (when on) and the LiDAR from
above (ego frame, colour = height); a line of text with the step, speed, route completion,
the traffic light and the infractions so far. A checkpoint or BC file drives with the sensors
it was trained with; ``expert`` and ``random`` with the env's default sensors plus the
semantic camera (``sensors.*`` items change them).
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drivesim.cli.output_paths import require_writable
from drivesim.cli.program import program_parser, start_or_random
from scenes.configtools import deep_update, parse_overrides

PANEL = 192  # px, the side of each sensor panel
LIGHT = {-1: "-", 0: "green", 1: "amber", 2: "red"}


def _parse(argv: list[str]) -> argparse.Namespace:
    p = program_parser("drivesim-render video", __doc__)
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                   help="a gym.make kwarg, dotted (e.g. world.weather.enabled=true sensors.semantic=false)")
    p.add_argument("--policy", default="expert", help="expert, random, a checkpoint file or run dir, a BC file")
    p.add_argument("--env-id", default=None, help="the task (default DriveSim-LaneKeep-v0)")
    p.add_argument("--towns", nargs="+", default=None, help="the towns (default Town01)")
    p.add_argument("--starts", nargs="+", type=start_or_random, default=None,
                   help="1-4 or random (Navigate: random draws a route; default 1)")
    p.add_argument("--seeds", nargs="+", type=int, default=None,
                   help="the episodes' traffic seeds (default 0; with --suite its first)")
    p.add_argument("--max-episode-steps", dest="max_steps", type=int, default=None,
                   help="the episode's step limit (default 3000; a suite fixes its own)")
    p.add_argument("--suite", default=None, help="a benchmark suite (shipped name or YAML): drive its routes")
    p.add_argument("--routes", nargs="+", default=None, help="with --suite: these route ids (default all)")
    p.add_argument("--sheet", type=int, default=0, metavar="K",
                   help="also a PNG of K frames evenly spaced up to the last (default none)")
    p.add_argument("--out", type=Path, default=Path("outputs/videos"), help="output folder (default outputs/videos)")
    args = p.parse_args(argv)
    if args.max_steps is not None and args.max_steps < 1:
        p.error("--max-episode-steps must be >= 1")
    if args.sheet < 0:
        p.error(f"--sheet must be >= 0, got {args.sheet}")
    if args.suite is None and args.routes:
        p.error("--routes needs --suite")
    fixed = {"--env-id": args.env_id, "--towns": args.towns, "--starts": args.starts,
             "--max-episode-steps": args.max_steps}
    clash = [flag for flag, value in fixed.items() if value is not None]
    if args.suite is not None and clash:
        p.error(f"{clash[0]}: a suite fixes its routes and step limit; leave it out with --suite")
    args.env_id, args.towns = args.env_id or "DriveSim-LaneKeep-v0", args.towns or ["Town01"]
    args.starts, args.max_steps = args.starts or [1], args.max_steps or 3000
    try:
        args.kwargs = parse_overrides(args.overrides)
    except ValueError as e:
        p.error(f"KEY=VALUE: {e}")
    return args


def video_name(env_id: str, town: str, start: int | str, seed: int) -> str:
    """``LaneKeep_Town01_start1_seed0.mp4``: the task, town, start and seed of one episode."""
    task = env_id.removeprefix("DriveSim-").rsplit("-v", 1)[0]
    return f"{task}_{town.replace(':', '_').replace('/', '_')}_start{start}_seed{seed}.mp4"


def _panel(img: np.ndarray) -> np.ndarray:
    import cv2

    return cv2.resize(img, (PANEL, PANEL), interpolation=cv2.INTER_NEAREST)


def sensor_panels(obs: dict, far: float = 100.0) -> list[np.ndarray]:
    """RGB, depth, semantic and LiDAR-from-above images (uint8, PANEL x PANEL) of env 0's observation."""
    import cv2

    from drivesim.sensors.semantic import colourise

    panels = []
    if "rgb" in obs:
        panels.append(_panel(obs["rgb"][0].cpu().numpy()[..., :3].astype(np.uint8)))
    if "depth" in obs:
        depth = obs["depth"][0].cpu().numpy().reshape(obs["depth"].shape[-2:]) if obs["depth"].dim() > 3 \
            else obs["depth"][0].cpu().numpy()
        scaled = (np.clip(np.nan_to_num(depth, nan=far, posinf=far) / far, 0, 1) * 255).astype(np.uint8)
        panels.append(_panel(cv2.applyColorMap(scaled, cv2.COLORMAP_TURBO)[..., ::-1]))
    if "semantic" in obs:
        panels.append(_panel(colourise(obs["semantic"][0].cpu().numpy())))
    if "lidar" in obs:
        pts = obs["lidar"][0].cpu().numpy().reshape(-1, obs["lidar"].shape[-1])[:, :3]
        img = np.zeros((PANEL, PANEL, 3), dtype=np.uint8)
        scale = PANEL / 100.0  # 50 m each way
        u = (PANEL / 2 - pts[:, 1] * scale).astype(int)
        v = (PANEL / 2 - pts[:, 0] * scale).astype(int)
        keep = (u >= 0) & (u < PANEL) & (v >= 0) & (v < PANEL) & np.isfinite(pts).all(1)
        z = (np.clip((pts[keep, 2] + 2.0) / 6.0, 0, 1) * 255).astype(np.uint8)
        img[v[keep], u[keep]] = cv2.applyColorMap(z[:, None], cv2.COLORMAP_VIRIDIS)[:, 0, ::-1]
        cv2.arrowedLine(img, (PANEL // 2, PANEL // 2 + 6), (PANEL // 2, PANEL // 2 - 8), (255, 60, 60), 2)
        panels.append(img)
    return panels


def compose(chase: np.ndarray, panels: list[np.ndarray], caption: str) -> np.ndarray:
    """The chase frame with the panels in one or two columns to its right and the caption below."""
    import cv2

    h = chase.shape[0]
    per_column = max(1, h // PANEL)
    columns = [panels[i:i + per_column] for i in range(0, len(panels), per_column)]
    parts = [chase]
    for col in columns:
        stack = np.concatenate(col, 0)
        parts.append(np.pad(stack, ((0, h - stack.shape[0]), (0, 0), (0, 0))))
    frame = np.concatenate(parts, 1)
    frame = np.pad(frame, ((0, 28), (0, 0), (0, 0)))
    cv2.putText(frame, caption, (8, h + 19), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return frame


def _caption(step: int, info: dict) -> str:
    f = lambda key, default=0.0: float(info[key].reshape(-1)[0]) if key in info else default  # noqa: E731
    text = f"step {step}  {f('speed'):.1f} m/s  route {f('route_completion'):.0%}"
    if "traffic_light" in info:
        text += f"  light {LIGHT[int(f('traffic_light', -1))]}"
    hits = int(f("num_collisions_vehicle") + f("num_collisions_static") + f("num_collisions_pedestrian"))
    return text + f"  collisions {hits}  red lights {int(f('num_red_lights'))}  score {f('driving_score'):.2f}"


@dataclass
class Episode:
    """What one video drives: ``gym.make`` kwargs, the reset's seed and options, and its file name."""

    env_id: str
    kwargs: dict
    seed: int
    options: dict | None
    name: str


def episodes(args: argparse.Namespace, kwargs: dict) -> list[Episode]:
    """The episodes ``args`` ask for: a grid of towns × starts × seeds, or a suite's routes × seeds
    (``ValueError`` naming a bad suite or route id)."""
    if args.suite is None:
        return [Episode(args.env_id, {"town": town, "start": start, **kwargs, "max_episode_steps": args.max_steps},
                        seed, None, video_name(args.env_id, town, start, seed))
                for town in args.towns for start in args.starts for seed in (args.seeds or [0])]
    from drivesim.evaluation.suite import ENV_ID, load_suite, verify_routes

    suite = load_suite(args.suite)
    verify_routes(suite)
    ids = [r.id for r in suite.routes]
    unknown = [r for r in args.routes or [] if r not in ids]
    if unknown:
        raise ValueError(f"--routes: {unknown[0]!r} is not a route of suite {suite.label}")
    return [Episode(ENV_ID, deep_update(suite.env_kwargs(suite.route(rid)), kwargs), seed,
                    suite.reset_options(suite.route(rid)), f"{suite.name}_{rid}_seed{seed}.mp4")
            for rid in (args.routes or ids) for seed in (args.seeds or suite.traffic_seeds[:1])]


def main(argv: list[str] | None = None) -> int:
    args = _parse(sys.argv[2:] if argv is None else argv)
    require_writable("drivesim-render video", "--out", args.out)
    import drivesim  # noqa: F401  (registers the envs)
    from policies.evaluation import resolve_policy
    from policies.rl.checkpoint import CheckpointError

    try:
        spec = resolve_policy(args.policy)
    except (CheckpointError, ValueError, OSError) as e:
        print(f"drivesim-render video: error: --policy: {e}", file=sys.stderr)
        return 2
    base: dict[str, Any] = {"sensors": spec.env_kwargs.get("sensors") or {}}
    if args.policy in ("expert", "random"):
        base["sensors"] = {"semantic": True}
    try:
        todo = episodes(args, deep_update(base, args.kwargs))
    except ValueError as e:
        print(f"drivesim-render video: error: {e}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for episode in todo:
        code = _record(spec, episode, args.out, args.sheet)
        if code:
            return code
    return 0


def _record(spec: Any, episode: Episode, out: Path, sheet: int) -> int:
    """One episode to ``out`` (and its contact sheet); 2 when the env refuses its kwargs."""
    import gymnasium as gym
    import imageio.v2 as imageio
    import torch

    from drivesim.evaluation.rollout import ending

    try:
        env = gym.make(episode.env_id, **episode.kwargs, render_mode="rgb_array")
    except ValueError as e:
        print(f"drivesim-render video: error: {e}", file=sys.stderr)
        return 2
    if hasattr(spec.policy, "reset_episode"):  # as drivesim-eval's episodes start
        spec.policy.reset_episode(episode.seed)
    obs, info = env.reset(seed=episode.seed, options=episode.options)
    far = float(getattr(env.unwrapped.sensor_cfg.depth, "far", 100.0))
    frames = []
    with torch.no_grad():
        while True:
            obs, _, term, trunc, info = env.step(spec.policy(obs, env))
            chase = np.asarray(env.render()[0].cpu())[..., :3].astype(np.uint8)
            frames.append(compose(chase, sensor_panels(obs, min(far, 100.0)), _caption(len(frames) + 1, info)))
            if bool(term.reshape(-1)[0]) or bool(trunc.reshape(-1)[0]):
                break
    env.close()
    path = out / episode.name
    imageio.mimwrite(path, frames, fps=20, macro_block_size=1)
    if sheet:
        imageio.imwrite(path.with_suffix(".png"), contact_sheet(frames, sheet))
    print(f"drivesim-render video: {len(frames)} frames -> {path} (ended by {ending(info)}; "
          f"{_caption(len(frames), info)})")
    return 0


def contact_sheet(frames: list[np.ndarray], k: int, columns: int = 4) -> np.ndarray:
    """``k`` frames evenly spaced from the first to the last (the ending), half size, in rows."""
    import cv2

    picks = np.unique(np.linspace(0, len(frames) - 1, min(k, len(frames))).round().astype(int))
    small = [cv2.resize(frames[i], (frames[i].shape[1] // 2, frames[i].shape[0] // 2), interpolation=cv2.INTER_AREA)
             for i in picks]
    small += [np.zeros_like(small[0])] * (-len(small) % columns)
    rows = [np.concatenate(small[i:i + columns], 1) for i in range(0, len(small), columns)]
    return np.concatenate(rows, 0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
