"""drivesim environments, registered with ManiSkill (and thereby gymnasium) on import."""
from mani_skill.utils.registration import register_env

from drivesim.envs.base import DriveSimBaseEnv


@register_env("DriveSim-Empty-v0", max_episode_steps=1000)
class DriveSimEmptyEnv(DriveSimBaseEnv):
    """Flat empty ground (plus optional ``world.boxes``): the sensor/dynamics test bed.

    **Description**: the ego drives on an unbounded flat plane; nothing to reach.
    **Randomizations**: none (start at the origin heading +x, straight route).
    **Success / termination**: none; truncated after 1000 steps (50 s).
    **Reward**: zero.
    """


# The town tasks register themselves on import (after the base classes above exist).
from drivesim.envs.follow import FollowEnv  # noqa: E402
from drivesim.envs.lane_keep import LaneKeepEnv  # noqa: E402
from drivesim.envs.navigate import NavigateEnv  # noqa: E402

from drivesim.envs.gym_spec import keep_gymnasium_conventions  # noqa: E402

for _env_id in ("DriveSim-Empty-v0", "DriveSim-LaneKeep-v0", "DriveSim-Follow-v0", "DriveSim-Navigate-v0"):
    keep_gymnasium_conventions(_env_id)  # gym.make(env.spec) and gym.make_vec(id, num_envs=N) work

__all__ = ["DriveSimBaseEnv", "DriveSimEmptyEnv", "LaneKeepEnv", "FollowEnv", "NavigateEnv"]
