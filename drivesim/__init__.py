"""drivesim: multi-sensor driving environments on SAPIEN / ManiSkill3.

Importing it registers the environments with ManiSkill and gymnasium:
``gymnasium.make("DriveSim-LaneKeep-v0")`` / ``"DriveSim-Follow-v0"`` / ``"DriveSim-Empty-v0"``.
"""
__version__ = "0.2.0"

#: why the environments are not registered, on a machine without the simulator stack (None: they are)
ENVS_UNAVAILABLE: str | None = None
try:
    from drivesim import envs  # noqa: F401  (registers the environments)
except ModuleNotFoundError as e:
    # The programs that need no simulator (the SAC benchmark on a given observation layout, the
    # grids' reports) run without SAPIEN / ManiSkill; everything else needs them and says so.
    if (e.name or "").split(".")[0] not in ("sapien", "mani_skill", "open3d"):
        raise
    ENVS_UNAVAILABLE = f"{e.name.split('.')[0]} is not installed, so the DriveSim environments are not registered"
