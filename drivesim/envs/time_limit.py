"""The batched time limit of drivesim's envs, recreatable from ``env.spec``.

ManiSkill registers each env with its own ``TimeLimitWrapper`` as an additional wrapper: it
truncates per sub-env as a batched tensor and removes the scalar ``gymnasium.wrappers.TimeLimit``
that ``gym.make`` adds beneath it. That wrapper does not record its arguments, so
``gym.make(env.spec)`` cannot rebuild the env. :class:`BatchedTimeLimit` is the same wrapper
recording its arguments (gymnasium's ``RecordConstructorArgs``);
:func:`drivesim.envs.gym_spec.keep_gymnasium_conventions` puts it in place of ManiSkill's in the
gymnasium registry.
"""
from __future__ import annotations

import gymnasium as gym
from gymnasium.utils import RecordConstructorArgs
from mani_skill.utils.registration import TimeLimitWrapper

from drivesim.maniskill_adapter import requested_max_episode_steps


class BatchedTimeLimit(TimeLimitWrapper, RecordConstructorArgs):
    """ManiSkill's batched time limit, with ``max_episode_steps`` recorded in ``env.spec``.

    As ManiSkill's: when ``gym.make`` builds it, a ``max_episode_steps`` given to that call wins
    over the registered one, and the scalar ``TimeLimit`` beneath is taken out."""

    def __init__(self, env: gym.Env, max_episode_steps: int | None):
        requested = requested_max_episode_steps()
        if requested is not None:
            max_episode_steps = requested
        # gym.make applies its scalar TimeLimit just before the registered wrappers: this replaces it
        gym.Wrapper.__init__(self, env.env if isinstance(env, gym.wrappers.TimeLimit) else env)
        RecordConstructorArgs.__init__(self, max_episode_steps=max_episode_steps)
        self._max_episode_steps = max_episode_steps
