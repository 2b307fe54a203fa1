"""drivesim: multi-sensor driving environments on SAPIEN / ManiSkill3.

Importing it registers the environments with ManiSkill and gymnasium:
``gymnasium.make("DriveSim-LaneKeep-v0")`` / ``"DriveSim-Follow-v0"`` / ``"DriveSim-Empty-v0"``.
"""
from drivesim import envs  # noqa: F401  (registers the environments)
