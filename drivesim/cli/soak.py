"""drivesim-bench soak: endurance and fault figures (memory, descriptors, step time, gridlock, kills).

    drivesim-bench soak env       # 10,000 LaneKeep steps with resets, then 50 env rebuilds across towns
    drivesim-bench soak traffic   # dense traffic on every preset: gridlocks and collisions
    drivesim-bench soak train     # SIGKILL at random moments, --resume-or-start each time
    drivesim-bench soak bc        # the same for a small BC run: its end bit-identical to an uninterrupted one
    drivesim-bench soak dataset   # the same for a small collection: every shard whole and as uninterrupted
    drivesim-bench soak all --json soak.json

``env``: random actions (episodes end often, so resets are exercised), the default sensors.
It reports resident memory (RSS) and open file descriptors after a warm-up, after the steps
and after the rebuilds, and the step time p50/p99 over the first and last 10 % of the steps.
``traffic``: NPCs only, on each preset, at ``--density`` vehicles per km for ``--seconds``
simulated seconds. A gridlock is an NPC standing for more than 60 s
(:class:`drivesim.world.traffic_watch.GridlockWatch`); overlapping NPC boxes count as collisions.
``train``: see :mod:`drivesim.cli.soak_train`; ``bc`` and ``dataset``: see :mod:`drivesim.cli.soak_bc`.
"""
from __future__ import annotations

import gc
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from scenes import PRESETS
from drivesim.cli.output_paths import require_writable
from drivesim.cli.program import program_parser


def rss_mb() -> float:
    """Resident set size of this process in MiB (Linux /proc)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def _percentiles(ms: list[float]) -> dict[str, float]:
    q = statistics.quantiles(ms, n=100, method="inclusive")
    return {"p50_ms": round(q[49], 2), "p99_ms": round(q[98], 2)}


def soak_env(steps: int, rebuilds: int, towns: list[str], env_id: str = "DriveSim-LaneKeep-v0",
             max_episode_steps: int = 200, sensors: dict | None = None, seed: int = 0) -> dict[str, Any]:
    """Step one env ``steps`` times (resetting when episodes end), then build, reset, step and
    close ``rebuilds`` envs in turn over ``towns``."""
    import gymnasium as gym

    import drivesim  # noqa: F401  (registers the envs)

    kwargs: dict[str, Any] = {"num_envs": 1, "max_episode_steps": max_episode_steps}
    if sensors is not None:
        kwargs["sensors"] = sensors
    gen = torch.Generator().manual_seed(seed)
    env = gym.make(env_id, town=towns[0], **kwargs)
    env.reset(seed=seed)
    for _ in range(50):  # warm-up: caches, allocator pools, the first frames
        env.step(torch.rand(2, generator=gen) * 2 - 1)
    start = {"rss_mb": rss_mb(), "fds": open_fds()}
    times, resets = [], 0
    for i in range(steps):
        t = time.perf_counter()
        _, _, term, trunc, _ = env.step(torch.rand(2, generator=gen) * 2 - 1)
        if bool(term.any() or trunc.any()):
            env.reset(seed=seed + 1 + resets)
            resets += 1
        times.append(1000 * (time.perf_counter() - t))
    after_steps = {"rss_mb": rss_mb(), "fds": open_fds()}
    env.close()
    del env
    gc.collect()
    for k in range(rebuilds):
        env = gym.make(env_id, town=towns[k % len(towns)], **kwargs)
        env.reset(seed=k)
        for _ in range(5):
            env.step(torch.rand(2, generator=gen) * 2 - 1)
        env.close()
        del env
        gc.collect()
    end = {"rss_mb": rss_mb(), "fds": open_fds()}
    tenth = max(1, steps // 10)
    return {"steps": steps, "resets": resets, "rebuilds": rebuilds, "towns": towns,
            "rss_mb": {"start": round(start["rss_mb"], 1), "after_steps": round(after_steps["rss_mb"], 1),
                       "after_rebuilds": round(end["rss_mb"], 1)},
            "rss_growth_steps_mb": round(after_steps["rss_mb"] - start["rss_mb"], 1),
            "rss_growth_rebuilds_mb": round(end["rss_mb"] - after_steps["rss_mb"], 1),
            "fds": {"start": start["fds"], "after_steps": after_steps["fds"], "after_rebuilds": end["fds"]},
            "step_time_early": _percentiles(times[:tenth]), "step_time_late": _percentiles(times[-tenth:])}


def soak_traffic(towns: list[str], density: float, seconds: float, max_vehicles: int = 48,
                 seed: int = 0) -> dict[str, dict[str, Any]]:
    """Dense NPC traffic without an ego on each town: gridlock events and collisions."""
    from drivesim.roads.geometry import obb_overlap
    from drivesim.roads.lane_tensors import LaneTensors
    from drivesim.world.traffic import Traffic, TrafficConfig
    from drivesim.world.traffic_watch import GridlockWatch
    from scenes import load_town
    from scenes.scenery import CAR_HALF

    dt, half = 0.05, torch.tensor(CAR_HALF[:2], dtype=torch.float32)
    out = {}
    for name in towns:
        town = load_town(name)
        tr = Traffic(LaneTensors(town.lanes), 1, TrafficConfig(density=density, max_vehicles=max_vehicles))
        tr.reset(torch.arange(1), np.random.default_rng(seed), np.array([town.start(1).position]), seed=seed)
        watch, collisions, speeds = GridlockWatch(tr, dt), 0, []
        eye = torch.eye(max_vehicles, dtype=torch.bool)[None]
        for step in range(int(seconds / dt)):
            tr.step(dt, None, None, None)
            watch.update()
            xy, yaw = tr.poses()
            ov = obb_overlap(xy[:, :, None], yaw[:, :, None], half, xy[:, None], yaw[:, None], half)
            collisions += int((ov & ~eye & tr.active[:, :, None] & tr.active[:, None]).any())
            if step % 20 == 0:
                speeds.append(float(tr.v[tr.active].mean()))
        out[name] = {"vehicles": int(tr.active.sum()), "simulated_s": seconds, "gridlocks": watch.events,
                     "longest_stop_s": round(watch.longest_stop_s, 1), "collision_steps": collisions,
                     "mean_speed_mps": round(float(np.mean(speeds)), 2)}
    return out


def _markdown(results: dict[str, Any]) -> str:
    lines = []
    if "env" in results:
        e = results["env"]
        lines += ["## env", "", "| steps | resets | rebuilds | RSS start / after steps / after rebuilds (MiB) | "
                  "fds start / steps / rebuilds | step p50 / p99 early (ms) | late (ms) |", "|---|---|---|---|---|---|---|",
                  f"| {e['steps']} | {e['resets']} | {e['rebuilds']} | {e['rss_mb']['start']} / "
                  f"{e['rss_mb']['after_steps']} / {e['rss_mb']['after_rebuilds']} | {e['fds']['start']} / "
                  f"{e['fds']['after_steps']} / {e['fds']['after_rebuilds']} | {e['step_time_early']['p50_ms']} / "
                  f"{e['step_time_early']['p99_ms']} | {e['step_time_late']['p50_ms']} / {e['step_time_late']['p99_ms']} |", ""]
    if "traffic" in results:
        lines += ["## traffic", "", "| town | vehicles | simulated s | gridlocks | longest stop (s) | collision steps | "
                  "mean speed (m/s) |", "|---|---|---|---|---|---|---|"]
        lines += [f"| {t} | {r['vehicles']} | {r['simulated_s']:.0f} | {r['gridlocks']} | {r['longest_stop_s']} | "
                  f"{r['collision_steps']} | {r['mean_speed_mps']} |" for t, r in results["traffic"].items()]
        lines.append("")
    for what, detail in (("bc", lambda r: f"end bit-identical to an uninterrupted run: {r['bit_identical']}; "
                                           f"resume point (updates) at each restart: {r['resume_points_at_restart']} "
                                           f"(save interval {r['save_interval']})"),
                         ("dataset", lambda r: f"episodes {r['episodes']} of {r['episodes_expected']}, readable "
                                               f"{r['shards_readable']}, on the card {r['card_episodes']}; shards equal "
                                               f"to an uninterrupted collection's: {r['same_as_uninterrupted']}")):
        if what in results:
            r = results[what]
            lines += [f"## {what}", "", f"kills: {r['kills']} ({r['killed_mid_run']} mid-run); final exit code "
                      f"{r['final_exit_code']}; {detail(r)}; temp files left: {len(r['temp_files_left'])}", ""]
    if "train" in results:
        t = results["train"]
        lines += ["## train", "", f"kills survived / tried: {t['survived']} / {t['kills']}; most iterations lost "
                  f"at a kill: {t['max_lost']} (save interval {t['save_interval']}); final iteration "
                  f"{t['final_iteration']} of {t['iterations']}; metrics rows unique: {t['rows_unique']}", ""]
    return "\n".join(lines)


def _work(what: str) -> Path:
    return Path(os.environ.get("TMPDIR", "/tmp")) / f"drivesim_soak_{what}_{os.getpid()}"


def main(argv: list[str] | None = None) -> int:
    p = program_parser("drivesim-bench soak", __doc__)
    p.add_argument("what", choices=["env", "traffic", "train", "bc", "dataset", "all"])
    p.add_argument("--steps", type=int, default=10000, help="env: steps (default 10,000)")
    p.add_argument("--rebuilds", type=int, default=50, help="env: env rebuilds after the steps (default 50)")
    p.add_argument("--towns", nargs="+", default=list(PRESETS))
    p.add_argument("--density", type=float, default=12.0, help="traffic: NPC vehicles per km (default 12)")
    p.add_argument("--seconds", type=float, default=600.0, help="traffic: simulated seconds per town")
    p.add_argument("--kills", type=int, default=10, help="train, bc, dataset: SIGKILLs (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the traffic and of the kill times")
    p.add_argument("--json", type=Path, metavar="FILE", help="also write the figures to this JSON file")
    args = p.parse_args(argv)
    for flag in ("steps", "kills", "seconds"):
        if getattr(args, flag) <= 0:
            p.error(f"--{flag} must be > 0")
    if args.rebuilds < 0:
        p.error("--rebuilds must be >= 0")
    try:
        from scenes import resolve_spec

        for town in args.towns:
            resolve_spec(town)
    except ValueError as e:
        p.error(f"--towns: {e}")
    if args.json is not None:
        require_writable("drivesim-bench soak", "--json", args.json.parent)
    results: dict[str, Any] = {}
    if args.what in ("env", "all"):
        results["env"] = soak_env(args.steps, args.rebuilds, args.towns, seed=args.seed)
    if args.what in ("traffic", "all"):
        results["traffic"] = soak_traffic(args.towns, args.density, args.seconds, seed=args.seed)
    if args.what in ("train", "all"):
        from drivesim.cli.soak_train import kill_and_resume

        results["train"] = kill_and_resume(_work("train"), args.kills, seed=args.seed)
    if args.what in ("bc", "all"):
        from drivesim.cli.soak_bc import kill_and_resume_bc

        results["bc"] = kill_and_resume_bc(_work("bc"), args.kills, seed=args.seed)
    if args.what in ("dataset", "all"):
        from drivesim.cli.soak_bc import kill_and_resume_dataset

        results["dataset"] = kill_and_resume_dataset(_work("dataset"), args.kills, seed=args.seed)
    print(_markdown(results))
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
