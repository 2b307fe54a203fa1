"""Typed training configs: the runner's tree (:class:`TrainConfig` with its ``algorithm``,
``policy`` and ``replay`` sections) and a training run's tree (:class:`RunConfig`: experiment,
env, train, eval), built by :func:`scenes.configtools.from_dict` like every other config.

Types and unknown keys are checked by the builder; the range checks below run when a config is
built, so ``train.algorithm.batch_size=-4`` is refused with its full dotted key before any env
or network exists. :func:`to_plain` turns a config back into YAML-ready data (``config.yaml``,
checkpoints, ``--print-config``).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import yaml

from policies.rl.prior_data import PriorDataConfig
from scenes.configtools import config_error, deep_update, from_dict, parse_overrides, require, to_plain

__all__ = ["AlgorithmConfig", "PolicyConfig", "ReplayConfig", "TrainConfig", "ExperimentConfig", "EnvConfig",
           "EvalConfig", "RunConfig", "train_config", "run_config", "load_run_config", "to_plain", "require",
           "parse_overrides", "deep_update"]

ACTIVATIONS = ("elu", "selu", "relu", "crelu", "lrelu", "tanh", "sigmoid", "softplus", "gelu", "swish", "mish",
               "identity")  # rsl_rl.utils.resolve_nn_activation
COMPACT_FLOATS = ("float16", "bfloat16", "float32")


def _at_least(prefix: str, obj: Any, minimum: int, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        require(value >= minimum, f"{prefix}.{name}", f"must be >= {minimum}, got {value}")


@dataclass
class AlgorithmConfig:
    """SAC's hyper-parameters (defaults: the paper's Table 4)."""

    class_name: str = "SAC"
    gamma: float = 0.99
    tau: float = 0.005
    actor_lr: float = 1e-4
    critic_lr: float = 1e-4
    alpha_lr: float = 1e-4
    init_temperature: float = 0.1
    target_entropy: float | str = "auto"  # "auto": -|A|
    batch_size: int = 32
    actor_update_freq: int = 1
    actor_warmup_updates: int = 0  # critic-only updates first (a pretrained actor waits for a trained critic)
    target_update_freq: int = 1
    random_shift_pad: int = 0  # DrQ image shift in pixels, 0 = off
    max_grad_norm: float = 0.0  # 0 = no clipping
    max_consecutive_nan: int = 20
    adam_betas: tuple[float, float] = (0.9, 0.999)
    bc_weight: float = 0.0  # pull the actor towards its starting (BC) actions, scaled by mean |Q| (TD3+BC)
    bc_decay_updates: int = 0  # the pull falls linearly to 0 over this many updates (0: constant)
    actor_objective: str = "sac"  # "awac": advantage-weighted likelihood of the replay's actions
    awac_lambda: float = 1.0  # AWAC's temperature: weights exp(A / lambda), normalised over the batch
    n_step: int = 1  # TD targets over n rewards along the episode (the replay stops at its end)
    fused_adam: bool = True  # torch's fused Adam kernel: the same update, 4-5x cheaper on the CPU than the loop
    compile_encoder: bool = False  # torch.compile the update's encoder passes (needs a C++ compiler)

    def validate(self, prefix: str = "algorithm") -> None:
        require(0.0 <= self.gamma <= 1.0, f"{prefix}.gamma", f"must be in [0, 1], got {self.gamma}")
        require(0.0 < self.tau <= 1.0, f"{prefix}.tau", f"must be in (0, 1], got {self.tau}")
        for name in ("actor_lr", "critic_lr", "alpha_lr", "init_temperature"):
            require(getattr(self, name) > 0, f"{prefix}.{name}", f"must be > 0, got {getattr(self, name)}")
        if isinstance(self.target_entropy, str):
            require(self.target_entropy == "auto", f"{prefix}.target_entropy",
                    f"a number or 'auto', got {self.target_entropy!r}")
        _at_least(prefix, self, 1, "batch_size", "actor_update_freq", "target_update_freq", "max_consecutive_nan",
                  "n_step")
        _at_least(prefix, self, 0, "random_shift_pad", "actor_warmup_updates", "bc_decay_updates")
        require(self.actor_objective in ("sac", "awac"), f"{prefix}.actor_objective",
                f"must be 'sac' or 'awac', got {self.actor_objective!r}")
        require(self.awac_lambda > 0, f"{prefix}.awac_lambda", f"must be > 0, got {self.awac_lambda}")
        require(self.bc_weight >= 0, f"{prefix}.bc_weight", f"must be >= 0 (0 = off), got {self.bc_weight}")
        if self.compile_encoder:
            from policies.rl.compiled import compiler_problem

            problem = compiler_problem()
            require(problem is None, f"{prefix}.compile_encoder", str(problem))
        require(self.max_grad_norm >= 0, f"{prefix}.max_grad_norm", f"must be >= 0 (0 = off), got {self.max_grad_norm}")
        for i, beta in enumerate(self.adam_betas):
            require(0.0 <= beta < 1.0, f"{prefix}.adam_betas[{i}]", f"must be in [0, 1), got {beta}")


@dataclass
class PolicyConfig:
    """The actor-critic: the fusion encoder (a named config plus overrides, a config mapping, or
    none) and the MLP heads."""

    class_name: str = "SACActorCritic"
    fusion: str | dict | None = "cpu"
    fusion_overrides: dict = field(default_factory=dict)
    latent_dim: int = 64  # projection of the fused features, 0 = none
    actor_hidden_dims: tuple[int, ...] = (256, 256)
    critic_hidden_dims: tuple[int, ...] = (256, 256)
    activation: str = "relu"
    log_std_min: float = -5.0
    log_std_max: float = 2.0
    state_key: str | None = "state"
    pretrained: str | None = None  # a BC file (bc.pt): its encoder's weights are loaded by name
    pretrained_actor: bool = False  # also start the actor from the BC file's actor
    freeze_encoder: bool = False  # keep the (pretrained) encoder fixed: SAC trains the heads only
    residual_scale: float = 0.0  # > 0: SAC learns a correction of the BC actor, at most this far (pre-tanh)
    # "command": one actor head per high-level command, chosen by the state's command one-hot (CIL)
    actor_branches: str = "none"
    # the names of the state's entries (filled in from the data or the env when left empty)
    state_layout: tuple[str, ...] = ()
    critic_layer_norm: bool = False  # LayerNorm in the critics' hidden layers (RLPD)
    # with command branches: False hides the target point from the follow branch. With no junction
    # within the command's horizon the route has one way to go, and the next plan point (up to 50 m
    # along a bend) only pulls the car across the inside of the bend
    follow_target: bool = True

    def validate(self, prefix: str = "policy") -> None:
        from policies.configs import config_from_dict, get_config

        if self.pretrained is not None:
            require(os.path.isfile(self.pretrained), f"{prefix}.pretrained", f"no such file: {self.pretrained!r}")
        require(self.pretrained is not None or not self.pretrained_actor, f"{prefix}.pretrained_actor",
                "needs policy.pretrained (the BC file to take the actor from)")
        require(self.follow_target or self.actor_branches == "command", f"{prefix}.follow_target",
                "false needs policy.actor_branches=command (it hides the target from the follow branch)")

        _at_least(prefix, self, 0, "latent_dim")
        require(self.residual_scale >= 0, f"{prefix}.residual_scale", f"must be >= 0 (0 = off), got {self.residual_scale}")
        require(self.log_std_min < self.log_std_max, f"{prefix}.log_std_min",
                f"must be < log_std_max ({self.log_std_max}), got {self.log_std_min}")
        require(self.activation in ACTIVATIONS, f"{prefix}.activation",
                f"must be one of {', '.join(ACTIVATIONS)}, got {self.activation!r}")
        for name in ("actor_hidden_dims", "critic_hidden_dims"):
            for i, width in enumerate(getattr(self, name)):
                require(width >= 1, f"{prefix}.{name}[{i}]", f"must be >= 1, got {width}")
        try:  # the fusion model's own checks, without building it
            if isinstance(self.fusion, str):
                get_config(self.fusion, self.fusion_overrides)
            elif self.fusion is not None:
                config_from_dict(self.fusion)
        except ValueError as e:
            where = "fusion" if isinstance(self.fusion, dict) or str(e).startswith("config:") else "fusion_overrides"
            raise config_error(f"{prefix}.{where}", str(e)) from None


@dataclass
class ReplayConfig:
    """The replay buffer: its capacity (``auto``: what fits ``memory_budget_gb``) and storage."""

    class_name: str = "ReplayBuffer"
    capacity: int | str = "auto"
    memory_budget_gb: float = 2.0
    compact_float: str = "float16"  # storage type of large float observations
    compact_min_elements: int = 256  # groups at least this large per step are stored compact

    def validate(self, prefix: str = "replay") -> None:
        if isinstance(self.capacity, str):
            require(self.capacity == "auto", f"{prefix}.capacity", f"an integer or 'auto', got {self.capacity!r}")
        else:
            _at_least(prefix, self, 1, "capacity")
        require(self.memory_budget_gb > 0, f"{prefix}.memory_budget_gb", f"must be > 0, got {self.memory_budget_gb}")
        require(self.compact_float in COMPACT_FLOATS, f"{prefix}.compact_float",
                f"must be one of {', '.join(COMPACT_FLOATS)}, got {self.compact_float!r}")
        _at_least(prefix, self, 0, "compact_min_elements")


@dataclass
class TrainConfig:
    """The off-policy runner: one iteration collects ``num_steps_per_env`` steps of every env, then
    takes ``updates_per_step`` gradient steps per collected transition."""

    class_name: str = "OffPolicyRunner"
    seed: int = 0
    num_steps_per_env: int = 1
    updates_per_step: float = 1.0
    random_steps: int = 1000  # uniform random actions for the first env steps (all envs)
    learning_starts: int = 1000  # transitions in the buffer before updating (also after a resume)
    save_interval: int = 100  # iterations between checkpoints
    keep_checkpoints: int = 3
    save_replay: bool = False  # also write checkpoints/replay.pt so a resume can update at once
    log_interval: int = 10  # iterations between metric rows
    stats_window: int = 10  # episodes averaged for return_mean / route completion
    check_sync: bool = False  # distributed: assert identical parameters on all ranks after every update
    # torch intra-op threads while updating (0: keep the process's count). The env steps with its
    # own count (its torch_threads kwarg, 1 by default, as more threads fight the renderer's)
    update_threads: int = 0
    # collect each iteration's env steps in a background thread while the updates run
    # (policies/rl/overlap.py): rendering and learning at once, not bit-reproducible;
    # the updates then run with the process's thread count
    overlap_collection: bool = False
    algorithm: AlgorithmConfig = field(default_factory=AlgorithmConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    prior_data: PriorDataConfig = field(default_factory=PriorDataConfig)

    def validate(self, prefix: str = "") -> None:
        at = f"{prefix}." if prefix else ""
        _at_least(prefix or "train", self, 1, "num_steps_per_env", "save_interval", "log_interval", "stats_window")
        _at_least(prefix or "train", self, 0, "random_steps", "learning_starts", "keep_checkpoints", "seed",
                  "update_threads")
        require(self.updates_per_step >= 0, f"{at}updates_per_step", f"must be >= 0, got {self.updates_per_step}")
        self.algorithm.validate(f"{at}algorithm")
        self.policy.validate(f"{at}policy")
        self.replay.validate(f"{at}replay")
        self.prior_data.validate(f"{at}prior_data")
        require(not self.prior_data.paths or self.policy.freeze_encoder, f"{at}prior_data.paths",
                "needs policy.freeze_encoder (prior transitions are stored as the frozen encoder's features)")
        require(self.policy.residual_scale == 0 or self.policy.pretrained_actor, f"{at}policy.residual_scale",
                "needs policy.pretrained_actor (the BC actor is the base the residual corrects)")
        require(self.algorithm.bc_weight == 0 or self.policy.pretrained_actor, f"{at}algorithm.bc_weight",
                "needs policy.pretrained_actor (the pull is towards the BC actor's actions)")


def _fix_top_level_keys(error: ValueError, prefix: str) -> ValueError:
    """``train.x`` keys when the runner config sits at the top (``prefix`` empty)."""
    return error if prefix else ValueError(str(error).removeprefix("train."))


def train_config(data: Mapping[str, Any] | TrainConfig | None, prefix: str = "") -> TrainConfig:
    """The runner config from plain data (unknown keys, types and ranges checked, keys named
    under ``prefix``)."""
    try:
        return from_dict(TrainConfig, data, prefix)
    except ValueError as e:
        raise _fix_top_level_keys(e, prefix) from None


@dataclass
class ExperimentConfig:
    """Where the run goes and how long it runs (in iterations; ``max_minutes`` is a safety stop)."""

    name: str = "run"
    run_dir: str = "runs"
    iterations: int = 1000
    max_minutes: float = 0.0  # wall-clock cap, 0 = none
    device: str = "auto"
    torch_threads: int = 1

    def validate(self, prefix: str = "experiment") -> None:
        _at_least(prefix, self, 1, "iterations", "torch_threads")
        require(self.max_minutes >= 0, f"{prefix}.max_minutes", f"must be >= 0 (0 = no limit), got {self.max_minutes}")
        require(self.device in ("auto", "cpu", "cuda") or self.device.startswith("cuda:"), f"{prefix}.device",
                f"must be auto, cpu, cuda or cuda:N, got {self.device!r}")


@dataclass
class EnvConfig:
    """The environment: a gymnasium id and its kwargs (checked by the env before it builds a scene)."""

    id: str = "DriveSim-LaneKeep-v0"
    num_envs: int = 1
    kwargs: dict = field(default_factory=dict)

    def validate(self, prefix: str = "env") -> None:
        _at_least(prefix, self, 1, "num_envs")


@dataclass
class EvalConfig:
    """The evaluation table at the end of a run: the trained policy beside the baselines."""

    enabled: bool = True
    towns: tuple[str, ...] = ("Town01",)
    starts: tuple[int, ...] = (1, 2, 3, 4)
    episodes: int = 1
    max_episode_steps: int = 1200  # 0 = the env's own limit
    baselines: tuple[str, ...] = ("random", "expert")
    env_kwargs: dict = field(default_factory=dict)
    video: bool = False  # an MP4 (chase camera) of the trained policy's first episode per cell, in <run>/videos
    workers: int = 1  # cells in this many processes (videos run in one)

    def validate(self, prefix: str = "eval") -> None:
        _at_least(prefix, self, 1, "episodes", "workers")
        _at_least(prefix, self, 0, "max_episode_steps")
        for i, start in enumerate(self.starts):
            require(1 <= start <= 4, f"{prefix}.starts[{i}]", f"must be 1-4, got {start}")


@dataclass
class RunConfig:
    """A training run, as ``drivesim-train`` reads it from YAML."""

    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)

    def validate(self, prefix: str = "") -> None:
        self.experiment.validate("experiment")
        self.env.validate("env")
        self.train.validate("train")
        self.eval.validate("eval")


def run_config(data: Mapping[str, Any] | RunConfig | None) -> RunConfig:
    """A run config from plain data; every error names its dotted key (``train.algorithm.tau``)."""
    return from_dict(RunConfig, data)


def load_run_config(path: str | os.PathLike, overrides: list[str] | None = None) -> RunConfig:
    """Defaults <- the YAML file at ``path`` <- dotted ``overrides``, checked."""
    try:
        with open(path) as f:
            data = yaml.safe_load(f) or {}
    except yaml.YAMLError as e:  # a python tag among them: safe_load refuses to build the object
        first = str(e).splitlines()
        raise ValueError(f"{path}: not a plain YAML config ({' '.join(line.strip() for line in first[:2])})") from None
    require(isinstance(data, dict), str(path), "the config file must hold a mapping")
    return run_config(deep_update(data, parse_overrides(overrides or [])))


def section_kwargs(section: Any) -> tuple[str, dict[str, Any]]:
    """``(class_name, constructor kwargs)`` of an ``algorithm`` / ``policy`` / ``replay`` section."""
    kwargs = to_plain(section)
    return kwargs.pop("class_name"), kwargs
