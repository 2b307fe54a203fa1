"""Episode roll-outs and the paper's evaluation grid (towns × Start 1-4).

A policy is a callable ``policy(obs, env) -> action`` (batched torch, (B, 2)); `expert_policy`
and `random_policy` are the two reference policies. Metrics per episode are the ones the
env reports in ``info`` at the episode's last step.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import gymnasium as gym
import numpy as np
import torch

from drivesim.expert import ScriptedExpert

Policy = Callable[[Any, Any], torch.Tensor]
NO_SENSORS = {"rgb": {"enabled": False}, "depth": {"enabled": False}, "lidar": {"enabled": False}}


def expert_policy(obs: Any, env: Any) -> torch.Tensor:
    base = env.unwrapped
    if not hasattr(base, "_drivesim_expert"):
        base._drivesim_expert = ScriptedExpert(base)
    return base._drivesim_expert.act()


def make_random_policy(seed: int = 0) -> Policy:
    gen = torch.Generator().manual_seed(seed)

    def policy(obs: Any, env: Any) -> torch.Tensor:
        n = env.unwrapped.num_envs
        return torch.rand(n, 2, generator=gen) * 2.0 - 1.0

    return policy


@dataclass
class EpisodeResult:
    town: str
    start: int
    seed: int
    episode_return: float
    steps: int
    route_completion: float
    driving_score: float
    collisions_vehicle: int
    collisions_static: int
    lane_invasions: int
    off_road: bool
    success: bool
    extra: dict = field(default_factory=dict)

    @property
    def collision_free(self) -> bool:
        return self.collisions_vehicle == 0 and self.collisions_static == 0

    @property
    def infraction_free(self) -> bool:
        return self.collision_free and self.lane_invasions == 0 and not self.off_road


def _scalar(x: Any) -> float:
    if isinstance(x, torch.Tensor):
        return float(x.reshape(-1)[0].item())
    return float(np.asarray(x).reshape(-1)[0])


def run_episode(env: gym.Env, policy: Policy, seed: int) -> EpisodeResult:
    """One episode of a single-env (num_envs=1) DriveSim task env."""
    obs, info = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, env))
        total += _scalar(reward)
        steps += 1
        if bool(_scalar(terminated)) or bool(_scalar(truncated)):
            break
    extra = {k: _scalar(info[k]) for k in ("safe_band_fraction",) if k in info}
    base = env.unwrapped
    return EpisodeResult(
        town=base.town.name, start=int(_scalar(info["start"])), seed=seed, episode_return=total, steps=steps,
        route_completion=_scalar(info["route_completion"]), driving_score=_scalar(info["driving_score"]),
        collisions_vehicle=int(_scalar(info["num_collisions_vehicle"])),
        collisions_static=int(_scalar(info["num_collisions_static"])),
        lane_invasions=int(_scalar(info["num_lane_invasions"])), off_road=bool(_scalar(info["off_road"])),
        success=bool(_scalar(info["success"])), extra=extra)


def evaluate_grid(env_id: str, towns: list[str], starts: list[int], policy: Policy, episodes: int = 1,
                  seed: int = 0, env_kwargs: Mapping[str, Any] | None = None,
                  progress: Callable[[EpisodeResult], None] | None = None) -> list[EpisodeResult]:
    """Run ``episodes`` episodes per (town, start); one env per town, started anew per start."""
    results = []
    for town in towns:
        for start in starts:
            env = gym.make(env_id, town=town, start=start, num_envs=1, **dict(env_kwargs or {}))
            try:
                for k in range(episodes):
                    r = run_episode(env, policy, seed + k)
                    results.append(r)
                    if progress:
                        progress(r)
            finally:
                env.close()
    return results


def grid_table(results: dict[str, list[EpisodeResult]], towns: list[str], starts: list[int],
               value: str = "episode_return", reduce: str = "max") -> str:
    """Markdown table: rows = policy × town, columns = Start 1..4, cell = ``reduce`` of ``value``."""
    head = "| policy | town | " + " | ".join(f"Start {s}" for s in starts) + " |"
    lines = [head, "|" + "---|" * (len(starts) + 2)]
    fn = {"max": np.max, "mean": np.mean}[reduce]
    for name, res in results.items():
        for town in towns:
            cells = []
            for s in starts:
                vals = [getattr(r, value) if hasattr(r, value) else r.extra[value] for r in res
                        if r.town == town and r.start == s]
                cells.append(f"{fn(vals):.2f}" if vals else "-")
            lines.append(f"| {name} | {town} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_table(results: dict[str, list[EpisodeResult]]) -> str:
    """Markdown: per policy, mean route completion, collision-free rate, infraction-free rate, lane
    invasions per episode, driving score, return."""
    lines = ["| policy | episodes | route completion | collision-free | infraction-free | lane invasions / episode "
             "| driving score | return |",
             "|---|---|---|---|---|---|---|---|"]
    for name, res in results.items():
        rc = np.mean([r.route_completion for r in res])
        cf = np.mean([r.collision_free for r in res])
        inf = np.mean([r.infraction_free for r in res])
        li = np.mean([r.lane_invasions for r in res])
        ds = np.mean([r.driving_score for r in res])
        ret = np.mean([r.episode_return for r in res])
        lines.append(f"| {name} | {len(res)} | {rc:.1%} | {cf:.0%} | {inf:.0%} | {li:.1f} | {ds:.3f} | {ret:.1f} |")
    return "\n".join(lines)
