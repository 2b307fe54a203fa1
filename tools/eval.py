"""drivesim-eval: policies × towns × start points -> the paper's table layout, as Markdown and CSV.

    drivesim-eval --policy expert random runs/lanekeep_cpu/checkpoints/model_00002000.pt \\
        --towns Town01 Town02 --starts 1 2 3 4 --out runs/eval --video

A policy is ``expert`` (the scripted driver), ``random``, a checkpoint file, or a run directory
(its newest checkpoint); ``name=spec`` sets the row label. Tables: cell = maximum episode reward
(paper Tables 7-8), then mean route completion, collision-free rate and driving score per cell.
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

BASELINES = ("expert", "random")


def _checkpoint_file(spec: str) -> Path:
    p = Path(spec)
    if p.is_dir():
        ckpts = sorted((p / "checkpoints").glob("model_*.pt")) or sorted(p.glob("model_*.pt"))
        if not ckpts:
            raise ValueError(f"policy: no checkpoints in {p}")
        return ckpts[-1]
    if not p.is_file():
        raise ValueError(f"policy: {spec!r} is not 'expert', 'random', a checkpoint file or a run directory")
    return p


def make_policy(spec: str, device: str = "cpu", seed: int = 0) -> tuple[Callable[[Any, Any], Any], dict[str, Any]]:
    """``(policy(obs, env) -> action, env kwargs the policy needs)`` for one policy spec."""
    import torch

    from drivesim.evaluation import NO_SENSORS, expert_policy, make_random_policy

    if spec == "expert":
        return expert_policy, {"sensors": NO_SENSORS}
    if spec == "random":
        return make_random_policy(seed), {"sensors": NO_SENSORS}
    from policies.rl.runner import load_inference_policy

    act, payload = load_inference_policy(_checkpoint_file(spec), device)
    env_cfg = dict(payload.get("env_cfg", {}))
    needs = {"sensors": env_cfg["sensors"]} if "sensors" in env_cfg else {}

    def policy(obs: Mapping[str, Any], env: Any) -> Any:
        with torch.no_grad():
            batch = {k: v.to(device) for k, v in obs.items()}
            return act(batch).to(env.unwrapped.device)

    return policy, needs


class _Recorder:
    """Wraps a policy to keep the chase-camera frames of the first episode of each cell."""

    def __init__(self, policy: Callable, out_dir: Path, label: str) -> None:
        self.policy, self.out_dir, self.label = policy, out_dir, label
        self.frames: list[np.ndarray] = []
        self.recording = False
        self.env = None

    def __call__(self, obs: Any, env: Any) -> Any:
        if env is not self.env:  # evaluate_grid makes one env per cell: record its first episode
            self.env, self.frames, self.recording = env, [], True
        if self.recording:
            frame = env.render()
            self.frames.append(np.asarray(frame.cpu() if hasattr(frame, "cpu") else frame)[0])
        return self.policy(obs, env)

    def episode_done(self, town: str, start: int) -> Path | None:
        if not self.recording or not self.frames:
            return None
        import imageio.v2 as imageio

        self.recording = False
        path = self.out_dir / f"{self.label}_{town}_start{start}.mp4"
        path.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimwrite(path, self.frames, fps=20, macro_block_size=1)
        self.frames = []
        return path


def evaluate_policies(policies: list[tuple[str, str]], env_id: str, towns: list[str], starts: list[Any],
                      episodes: int, env_kwargs: Mapping[str, Any] | None = None, device: str = "cpu",
                      seed: int = 0, video_dir: Path | None = None, progress: bool = True) -> dict[str, list[Any]]:
    """Run every (label, spec) policy over the grid; ``{label: [EpisodeResult, ...]}``."""
    from tqdm import tqdm

    import drivesim  # noqa: F401
    from drivesim.evaluation import evaluate_grid

    results: dict[str, list[Any]] = {}
    total = len(policies) * len(towns) * len(starts) * episodes
    bar = tqdm(total=total, unit="ep", desc="eval", disable=not progress, dynamic_ncols=True)
    for label, spec in policies:
        policy, needs = make_policy(spec, device, seed)
        kwargs = {**dict(env_kwargs or {}), **needs}
        recorder = None
        if video_dir is not None:
            recorder = _Recorder(policy, video_dir, label)
            kwargs["render_mode"] = "rgb_array"
            policy = recorder

        def on_episode(r: Any, label: str = label, recorder: _Recorder | None = recorder) -> None:
            bar.set_postfix({"policy": label, "town": r.town, "start": r.start, "rc": f"{r.route_completion:.0%}"})
            bar.update(1)
            if recorder is not None:
                recorder.episode_done(r.town, r.start)

        done: list[Any] = []

        def keep(r: Any, on_episode: Callable = on_episode, done: list[Any] = done) -> None:
            done.append(r)
            on_episode(r)

        try:
            evaluate_grid(env_id, towns, starts, policy, episodes, seed, kwargs, progress=keep)
        except Exception as e:  # one broken policy must not lose the others' results
            if isinstance(e, ValueError) and not done:
                raise
            print(f"drivesim-eval: policy {label!r} failed after {len(done)} episodes: {type(e).__name__}: {e}",
                  file=sys.stderr)
        if done:
            results[label] = done
    bar.close()
    return results


def cell_rows(results: Mapping[str, list[Any]], towns: list[str], starts: list[Any]) -> list[dict[str, Any]]:
    rows = []
    for label, res in results.items():
        for town in towns:
            for s in sorted({r.start for r in res if r.town == town}):
                rs = [r for r in res if r.town == town and r.start == s]
                rows.append({"policy": label, "town": town, "start": s, "episodes": len(rs),
                             "max_return": max(r.episode_return for r in rs),
                             "mean_return": float(np.mean([r.episode_return for r in rs])),
                             "route_completion": float(np.mean([r.route_completion for r in rs])),
                             "collision_free": float(np.mean([r.collision_free for r in rs])),
                             "driving_score": float(np.mean([r.driving_score for r in rs])),
                             "success": float(np.mean([r.success for r in rs])),
                             "collisions_vehicle": float(np.mean([r.collisions_vehicle for r in rs])),
                             "collisions_static": float(np.mean([r.collisions_static for r in rs])),
                             "lane_invasions": float(np.mean([r.lane_invasions for r in rs]))})
    return rows


def write_tables(results: Mapping[str, list[Any]], towns: list[str], starts: list[Any], out: Path) -> tuple[Path, Path]:
    """``<out>.md`` (the paper's layout + metric tables + summary) and ``<out>.csv`` (one row per cell)."""
    from drivesim.evaluation import grid_table, summary_table

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    grid_starts = sorted({r.start for res in results.values() for r in res}) or list(starts)
    parts = ["## Maximum episode reward (rows = towns, columns = start points)",
             grid_table(dict(results), towns, grid_starts, "episode_return", "max"),
             "## Route completion (mean)", grid_table(dict(results), towns, grid_starts, "route_completion", "mean"),
             "## Collision-free rate", grid_table(dict(results), towns, grid_starts, "collision_free", "mean"),
             "## Driving score (mean)", grid_table(dict(results), towns, grid_starts, "driving_score", "mean"),
             "## Lane invasions per episode (mean)",
             grid_table(dict(results), towns, grid_starts, "lane_invasions", "mean"),
             "## Summary", summary_table(dict(results))]
    md = out.with_suffix(".md")
    md.write_text("\n\n".join(parts) + "\n")
    rows = cell_rows(results, towns, starts)
    path_csv = out.with_suffix(".csv")
    with open(path_csv, "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]) if rows else ["policy"])
        w.writeheader()
        w.writerows(rows)
    return md, path_csv


def _start(value: str) -> Any:
    if value == "random":
        return value
    v = int(value)
    if not 1 <= v <= 4:
        raise argparse.ArgumentTypeError(f"start must be 1-4 or random, got {value}")
    return v


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="drivesim-eval", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("--policy", nargs="+", default=["expert", "random"],
                   help="expert, random, checkpoint file or run dir; label=spec to name a row")
    p.add_argument("--env-id", default="DriveSim-LaneKeep-v0")
    p.add_argument("--towns", nargs="+", default=["Town01", "Town02"])
    p.add_argument("--starts", nargs="+", type=_start, default=[1, 2, 3, 4])
    p.add_argument("--episodes", type=int, default=1, help="episodes per cell (seeds seed..seed+n-1)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-episode-steps", type=int, default=None)
    p.add_argument("--traffic-density", type=float, default=None)
    p.add_argument("--device", default="cpu")
    p.add_argument("--out", default="eval/eval", help="output stem: writes <out>.md and <out>.csv")
    p.add_argument("--video", action="store_true", help="MP4 of the first episode of each cell (chase camera)")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error("--episodes must be >= 1")
    import torch

    torch.set_num_threads(1)
    policies = []
    for item in args.policy:
        label, spec = item.split("=", 1) if "=" in item and not Path(item).exists() else (None, item)
        if label is None:
            label = spec if spec in BASELINES else Path(spec).stem if Path(spec).is_file() else Path(spec).name
        policies.append((label, spec))
    env_kwargs: dict[str, Any] = {}
    if args.max_episode_steps:
        env_kwargs["max_episode_steps"] = args.max_episode_steps
    if args.traffic_density is not None:
        env_kwargs["traffic_density"] = args.traffic_density
    out = Path(args.out)
    try:
        results = evaluate_policies(policies, args.env_id, args.towns, args.starts, args.episodes, env_kwargs,
                                    args.device, args.seed, out.parent / "videos" if args.video else None,
                                    progress=not args.no_progress)
    except ValueError as e:
        print(f"drivesim-eval: {e}", file=sys.stderr)
        return 2
    md, path_csv = write_tables(results, args.towns, args.starts, out)
    print(md.read_text())
    print(f"tables: {md}, {path_csv}" + (f"\nvideos: {out.parent / 'videos'}" if args.video else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
