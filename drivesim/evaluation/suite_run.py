"""Driving a benchmark suite: every policy × route × traffic seed, in parallel, resumably.

Each (policy, route) is a job: one env, one episode per traffic seed. The worker appends each
finished episode to ``<out>/episodes/<policy>/<route>.jsonl`` (one writer per file, flushed and
fsynced), so a killed evaluation continues with the episodes it has not driven. ``<out>/run.json``
names the suite (version and SHA-256) and each policy's source; resuming into a folder made for
another suite version or another policy file is refused.
"""
from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable, Mapping

import torch

from drivesim.evaluation.rollout import EpisodeResult, PolicySpec, run_episode
from drivesim.evaluation.suite import ENV_ID, Suite

Resolver = Callable[[str, str, int], PolicySpec]  # (spec, device, seed) -> PolicySpec, picklable
_POLICIES: dict[str, PolicySpec] = {}  # a worker's resolved policies, by spec


def episode_file(out: Path, label: str, route_id: str) -> Path:
    return out / "episodes" / label / f"{route_id}.jsonl"


def read_episodes(out: Path) -> list[dict[str, Any]]:
    """Every finished episode recorded under ``out`` (a torn last line, from a kill, is skipped)."""
    records = []
    for path in sorted((out / "episodes").glob("*/*.jsonl")):
        for line in path.read_text().splitlines():
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return records


def start_run(out: Path, suite: Suite, sources: Mapping[str, dict[str, Any]]) -> None:
    """Write ``run.json``, or check the one there: same suite version and file, same policies."""
    header = {"suite": suite.name, "version": suite.version, "suite_sha256": suite.sha256,
              "policies": {label: dict(src) for label, src in sources.items()}}
    path = out / "run.json"
    if path.is_file():
        old = json.loads(path.read_text())
        if (old["suite"], old["version"], old["suite_sha256"]) != (suite.name, suite.version, suite.sha256):
            raise ValueError(f"--out {out}: holds a run of suite {old['suite']}@{old['version']}, not {suite.label} "
                             "(this file); use another --out")
        for label, src in header["policies"].items():
            if label in old["policies"] and old["policies"][label] != src:
                raise ValueError(f"--out {out}: policy {label!r} was {old['policies'][label]['source']} there, "
                                 f"now {src['source']}; use another --out or label")
        header["policies"] = {**old["policies"], **header["policies"]}
    out.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(header, indent=1))
    os.replace(tmp, path)


def jobs_left(out: Path, suite: Suite, labels: list[str]) -> list[tuple[str, str, list[int]]]:
    """(policy, route id, traffic seeds not yet driven) of every unfinished job."""
    done = {(r["policy"], r["route_id"], r["traffic_seed"]) for r in read_episodes(out)}
    jobs = []
    for label in labels:
        for route in suite.routes:
            seeds = [s for s in suite.traffic_seeds if (label, route.id, s) not in done]
            if seeds:
                jobs.append((label, route.id, seeds))
    return jobs


def drive_job(job: tuple[str, str, str, list[int], str, Resolver, Suite, str]) -> int:
    """Drive one (policy, route) job's episodes, appending each as it ends; returns how many."""
    label, spec, route_id, seeds, out, resolve, suite, device = job
    import gymnasium as gym

    import drivesim  # noqa: F401  (a spawned worker registers the envs itself)

    torch.set_num_threads(1)
    if spec not in _POLICIES:
        _POLICIES[spec] = resolve(spec, device, 0)
    policy = _POLICIES[spec]
    route = suite.route(route_id)
    env = gym.make(ENV_ID, num_envs=1, **{**suite.env_kwargs(route), **policy.env_kwargs})
    path = episode_file(Path(out), label, route_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    _drop_torn_tail(path)
    try:
        for seed in seeds:
            result = run_episode(env, policy.policy, seed, options=suite.reset_options(route))
            record = _record(result, label, route, suite, float(env.unwrapped.route.length[0]))
            with path.open("a") as f:
                f.write(json.dumps(record) + "\n")
                f.flush()
                os.fsync(f.fileno())
    finally:
        env.close()
    return len(seeds)


def _drop_torn_tail(path: Path) -> None:
    """Cut a line a kill left half written, so the next record starts on a line of its own."""
    if not path.is_file():
        return
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with path.open("r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)


def _record(result: EpisodeResult, label: str, route: Any, suite: Suite, length_m: float) -> dict[str, Any]:
    return {"policy": label, "route_id": route.id, "traffic_seed": result.seed, "town": route.town,
            "weather": route.weather, "held_out_weather": route.weather in suite.held_out_weathers,
            "route_length_m": length_m, **{k: v for k, v in asdict(result).items() if k not in ("town", "seed")}}


def run_suite(suite: Suite, policies: Mapping[str, str], out: Path, resolve: Resolver, workers: int = 1,
              device: str = "cpu", progress: Callable[[int, int], None] | None = None) -> int:
    """Drive every unfinished episode of ``policies`` (label → spec) on ``suite`` into ``out``;
    returns the number driven now. ``progress(done, total)`` after each job."""
    labels = list(policies)
    jobs = [(label, policies[label], route_id, seeds, str(out), resolve, suite, device)
            for label, route_id, seeds in jobs_left(out, suite, labels)]
    total, done = sum(len(j[3]) for j in jobs), 0
    if not jobs:
        return 0
    if workers <= 1 or len(jobs) == 1:
        for job in jobs:
            done += drive_job(job)
            if progress:
                progress(done, total)
        return done
    import multiprocessing

    pool = multiprocessing.get_context("spawn").Pool(min(workers, len(jobs)))
    try:
        for n in pool.imap_unordered(drive_job, jobs):
            done += n
            if progress:
                progress(done, total)
    finally:
        pool.terminate()
    return done
