"""Gridlock detection for the NPC traffic: NPCs standing still for longer than a limit."""
from __future__ import annotations

import torch

from drivesim.world.traffic import Traffic

#: below this speed (m/s) an NPC counts as standing
STANDING_SPEED = 0.1


class GridlockWatch:
    """Watches a :class:`~drivesim.world.traffic.Traffic` step by step. An NPC that stands for longer
    than ``limit_s`` simulated seconds is one gridlock event; it is counted once, and again
    only after it has moved. Without traffic lights nothing legitimately
    holds a car that long. A car behind a moving leader gets going within seconds, and a
    junction is held only while another car crosses it."""

    def __init__(self, traffic: Traffic, dt: float, limit_s: float = 60.0) -> None:
        self.traffic, self.dt, self.limit_steps = traffic, float(dt), int(round(limit_s / dt))
        self.standing = torch.zeros_like(traffic.v, dtype=torch.long)
        self.counted = torch.zeros_like(traffic.v, dtype=torch.bool)
        self.events = 0
        self.longest_stop_s = 0.0

    def update(self) -> int:
        """Call after each traffic step; returns the new gridlock events of this step."""
        tr = self.traffic
        still = (tr.v < STANDING_SPEED) & tr.active
        self.standing = torch.where(still, self.standing + 1, torch.zeros_like(self.standing))
        self.counted &= still
        new = (self.standing > self.limit_steps) & ~self.counted
        self.counted |= new
        added = int(new.sum())
        self.events += added
        self.longest_stop_s = max(self.longest_stop_s, float(self.standing.max()) * self.dt)
        return added
