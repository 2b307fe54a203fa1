"""Expert datasets: roll the scripted expert over tasks × towns × starts × traffic seeds with the
env's own sensors, noise bursts injected into the executed action, the clean action recorded as
the label, one shard per episode (:mod:`drivesim.dataset.shards`).

With ``driver.policy`` set, a learned policy drives instead and the expert only labels (DAgger,
Ross et al. 2011): each step the expert's action is executed with ``driver.expert_probability``
(DAgger's beta), the policy's otherwise, or (``driver.mixing: takeover``) the policy drives
until it strays and the expert takes over for a while (:mod:`drivesim.dataset.mixing`), so the
data holds the states the policy itself reaches, each with the expert's clean action. The
policy is loaded by a ``driver_loader`` the caller passes (drivesim does not import the
learning code).

Parallel over spawned processes (one (task, town, start) cell per task, its env built once);
resumable: episodes whose shard exists are skipped, so an interrupted collection continues
without duplicating or losing one. A ``dataset.yaml`` (the resolved config) and a dataset card
(``card.json`` / ``card.md``) are written beside the shards.
"""
from __future__ import annotations


import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from drivesim.dataset.backends import run_cells
from drivesim.dataset.mixing import MIXINGS, DriverMixer, TakeoverConfig
from drivesim.dataset.noise import BurstNoise, NoiseConfig
from drivesim.dataset.shards import SUFFIX, list_episodes, remove_partial, write_episode
from scenes.configtools import config_error, deep_update, from_dict, require, to_plain

#: the sensors of the ``*_cmd_cpu`` training configs: small cameras, a 512-point LiDAR, no waypoints
DATASET_SENSORS = {"rgb": {"width": 64, "height": 64}, "depth": {"width": 64, "height": 64},
                   "lidar": {"num_points": 512, "channels": 16, "horizontal_resolution_deg": 2.0,
                             "ring_width": 64, "ring_height": 20},
                   "state": {"route": "command"}}
TASKS = ("DriveSim-LaneKeep-v0", "DriveSim-Follow-v0", "DriveSim-Navigate-v0")
COMPACT_FLOATS = ("float16", "float32")
#: what a dataset is for: training (train-split towns and presets) or validation (validation-split towns)
PURPOSES = ("train", "validation")
#: ``driver_loader(path) -> policy``; ``policy(obs, env) -> action (num_envs, 2)``; picklable (spawned workers load it)
DriverLoader = Callable[[str], Callable[[Any, Any], Any]]


@dataclass
class DriverConfig:
    """Who drives while the expert labels: the expert itself (``policy`` empty), or a policy file
    (``drivesim-pretrain``'s ``bc.pt``) mixed with the expert (DAgger) by ``mixing``: ``step``
    (the expert executes a step with ``expert_probability``) or ``takeover`` (the expert takes
    the car when ``takeover``'s conditions call it in, and with ``expert_probability`` outside)."""

    policy: str = ""
    expert_probability: float = 0.5  # DAgger's beta: the chance per step that the expert's action is executed
    mixing: str = "step"
    takeover: TakeoverConfig = field(default_factory=TakeoverConfig)

    def validate(self, prefix: str = "driver") -> None:
        require(0.0 <= self.expert_probability <= 1.0, f"{prefix}.expert_probability",
                f"must be in [0, 1], got {self.expert_probability}")
        require(self.mixing in MIXINGS, f"{prefix}.mixing", f"must be one of {', '.join(MIXINGS)}, got {self.mixing!r}")
        self.takeover.validate(f"{prefix}.takeover")


@dataclass
class DatasetConfig:
    """What to collect. Episodes are the product ``tasks × towns × starts × seeds`` (the seed is
    the traffic seed of the env's reset and of the noise). ``towns`` are followed by
    ``random_towns`` procedural towns of the train split (seeds ``random_towns_offset`` on);
    no training dataset may use a town of the test or validation splits. ``purpose:
    validation`` makes a dataset of validation-split towns instead (its random towns drawn from
    that split), which a BC model may validate on but never train on; no dataset holds a test
    town. A start is 1-4 or ``random``
    (Navigate: a new random route per episode, drawn from its seed). ``traffic_densities``, when
    given, are cycled over the towns (``density_cycle: towns``) or over the towns and each town's
    seeds (``episodes``: every town drives every density, so a subset of towns holds them all);
    the env's default otherwise."""

    tasks: tuple[str, ...] = ("DriveSim-LaneKeep-v0",)
    towns: tuple[str, ...] = ("Town01",)
    random_towns: int = 0
    random_towns_offset: int = 0
    traffic_densities: tuple[float, ...] = ()
    density_cycle: str = "towns"
    starts: tuple[int | str, ...] = (1, 2, 3, 4)
    seeds: tuple[int, ...] = (0, 1)
    max_episode_steps: int = 1500
    sensors: dict = field(default_factory=lambda: dict(DATASET_SENSORS))
    env_kwargs: dict = field(default_factory=dict)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    driver: DriverConfig = field(default_factory=DriverConfig)
    compact_float: str = "float16"  # storage of large float groups (depth, LiDAR), as the replay stores them
    compression: str = "gzip"
    privileged: bool = False  # allow a state with the route waypoints (a privileged baseline's data)
    purpose: str = "train"  # "validation": validation-split towns, for drivesim-pretrain --val-data only

    def validate(self, prefix: str = "") -> None:
        at = f"{prefix}." if prefix else ""
        for i, task in enumerate(self.tasks):
            require(task in TASKS, f"{at}tasks[{i}]", f"must be one of {', '.join(TASKS)}, got {task!r}")
        for i, start in enumerate(self.starts):
            require(start == "random" or (isinstance(start, int) and 1 <= start <= 4), f"{at}starts[{i}]",
                    f"must be 1-4 or random, got {start!r}")
        require(self.random_towns >= 0 and self.random_towns_offset >= 0, f"{at}random_towns",
                "random_towns and random_towns_offset must be >= 0")
        for i, density in enumerate(self.traffic_densities):
            require(0.0 <= density <= 20.0, f"{at}traffic_densities[{i}]", f"must be in [0, 20], got {density}")
        require(self.density_cycle in ("towns", "episodes"), f"{at}density_cycle",
                f"must be towns or episodes, got {self.density_cycle!r}")
        require(not (self.traffic_densities and "traffic_density" in self.env_kwargs), f"{at}traffic_densities",
                "set beside env_kwargs.traffic_density: give one of them")
        for name in ("tasks", "starts", "seeds"):
            require(len(getattr(self, name)) > 0, f"{at}{name}", "must not be empty")
        require(self.purpose in PURPOSES, f"{at}purpose", f"must be one of {', '.join(PURPOSES)}, got {self.purpose!r}")
        require(len(self.all_towns()) > 0, f"{at}towns", "must not be empty (or give random_towns)")
        from scenes import resolve_spec
        from scenes.presets import town_split

        for i, town in enumerate(self.towns):  # here, not in a worker after the first scenes are built
            try:
                resolve_spec(town)
            except (ValueError, OSError) as e:
                raise config_error(f"{at}towns[{i}]", str(e).removeprefix("town: ")) from None
            split = town_split(town)
            allowed = ("val",) if self.purpose == "validation" else (None, "train")
            require(split in allowed, f"{at}towns[{i}]", f"{town} is a {f'{split}-split' if split else 'preset'} town: "
                    + ("a validation dataset holds validation-split towns only" if self.purpose == "validation"
                       else "training data never holds a test or validation town"))
        require(self.max_episode_steps >= 1, f"{at}max_episode_steps", f"must be >= 1, got {self.max_episode_steps}")
        require(self.compact_float in COMPACT_FLOATS, f"{at}compact_float",
                f"must be one of {', '.join(COMPACT_FLOATS)}, got {self.compact_float!r}")
        require(self.compression in ("gzip", "lzf", "none"), f"{at}compression",
                f"must be gzip, lzf or none, got {self.compression!r}")
        for key in ("town", "start", "num_envs", "sensors", "max_episode_steps"):
            require(key not in self.env_kwargs, f"{at}env_kwargs.{key}", "is set by the dataset config itself")
        self.noise.validate(f"{at}noise")
        self.driver.validate(f"{at}driver")
        from drivesim.sensors.suite import SensorSuiteConfig

        suite = SensorSuiteConfig.from_dict(self.sensors, prefix=f"{at}sensors")
        require(self.privileged or not suite.state.enabled or not suite.state.privileged, f"{at}sensors.state.route",
                "a dataset records what the sensors see: use route 'command', 'target' or 'none', not the waypoints "
                "(or privileged=true for a privileged baseline's data)")

    def episode_keys(self) -> list[tuple[str, str, int, int]]:
        return [(t, town, s, seed) for t in self.tasks for town in self.all_towns() for s in self.starts
                for seed in self.seeds]

    def all_towns(self) -> list[str]:
        """``towns``, then the ``random_towns`` of the train split (a validation dataset's: the
        validation split)."""
        from scenes.presets import split_seeds

        split = "val" if self.purpose == "validation" else "train"
        return [*self.towns, *(f"random:{s}" for s in split_seeds(split, self.random_towns, self.random_towns_offset))]

    def density_of(self, town: str, seed: int) -> float | None:
        """The traffic density of ``town``'s episode of ``seed`` (None: the env's default)."""
        if not self.traffic_densities:
            return None
        k = self.all_towns().index(town) + (list(self.seeds).index(seed) if self.density_cycle == "episodes" else 0)
        return self.traffic_densities[k % len(self.traffic_densities)]

    def cell_kwargs(self, town: str, seed: int | None = None) -> dict[str, Any]:
        """The env kwargs of ``town``'s episode of ``seed`` (default: the first seed):
        ``env_kwargs`` and its traffic density, if cycled."""
        density = self.density_of(town, self.seeds[0] if seed is None else seed)
        return dict(self.env_kwargs) if density is None else {**self.env_kwargs, "traffic_density": density}


def dataset_config(data: Any) -> DatasetConfig:
    """A checked config from plain data; ``sensors`` is laid over :data:`DATASET_SENSORS`."""
    if isinstance(data, dict) and isinstance(data.get("sensors"), dict):
        data = {**data, "sensors": deep_update(DATASET_SENSORS, data["sensors"])}
    return from_dict(DatasetConfig, data)


def episode_name(task: str, town: str, start: int, seed: int) -> str:
    short = task.removeprefix("DriveSim-").split("-v")[0]
    return f"{short}_{town}_start{start}_seed{seed}"


def _numpy_obs(obs: Any, compact: np.dtype) -> dict[str, np.ndarray]:
    out = {}
    for k, v in obs.items():
        a = v[0].cpu().numpy()
        if a.dtype.kind == "f" and a.size >= 256:  # images and point clouds, as the replay compacts them
            a = a.astype(compact)
        out[k] = a
    return out


def run_expert_episode(env: Any, cfg: DatasetConfig, key: tuple[str, str, int, int],
                       driver: Callable[[Any, Any], Any] | None = None) -> dict[str, Any]:
    """One noise-injected episode in ``env`` (num_envs 1), labelled by the expert and driven by it
    or, where ``cfg.driver``'s mixing lets it, by ``driver``: the arrays of its shard."""
    import torch

    from drivesim.dataset.labels import step_labels
    from drivesim.expert import ScriptedExpert

    task, town, start, seed = key
    base = env.unwrapped
    entropy = [seed, 0 if start == "random" else start, zlib.crc32(f"{task}/{town}".encode())]
    noise = BurstNoise(cfg.noise, np.random.SeedSequence(entropy))
    mixer = DriverMixer(cfg.driver.mixing, cfg.driver.expert_probability, cfg.driver.takeover,
                        np.random.default_rng(np.random.SeedSequence(entropy + [1])))
    compact = np.dtype(cfg.compact_float)
    t0 = time.time()
    obs, _ = env.reset(seed=seed)
    expert = ScriptedExpert(base)
    frames: list[dict[str, np.ndarray]] = []
    labels: list[dict[str, np.ndarray]] = []
    clean, applied, noisy, by_expert, rewards = [], [], [], [], []
    while True:
        frames.append(_numpy_obs(obs, compact))
        action, target_speed = expert.plan()
        labels.append({**{k: v[0].cpu().numpy() for k, v in step_labels(base).items()},
                       "target_speed": target_speed[0].float().cpu().numpy()})
        drive = action
        expert_drives = driver is None or mixer.expert_drives(labels[-1])
        if not expert_drives:
            with torch.no_grad():
                drive = driver(obs, env).to(action.device, action.dtype).reshape(action.shape)
        delta, in_burst = noise()
        executed = (drive + torch.as_tensor(delta, dtype=action.dtype)).clamp(-1.0, 1.0)
        clean.append(action[0].cpu().numpy())
        applied.append(executed[0].cpu().numpy())
        noisy.append(in_burst)
        by_expert.append(expert_drives)
        obs, reward, terminated, truncated, info = env.step(executed)
        rewards.append(float(reward[0]))
        if bool(terminated[0]) or bool(truncated[0]):
            break
    seconds = time.time() - t0

    def scalar(name: str) -> Any:
        return info[name][0].item()

    meta = {"task": task, "town": town, "start": start, "seed": seed, "steps": len(frames),
            "route_completion": scalar("route_completion"), "driving_score": scalar("driving_score"),
            "success": bool(scalar("success")), "collisions": int(scalar("num_collisions_vehicle"))
            + int(scalar("num_collisions_static")), "noisy_fraction": float(np.mean(noisy)),
            "driver": cfg.driver.policy or "expert", "expert_driven_fraction": float(np.mean(by_expert)),
            "terminated": bool(terminated[0]), "collection_seconds": seconds, "weather": _weather(base),
            "traffic_density": cfg.density_of(town, seed),
            "state_layout": base.sensor_cfg.state.layout() if base.sensor_cfg.state.enabled else [],
            "route_length_m": float(base.route.length[0]), "command_counts": _command_counts(labels),
            **({"mixing": cfg.driver.mixing, **mixer.summary()} if driver is not None else {}),
            "vehicle": {"dt": float(base.vehicle_cfg.dt), "wheelbase": float(base.vehicle_cfg.wheelbase)}}
    return {"obs": {k: np.stack([f[k] for f in frames]) for k in frames[0]},
            "arrays": {"action": np.stack(clean).astype(np.float32), "applied_action": np.stack(applied).astype(np.float32),
                       "noisy": np.asarray(noisy, dtype=bool),
                       "expert_driven": np.asarray(by_expert, dtype=bool), "reward": np.asarray(rewards, dtype=np.float32)},
            "labels": {k: np.stack([l[k] for l in labels]) for k in labels[0]}, "meta": meta}


def _command_counts(labels: list[dict[str, np.ndarray]]) -> dict[str, int]:
    """Frames per high-level command (the card's histogram)."""
    from drivesim.roads.route_tracker import COMMANDS

    counts = np.bincount([int(l["command"]) for l in labels], minlength=len(COMMANDS))
    return {name: int(n) for name, n in zip(COMMANDS, counts)}


def _weather(env: Any) -> dict[str, float] | None:
    """The episode's weather (None: the fixed daylight of world.weather off), as a suite names one."""
    state = getattr(env, "weather_state", None)
    return None if state is None else state.as_dict()


def _require_loader(cfg: DatasetConfig, driver_loader: DriverLoader | None) -> None:
    if cfg.driver.policy and driver_loader is None:
        raise ValueError("driver.policy: set, but no driver_loader was given to load it")


def _driver(cfg: DatasetConfig, driver_loader: DriverLoader | None) -> Callable[[Any, Any], Any] | None:
    """The DAgger driver of ``cfg`` (None: the expert drives)."""
    _require_loader(cfg, driver_loader)
    return driver_loader(cfg.driver.policy) if cfg.driver.policy else None


def collect_cell(root: str, cfg_data: dict, task: str, town: str, start: int, seeds: list[int],
                 driver_loader: DriverLoader | None = None) -> int:
    """Collect the missing episodes ``seeds`` of one (task, town, start) cell; returns how many it wrote."""
    import gymnasium as gym
    import torch

    import drivesim  # noqa: F401  (a spawned worker registers the envs itself)

    torch.set_num_threads(1)
    cfg = dataset_config(cfg_data)
    out = Path(root) / "episodes"
    todo = [s for s in seeds if not (out / (episode_name(task, town, start, s) + SUFFIX)).exists()]
    if not todo:
        return 0
    driver = _driver(cfg, driver_loader)
    by_density: dict[float | None, list[int]] = {}  # one env per traffic density of the cell's episodes
    for seed in todo:
        by_density.setdefault(cfg.density_of(town, seed), []).append(seed)
    for group in by_density.values():
        env = gym.make(task, town=town, start=start, num_envs=1, sensors=cfg.sensors,
                       max_episode_steps=cfg.max_episode_steps, **cfg.cell_kwargs(town, group[0]))
        try:
            for seed in group:
                ep = run_expert_episode(env, cfg, (task, town, start, seed), driver)
                write_episode(out / (episode_name(task, town, start, seed) + SUFFIX), ep["obs"], ep["arrays"],
                              ep["labels"], ep["meta"],
                              compression=None if cfg.compression == "none" else cfg.compression)
        finally:
            env.close()
    return len(todo)


def prepare_root(root: str | Path, cfg: DatasetConfig) -> Path:
    """Make ``root`` for ``cfg``: a dataset of another config there is refused (naming the file),
    leftovers of an interrupted save are removed."""
    root = Path(root)
    (root / "episodes").mkdir(parents=True, exist_ok=True)
    saved = root / "dataset.yaml"
    plain = to_plain(cfg)
    if saved.exists():
        try:  # compared with defaults filled in, so a folder written before a new key was added continues
            old = to_plain(dataset_config(yaml.safe_load(saved.read_text())))
        except ValueError:
            old = None
        if old != plain:
            raise config_error(str(saved), "holds another dataset config; collect into a new --out, or delete it")
    else:
        saved.write_text(yaml.safe_dump(plain, sort_keys=False))
    remove_partial(root)
    return root


def collect(root: str | Path, cfg: DatasetConfig, workers: int = 1, show_progress: bool = True,
            on_cell: Callable[[int], None] | None = None, driver_loader: DriverLoader | None = None,
            backend: str = "local", address: str | None = None) -> dict[str, Any]:
    """Collect every missing episode of ``cfg`` into ``root`` and write the card; returns it.
    ``driver_loader`` loads ``cfg.driver.policy`` (required when it is set). ``backend``: local
    processes (``workers`` at once) or Ray tasks (:mod:`drivesim.dataset.backends`)."""
    from tqdm import tqdm

    from drivesim.dataset.card import write_card

    root = prepare_root(root, cfg)
    keys = cfg.episode_keys()
    # a job per cell and traffic density: each needs an env of its own anyway, and a one-town
    # collection of many seeds keeps every worker busy
    cells: dict[tuple[str, str, int, float | None], list[int]] = {}
    for task, town, start, seed in keys:
        cells.setdefault((task, town, start, cfg.density_of(town, seed)), []).append(seed)
    plain = to_plain(cfg)
    _require_loader(cfg, driver_loader)  # before any worker starts
    jobs = [(str(root), plain, task, town, start, seeds, driver_loader)
            for (task, town, start, _), seeds in cells.items()]
    wanted = {episode_name(*k) + SUFFIX for k in keys}

    def done() -> int:
        return sum(p.name in wanted for p in list_episodes(root))

    existing = {p.name for p in list_episodes(root)}
    before = done()
    bar = tqdm(total=len(keys), initial=before, unit="ep", desc="dataset", disable=not show_progress,
               dynamic_ncols=True)
    t0 = time.time()
    run_cells(collect_cell, jobs, workers, backend, address, on_cell, tick=lambda: bar.update(done() - bar.n))
    bar.update(done() - bar.n)
    bar.close()
    new = [p for p in list_episodes(root) if p.name not in existing]
    return write_card(root, wall_seconds=time.time() - t0, new_episodes=new)
