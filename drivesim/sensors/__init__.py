"""Sensor configs and emulation (RGB, depth, LiDAR, ego state)."""
