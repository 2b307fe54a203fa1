"""Soft Actor-Critic over the fusion model: networks, replay, runner, checkpoints, data-parallel.

``OffPolicyRunner(env, train_cfg, log_dir, device)`` is the entry point; ``train_cfg`` is a
nested dict (see ``runner.DEFAULT_TRAIN_CFG``) whose sections name their ``class_name``.
"""
from policies.rl.checkpoint import CheckpointError
from policies.rl.gym_env import GymnasiumVecEnv
from policies.rl.networks import SACActorCritic
from policies.rl.replay import ReplayBuffer
from policies.rl.runner import DEFAULT_TRAIN_CFG, OffPolicyRunner, train_config
from policies.rl.sac import SAC, NonFiniteLossError

__all__ = ["CheckpointError", "DEFAULT_TRAIN_CFG", "GymnasiumVecEnv", "NonFiniteLossError", "OffPolicyRunner",
           "ReplayBuffer", "SAC", "SACActorCritic", "train_config"]
