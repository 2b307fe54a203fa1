"""The batched time limit of drivesim's envs, recreatable from ``env.spec``.

ManiSkill registers each env with its own ``TimeLimitWrapper`` as an additional wrapper: it
truncates per sub-env as a batched tensor and removes the scalar ``gymnasium.wrappers.TimeLimit``
that ``gym.make`` adds beneath it. That wrapper does not record its arguments, so
``gym.make(env.spec)`` cannot rebuild the env. :class:`BatchedTimeLimit` is the same wrapper
recording its arguments (gymnasium's ``RecordConstructorArgs``), and :func:`use_recreatable_time_limit`
puts it in place of ManiSkill's in the gymnasium registry.
"""
from __future__ import annotations

import sys
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import WrapperSpec
from gymnasium.utils import RecordConstructorArgs
from mani_skill.utils.registration import TimeLimitWrapper

ENTRY_POINT = "drivesim.envs.time_limit:BatchedTimeLimit"


class BatchedTimeLimit(TimeLimitWrapper, RecordConstructorArgs):
    """ManiSkill's batched time limit, with ``max_episode_steps`` recorded in ``env.spec``.

    As ManiSkill's: when ``gym.make`` builds it, a ``max_episode_steps`` given to that call wins
    over the registered one, and the scalar ``TimeLimit`` beneath is taken out."""

    def __init__(self, env: gym.Env, max_episode_steps: int | None):
        maker = sys._getframe(1)  # gym.make, when it applies the registered wrappers
        if maker.f_code.co_name == "make" and maker.f_locals.get("max_episode_steps") is not None:
            max_episode_steps = maker.f_locals["max_episode_steps"]
        gym.Wrapper.__init__(self, _without_scalar_limit(env))
        RecordConstructorArgs.__init__(self, max_episode_steps=max_episode_steps)
        self._max_episode_steps = max_episode_steps


def _without_scalar_limit(env: gym.Env) -> gym.Env:
    """``env`` with a ``gymnasium.wrappers.TimeLimit`` in its chain cut out (the batched limit
    replaces it); the wrappers above it are kept."""
    if isinstance(env, gym.wrappers.TimeLimit):
        return env.env
    outer: Any = env
    while isinstance(getattr(outer, "env", None), gym.Env):
        if isinstance(outer.env, gym.wrappers.TimeLimit):
            outer.env = outer.env.env
            break
        outer = outer.env
    return env


def use_recreatable_time_limit(env_id: str) -> None:
    """Replace ManiSkill's time-limit wrapper in ``env_id``'s gymnasium spec by :class:`BatchedTimeLimit`."""
    spec = gym.registry[env_id]
    spec.additional_wrappers = tuple(
        WrapperSpec("BatchedTimeLimit", ENTRY_POINT, dict(w.kwargs or {}))
        if w.entry_point == "mani_skill.utils.registration:TimeLimitWrapper" else w
        for w in spec.additional_wrappers)
