"""Episode roll-outs over the paper's evaluation grid (towns × Start 1-4 × episodes).

A policy is a callable ``policy(obs, env) -> action`` (batched torch, (B, 2)); `expert_policy`
and `make_random_policy` are the two reference policies. A :class:`PolicySpec` pairs a policy
with the env kwargs it needs (its sensors). Metrics per episode are the ones the env reports
in ``info`` at the episode's last step.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Collection, Mapping

import gymnasium as gym
import numpy as np
import torch

from drivesim.envs.follow import EPISODE_SHARES
from drivesim.evaluation.places import ending_place
from drivesim.expert import ScriptedExpert

Policy = Callable[[Any, Any], torch.Tensor]
NO_SENSORS = {"rgb": {"enabled": False}, "depth": {"enabled": False}, "lidar": {"enabled": False},
              "radar": {"enabled": False}, "semantic": {"enabled": False},
              "cameras": {"enabled": False}}


def expert_policy(obs: Any, env: Any) -> torch.Tensor:
    base = env.unwrapped
    if not hasattr(base, "_drivesim_expert"):
        base._drivesim_expert = ScriptedExpert(base)
    return base._drivesim_expert.act()


class RandomPolicy:
    """Uniform actions in [-1, 1]², from a generator seeded anew for every episode from ``seed``
    and the episode's seed (:meth:`reset_episode`), so an episode's draws do not depend on which
    episodes ran before it, in which process, or whether a resumed evaluation skipped them.
    Picklable, so it runs in :func:`evaluate_grid`'s worker processes."""

    def __init__(self, seed: int = 0):
        self.seed = seed
        self._gen: torch.Generator | None = None

    def reset_episode(self, episode_seed: int) -> None:
        self._gen = torch.Generator().manual_seed(self.seed * 1_000_003 + int(episode_seed))

    def __call__(self, obs: Any, env: Any) -> torch.Tensor:
        if self._gen is None:
            self.reset_episode(0)
        return torch.rand(env.unwrapped.num_envs, 2, generator=self._gen) * 2.0 - 1.0

    def __getstate__(self) -> dict:
        return {"seed": self.seed, "_gen": None}


def make_random_policy(seed: int = 0) -> Policy:
    return RandomPolicy(seed)


@dataclass
class PolicySpec:
    """A policy and the env kwargs it needs (e.g. ``{"sensors": ...}`` of a trained checkpoint)."""

    policy: Policy
    env_kwargs: dict = field(default_factory=dict)
    source: str = ""
    """what it was made from (a checkpoint path, "expert", ...), for the report"""


#: per-episode metrics that only some tasks have: Follow's safe-gap shares (from ``info``) and
#: whether it followed safely (:func:`followed_safely`, from the episode's end)
EXTRA_METRICS = (*EPISODE_SHARES, "followed_safely")

#: what ended an episode, the first that holds at its last step: the route's end reached, a
#: collision, leaving the road, leaving the route (a wrong turn), losing the lead (Follow), stuck
#: (Navigate's blocked), else the step limit
ENDINGS = ("success", "collision", "off_road", "off_route", "lead_lost", "blocked", "timeout")
_ENDING_FLAGS = {"success": ("success",),
                 "collision": ("collision_vehicle", "collision_static", "collision_pedestrian"),
                 "off_road": ("off_road",), "off_route": ("off_route",), "lead_lost": ("lead_lost",),
                 "blocked": ("blocked",)}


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
    red_lights: int = 0  # red lights run (only with world.traffic_lights)
    collisions_pedestrian: int = 0  # walkers hit (only with world.pedestrians)
    ended_by: str = ""
    """one of :data:`ENDINGS` ("" when not known)"""
    ended_at: str = ""
    """where on the route it ended: one of :data:`drivesim.evaluation.places.PLACES` ("" when not known)"""
    extra: dict = field(default_factory=dict)
    """the :data:`EXTRA_METRICS` the task reports"""

    @property
    def collision_free(self) -> bool:
        return self.collisions_vehicle == 0 and self.collisions_static == 0 and self.collisions_pedestrian == 0

    @property
    def infraction_free(self) -> bool:
        return self.collision_free and self.lane_invasions == 0 and not self.off_road and self.red_lights == 0


def _scalar(x: Any) -> float:
    if isinstance(x, torch.Tensor):
        return float(x.reshape(-1)[0].item())
    return float(np.asarray(x).reshape(-1)[0])


def ending(info: Mapping[str, Any]) -> str:
    """What ended an episode, from the ``info`` of its last step (:data:`ENDINGS`)."""
    for name, keys in _ENDING_FLAGS.items():
        if any(k in info and bool(_scalar(info[k])) for k in keys):
            return name
    return "timeout"


def run_episode(env: gym.Env, policy: Policy, seed: int, options: dict | None = None) -> EpisodeResult:
    """One episode of a single-env (num_envs=1) DriveSim task env (``options``: the reset's). A
    policy with a ``reset_episode(seed)`` method hears of the episode's start."""
    if hasattr(policy, "reset_episode"):
        policy.reset_episode(seed)
    obs, info = env.reset(seed=seed, options=options)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, env))
        total += _scalar(reward)
        steps += 1
        if bool(_scalar(terminated)) or bool(_scalar(truncated)):
            break
    extra = {k: _scalar(info[k]) for k in EXTRA_METRICS if k in info}
    base = env.unwrapped
    result = EpisodeResult(
        town=base.town.name, start=int(_scalar(info["start"])), seed=seed, episode_return=total, steps=steps,
        route_completion=_scalar(info["route_completion"]), driving_score=_scalar(info["driving_score"]),
        collisions_vehicle=int(_scalar(info["num_collisions_vehicle"])),
        collisions_static=int(_scalar(info["num_collisions_static"])),
        lane_invasions=int(_scalar(info["num_lane_invasions"])), off_road=bool(_scalar(info["off_road"])),
        success=bool(_scalar(info["success"])), red_lights=int(_scalar(info.get("num_red_lights", 0))),
        collisions_pedestrian=int(_scalar(info.get("num_collisions_pedestrian", 0))), ended_by=ending(info),
        ended_at=ending_place(env), extra=extra)
    if "lead_lost" in info:  # a task with a lead to keep (Follow)
        result.extra["followed_safely"] = float(followed_safely(result))
    return result


def followed_safely(result: EpisodeResult) -> bool:
    """Follow's success: the lead kept to the episode's end (the route's end or the step limit) with
    no collision. Losing the lead, leaving the road or the route end it early and fail, so a
    policy cannot win it by failing (a random one loses the lead without ever touching it)."""
    return result.ended_by in ("success", "timeout") and result.collision_free


def _run_cell(env_id: str, town: str, start: Any, policy: Policy, episodes: int, seed: int,
              env_kwargs: Mapping[str, Any]) -> list[EpisodeResult]:
    env = gym.make(env_id, town=town, start=start, num_envs=1, **dict(env_kwargs))
    try:
        return [run_episode(env, policy, seed + k) for k in range(episodes)]
    finally:
        env.close()


def _run_cell_in_worker(args: tuple) -> list[EpisodeResult]:
    import drivesim  # noqa: F401  (a spawned worker registers the envs itself)

    torch.set_num_threads(1)
    return _run_cell(*args)


def evaluate_grid(env_id: str, towns: list[str], starts: list[Any], policy: Policy, episodes: int = 1,
                  seed: int = 0, env_kwargs: Mapping[str, Any] | None = None,
                  progress: Callable[[EpisodeResult], None] | None = None, workers: int = 1) -> list[EpisodeResult]:
    """Run ``episodes`` episodes (seeds ``seed``, ``seed + 1``, ...) per (town, start), one env per
    cell; ``progress`` is called with each result, in cell order. ``workers > 1`` runs cells in
    that many spawned processes (the policy must be picklable, e.g. :func:`expert_policy`,
    :class:`RandomPolicy`); the results are the same as with one."""
    cells = [(env_id, town, start, policy, episodes, seed, dict(env_kwargs or {})) for town in towns for start in starts]
    results: list[EpisodeResult] = []
    if workers <= 1 or len(cells) <= 1:
        outputs = (_run_cell(*cell) for cell in cells)
        pool = None
    else:
        import multiprocessing

        pool = multiprocessing.get_context("spawn").Pool(min(workers, len(cells)))
        outputs = pool.imap(_run_cell_in_worker, cells)
    try:
        for cell_results in outputs:
            for r in cell_results:
                results.append(r)
                if progress:
                    progress(r)
    finally:
        if pool is not None:
            pool.terminate()
    return results


class EvaluationInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`evaluate_policies`; ``results`` holds the episodes that finished."""

    def __init__(self, results: dict[str, list[EpisodeResult]]):
        super().__init__("evaluation interrupted")
        self.results = results


def check_env_id(env_id: str) -> None:
    """``ValueError`` naming ``env_id`` when no env is registered under it (before any episode)."""
    if env_id not in gym.registry:
        known = sorted(k for k in gym.registry if k.startswith("DriveSim-"))
        raise ValueError(f"--env-id: {env_id!r} is not a registered env (drivesim's: {', '.join(known)})")


def check_grid(towns: list[str], starts: list[Any]) -> None:
    """Every town and start of a grid resolves (``ValueError`` naming the first bad one), so a
    typo is found before any episode runs."""
    from scenes import resolve_spec

    for town in towns:
        try:
            resolve_spec(town)
        except (ValueError, OSError) as e:
            raise ValueError(f"towns: {e}") from None
    for start in starts:
        if start != "random" and (isinstance(start, bool) or start not in (1, 2, 3, 4)):
            raise ValueError(f"starts: {start!r} is not 1-4 or 'random'")


def evaluate_policies(policies: Mapping[str, PolicySpec], env_id: str, towns: list[str], starts: list[Any],
                      episodes: int = 1, env_kwargs: Mapping[str, Any] | None = None, seed: int = 0,
                      video_dir: Path | None = None, show_progress: bool = True,
                      workers: int = 1, video_policies: Collection[str] | None = None
                      ) -> dict[str, list[EpisodeResult]]:
    """Run every labelled policy over the grid: ``{label: [EpisodeResult, ...]}``.

    A bad env kwarg fails at once (``ValueError`` naming it); a policy that breaks after some
    episodes is reported on stderr and keeps the results it had, so one broken policy does not
    lose the others'. Ctrl-C (``KeyboardInterrupt``) raises :class:`EvaluationInterrupted`
    holding the finished episodes, so their tables can still be written. ``video_dir``: an MP4 of the first episode of each cell per policy (those
    labelled in ``video_policies``, all when None; in this process: videos run with one worker).
    ``workers``: see :func:`evaluate_grid`."""
    from tqdm import tqdm

    from drivesim.evaluation.video import EpisodeRecorder

    check_env_id(env_id)
    check_grid(towns, starts)
    results: dict[str, list[EpisodeResult]] = {}
    bar = tqdm(total=len(policies) * len(towns) * len(starts) * episodes, unit="ep", desc="eval",
               disable=not show_progress, dynamic_ncols=True)
    for label, spec in policies.items():
        kwargs = {**dict(env_kwargs or {}), **spec.env_kwargs}
        policy: Policy = spec.policy
        recorder = None
        if video_dir is not None and (video_policies is None or label in video_policies):
            recorder = EpisodeRecorder(policy, Path(video_dir), label)
            kwargs["render_mode"] = "rgb_array"
            policy = recorder
        done: list[EpisodeResult] = []

        def keep(r: EpisodeResult, done: list = done, label: str = label, recorder: Any = recorder) -> None:
            done.append(r)
            bar.set_postfix({"policy": label, "town": r.town, "start": r.start, "rc": f"{r.route_completion:.0%}"})
            bar.update(1)
            if recorder is not None:
                recorder.episode_done(r.town, r.start)

        try:
            evaluate_grid(env_id, towns, starts, policy, episodes, seed, kwargs, progress=keep,
                          workers=1 if recorder is not None else workers)
        except KeyboardInterrupt:
            bar.close()
            raise EvaluationInterrupted({**results, **({label: done} if done else {})}) from None
        except Exception as e:
            if isinstance(e, ValueError) and not done:
                raise
            print(f"evaluation: policy {label!r} failed after {len(done)} episodes: {type(e).__name__}: {e}",
                  file=sys.stderr)
        if done:
            results[label] = done
    bar.close()
    return results
