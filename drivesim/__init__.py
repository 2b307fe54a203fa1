"""drivesim: multi-sensor driving environments on SAPIEN / ManiSkill3."""
