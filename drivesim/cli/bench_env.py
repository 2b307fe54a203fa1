"""Benchmark env steps/s, split into sensor rendering and everything else.

    drivesim-bench env --env-id DriveSim-Empty-v0 --steps 200 sensors.lidar.ring_width=192
    drivesim-bench env --env-id DriveSim-LaneKeep-v0 --compare sensors.semantic=true

Positional ``key=value`` items are dotted ``gym.make`` kwargs (values read as YAML); ``--compare``
items give a second env, the first one's kwargs with these laid over it.

"render" is the time inside the env spent in SAPIEN's renderer for the sensor cameras:
submitting the frame (``scene.update_render`` + each camera's ``take_picture``,
``env.timing["submit_s"]``) plus waiting for and reading back the pictures
(``env.timing["render_s"]``). "rest" is the remainder of ``env.step`` (dynamics, traffic,
metrics, LiDAR sampling, state vector, ManiSkill overhead). Frames are submitted as soon
as a step's poses are set and the env does its bookkeeping while they render, so part of
the rest overlaps rendering. Therefore a render-only frame of the same cameras (submit +
rasterise + read back, nothing else) is timed too, interleaved with the steps, and
"beyond render" = step − render-only frame is the step's cost over pure rendering.
Chase-camera frames are not part of a step and not measured. The render-only frame submits
every camera at once, the fastest way to render them; a step renders the LiDAR ring first
and the other cameras once its pictures are in (so that the LiDAR is sampled while they
render), and that ordering's cost counts as beyond rendering.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Sequence

import gymnasium as gym
import torch

from drivesim.cli.output_paths import require_writable
from drivesim.cli.program import program_parser
from scenes.configtools import deep_update, parse_overrides


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = program_parser("drivesim-bench env", __doc__)
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                   help="a gym.make kwarg, dotted (e.g. sensors.rgb.width=64 town=Town02)")
    p.add_argument("--env-id", default="DriveSim-Empty-v0", help="registered env id")
    p.add_argument("--num-envs", type=int, default=1)
    p.add_argument("--steps", type=int, default=200, help="timed steps")
    p.add_argument("--warmup", type=int, default=10, help="untimed steps first (shader compile, caches)")
    p.add_argument("--json", type=Path, metavar="FILE", help="also write the figures to this JSON file")
    p.add_argument("--compare", action="append", default=None, metavar="KEY=VALUE",
                   help="a kwarg of a second env (repeatable): both envs in one process, stepped in alternating "
                        "blocks, and the ratio of their steps/s (e.g. a world feature on against off)")
    return p.parse_args(argv)


def bench(env_id: str, kwargs: dict, num_envs: int, steps: int, warmup: int) -> dict:
    """Step a fresh env with a fixed mild action; return timing figures."""
    import drivesim.envs  # noqa: F401  registers the ids

    env = gym.make(env_id, num_envs=num_envs, **kwargs)
    base = env.unwrapped
    env.reset(seed=0)
    action = torch.tensor([[0.1, 0.3]]).expand(num_envs, 2)
    for _ in range(warmup):
        env.step(action)
    totals, renders, frames = [], [], []
    rig = base.sensor_rig
    has_sensors = bool(base._sensors)
    submits = []
    parts = ("lidar_s", "traffic_s", "metrics_s")
    part0 = {k: base.timing.get(k, 0.0) for k in parts}
    for _ in range(steps):
        r0, s0 = base.timing["render_s"], base.timing["submit_s"]
        t0 = time.perf_counter()
        env.step(action)
        totals.append(time.perf_counter() - t0)
        submits.append(base.timing["submit_s"] - s0)
        renders.append(base.timing["render_s"] - r0 + submits[-1])
        if has_sensors:
            t0 = time.perf_counter()
            rig.render_frame()
            frames.append(time.perf_counter() - t0)
    part_ms = {k[:-2]: 1000 * (base.timing.get(k, 0.0) - part0[k]) / steps for k in parts}
    env.close()
    frame = sum(frames) / max(1, len(frames))
    total, render = sum(totals), sum(renders)
    rests = sorted(t - r for t, r in zip(totals, renders))
    med = lambda xs: sorted(xs)[len(xs) // 2]  # noqa: E731  robust to other load on the machine
    return {
        "env_id": env_id,
        "num_envs": num_envs,
        "steps": steps,
        "steps_per_s": steps / total,
        "env_steps_per_s": steps * num_envs / total,
        "ms_per_step": 1000 * total / steps,
        "render_ms": 1000 * render / steps,
        "submit_ms": 1000 * sum(submits) / steps,
        "rest_ms": 1000 * (total - render) / steps,
        "rest_fraction": (total - render) / total,
        "rest_parts_ms": {**part_ms, "other": 1000 * (total - render) / steps - sum(part_ms.values())},
        "median_ms_per_step": 1000 * med(totals),
        "median_render_ms": 1000 * med(renders),
        "median_rest_ms": 1000 * rests[len(rests) // 2],
        "render_only_ms": 1000 * frame,
        "beyond_render_ms": 1000 * (total / steps - frame),
        "beyond_render_fraction": (total / steps - frame) / (total / steps),
        "median_render_only_ms": 1000 * med(frames) if frames else 0.0,
        # the same split from medians: robust to other load on the machine spiking a few steps
        "median_beyond_render_fraction": (med(totals) - med(frames)) / med(totals) if frames else 0.0,
        "torch_threads": torch.get_num_threads(),
    }


def compare(env_id: str, kwargs_a: dict, kwargs_b: dict, steps: int, warmup: int, block: int = 25) -> dict:
    """Two envs stepped side by side in one process, alternating ``block`` steps each, so that
    other load on the machine falls on both alike; medians of the per-step times."""
    import drivesim.envs  # noqa: F401  registers the ids

    envs = [gym.make(env_id, **kwargs_a), gym.make(env_id, **kwargs_b)]
    action = torch.tensor([[0.1, 0.3]])
    times: list[list[float]] = [[], []]
    for env in envs:
        env.reset(seed=0)
        for _ in range(warmup):
            env.step(action)
    done = 0
    while done < steps:
        for k, env in enumerate(envs):
            for _ in range(min(block, steps - done)):
                t0 = time.perf_counter()
                _, _, term, trunc, _ = env.step(action)
                times[k].append(time.perf_counter() - t0)
                if bool(term.any()) or bool(trunc.any()):
                    env.reset(seed=0)
        done += block
    for env in envs:
        env.close()
    med = [sorted(t)[len(t) // 2] for t in times]
    return {"env_id": env_id, "steps": steps, "a": kwargs_a, "b": kwargs_b, "median_ms_a": 1000 * med[0],
            "median_ms_b": 1000 * med[1], "steps_per_s_ratio_b_over_a": med[0] / med[1]}


def _kwargs(flag: str, items: list[str]) -> dict | None:
    """``items`` as nested gym.make kwargs, or None after saying on stderr which one is wrong."""
    try:
        return parse_overrides(items)
    except ValueError as err:
        print(f"drivesim-bench env: error: {flag}: {err}", file=sys.stderr)
        return None


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    kwargs = _kwargs("KEY=VALUE", args.overrides)
    other = _kwargs("--compare", args.compare) if args.compare is not None else {}
    if kwargs is None or other is None:
        return 2
    if args.json is not None:
        require_writable("drivesim-bench env", "--json", args.json.parent)
    if args.compare is not None:
        r = compare(args.env_id, kwargs, deep_update(kwargs, other), args.steps, args.warmup)
        print(f"{args.env_id}: median step {r['median_ms_a']:.2f} ms ({' '.join(args.overrides) or 'as given'}) vs "
              f"{r['median_ms_b']:.2f} ms (+ {' '.join(args.compare)}): steps/s ratio "
              f"{r['steps_per_s_ratio_b_over_a']:.3f}")
    else:
        r = bench(args.env_id, kwargs, args.num_envs, args.steps, args.warmup)
        _print_split(r)
    if args.json is not None:
        args.json.write_text(json.dumps(r, indent=1) + "\n")
    return 0


def _print_split(r: dict) -> None:
    print(f"{r['env_id']}  num_envs={r['num_envs']}  steps={r['steps']}  torch_threads={r['torch_threads']}")
    print(f"  {r['steps_per_s']:.1f} steps/s  ({r['ms_per_step']:.2f} ms/step)")
    print(f"  render {r['render_ms']:.2f} ms (submit {r['submit_ms']:.2f})  rest {r['rest_ms']:.2f} ms  "
          f"(rest = {100 * r['rest_fraction']:.1f} % of a step)")
    print("  rest: " + ", ".join(f"{k} {v:.2f} ms" for k, v in r["rest_parts_ms"].items()))
    print(f"  median step {r['median_ms_per_step']:.2f} ms: render {r['median_render_ms']:.2f} ms, "
          f"rest {r['median_rest_ms']:.2f} ms")
    print(f"  render-only frame {r['render_only_ms']:.2f} ms (median {r['median_render_only_ms']:.2f}); "
          f"step beyond rendering {r['beyond_render_ms']:.2f} ms = {100 * r['beyond_render_fraction']:.1f} % of a step "
          f"(from medians {100 * r['median_beyond_render_fraction']:.1f} %)")


if __name__ == "__main__":
    sys.exit(main())
