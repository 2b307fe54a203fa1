"""Soft Actor-Critic over the fusion model: networks, replay, runner, checkpoints, data-parallel.

``OffPolicyRunner(env, train_cfg, log_dir, device)`` is the entry point; ``train_cfg`` is a
:class:`TrainConfig` (or plain data for one) whose sections name their ``class_name``.
"""
from policies.rl.checkpoint import CheckpointError
from policies.rl.config import RunConfig, TrainConfig, train_config
from policies.rl.gym_env import GymnasiumVecEnv
from policies.rl.networks import SACActorCritic
from policies.rl.replay import ReplayBuffer
from policies.rl.runner import OffPolicyRunner
from policies.rl.sac import SAC, NonFiniteLossError

__all__ = ["CheckpointError", "GymnasiumVecEnv", "NonFiniteLossError", "OffPolicyRunner", "ReplayBuffer",
           "RunConfig", "SAC", "SACActorCritic", "TrainConfig", "train_config"]
