"""drivesim's entries in the gymnasium registry, made to keep gymnasium's own conventions.

ManiSkill registers each env for ``gym.make`` (a batched torch env, ``num_envs`` sub-envs in one
scene) and for ``gym.make_vec`` through a vector entry point that gymnasium 1.x refuses beside the
registered time-limit wrapper. :func:`keep_gymnasium_conventions` rewrites an id's spec so that

- ``gym.make(id)`` is unchanged: the batched env under :class:`BatchedTimeLimit`, and
  ``gym.make(env.spec)`` rebuilds it (the time limit records its arguments);
- ``gym.make_vec(id, num_envs=N)`` gives a gymnasium vector env of ``N`` single envs, each a plain
  numpy env (:class:`~drivesim.wrappers.SingleEnvNumpyWrapper`, one ManiSkill CPU scene each):
  ``SyncVectorEnv`` by default, ``AsyncVectorEnv`` with ``vectorization_mode="async"``;
- a process that unpickles an env factory (``AsyncVectorEnv`` with the ``spawn`` context)
  registers drivesim's ids by importing the entry point, and a process forked after its parent
  built an env is refused in one line instead of hanging.

ManiSkill's own batched vector env stays one call away: ``ManiSkillVectorEnv(gym.make(id, num_envs=N))``.
"""
from __future__ import annotations

import os
from functools import partial
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import WrapperSpec

from drivesim.maniskill_adapter import gymnasium_make_frame

TIME_LIMIT_ENTRY_POINT = "drivesim.envs.gym_spec:time_limit_for"
_MANISKILL_TIME_LIMIT = "mani_skill.utils.registration:TimeLimitWrapper"


#: the process that built a drivesim env through gymnasium (None: none has been built yet)
_built_in_pid: int | None = None


def make_drivesim_env(env_id: str, **kwargs: Any) -> gym.Env:
    """ManiSkill's ``make`` for ``env_id``, importable by name: loading it registers drivesim's ids.

    Refused in a process forked after its parent built an env: SAPIEN's renderer does not survive
    the fork and the child would hang (``AsyncVectorEnv`` forks on Linux unless told otherwise)."""
    global _built_in_pid
    from mani_skill.utils.registration import make

    import drivesim  # noqa: F401  (a spawned worker registers the envs itself)

    if _built_in_pid is not None and _built_in_pid != os.getpid():
        raise RuntimeError(f"{env_id}: cannot be built in a process forked after its parent built one "
                           "(SAPIEN hangs): start workers with 'spawn', e.g. gym.make_vec(..., "
                           "vectorization_mode='async', vector_kwargs={'context': 'spawn'})")
    env = make(env_id, **kwargs)
    _built_in_pid = os.getpid()
    return env


def building_for_make_vec() -> bool:
    """Whether this env is one of the single envs that ``gym.make_vec`` is building. gymnasium's
    ``make_vec`` builds each by calling ``gym.make`` from a local ``create_single_env`` and passes
    no other sign of it, so the call stack is read. In an ``AsyncVectorEnv`` worker that function
    arrives through cloudpickle, without its file name: only its name is compared."""
    frame = gymnasium_make_frame()
    return frame is not None and frame.f_back is not None and frame.f_back.f_code.co_name == "create_single_env"


def time_limit_for(env: gym.Env, max_episode_steps: int | None) -> gym.Env:
    """The registered wrapper of every drivesim id: the batched time limit, and for a single env
    of ``gym.make_vec`` the numpy adapter over it (a gymnasium vector env stacks numpy singles)."""
    from drivesim.envs.time_limit import BatchedTimeLimit

    limited = BatchedTimeLimit(env, max_episode_steps)
    if not building_for_make_vec():
        return limited
    from drivesim.wrappers import SingleEnvNumpyWrapper

    return SingleEnvNumpyWrapper(limited)


def keep_gymnasium_conventions(env_id: str) -> None:
    """Rewrite ``env_id``'s gymnasium spec as the module docstring says."""
    spec = gym.registry[env_id]
    spec.entry_point = partial(make_drivesim_env, env_id=env_id)
    spec.vector_entry_point = None  # gym.make_vec then vectorises single envs (SyncVectorEnv)
    spec.additional_wrappers = tuple(
        WrapperSpec("BatchedTimeLimit", TIME_LIMIT_ENTRY_POINT, dict(w.kwargs or {}))
        if w.entry_point == _MANISKILL_TIME_LIMIT else w
        for w in spec.additional_wrappers)
