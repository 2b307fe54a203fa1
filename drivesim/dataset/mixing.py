"""Who executes each step of a DAgger episode: the expert or the learned driver.

Two rules. ``step`` is DAgger's (Ross et al. 2011): each step the expert drives with probability
beta. Mixed per step, the expert corrects every other step or so, and the car stays near the
expert's line: the data rarely holds the states where the driver's own errors take it.
``takeover`` is the human-gated rule of HG-DAgger (Kelly et al. 2019): the driver keeps the
car until it leaves the lane's centre by ``lateral_m``, turns away from the lane's heading by
``heading_rad``, drives ``overspeed`` m/s faster than the expert's target speed (which brakes
comfortably for the curve, the red light or the car ahead), or stands still where the expert
would drive for ``stall_steps`` steps; then
the expert drives ``hold_steps`` steps and gives the car back. So the data holds the driver's
drift up to the threshold and the expert's recovery from it, and an episode goes on past the
first error instead of ending in a collision. Outside a takeover, beta still applies (0: the
driver executes every step it is not taken over).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenes.configtools import require

MIXINGS = ("step", "takeover")


@dataclass
class TakeoverConfig:
    """When the expert takes the car (any one condition), and for how long it keeps it."""

    lateral_m: float = 1.0  # |lateral error| beyond which the expert takes over
    heading_rad: float = 0.35  # |heading error| beyond which the expert takes over
    overspeed: float = 3.0  # m/s above the expert's target speed at which the expert takes over
    stall_steps: int = 50  # consecutive steps the car stands while the expert's target speed is not 0
    stall_speed: float = 0.3  # m/s: below it the car counts as standing
    hold_steps: int = 20  # steps the expert drives once it took over

    def validate(self, prefix: str = "takeover") -> None:
        for name in ("lateral_m", "heading_rad", "overspeed", "stall_speed"):
            value = getattr(self, name)
            require(value > 0.0, f"{prefix}.{name}", f"must be > 0, got {value}")
        for name in ("stall_steps", "hold_steps"):
            value = getattr(self, name)
            require(value >= 1, f"{prefix}.{name}", f"must be >= 1, got {value}")


class DriverMixer:
    """Per-step choice ``expert_drives(labels)`` for one episode; its draws come
    from ``rng`` only, so an episode's mixing depends on its seed and the states it reaches."""

    def __init__(self, mixing: str, expert_probability: float, takeover: TakeoverConfig,
                 rng: np.random.Generator):
        self.mixing, self.beta, self.takeover, self.rng = mixing, expert_probability, takeover, rng
        self.hold = 0  # steps of the current takeover still to drive
        self.standing = 0  # consecutive steps the car has stood while the expert would drive
        self.takeovers = 0  # takeovers so far (``causes``: by the condition that called the expert in)
        self.causes = {"lateral": 0, "heading": 0, "overspeed": 0, "stall": 0}

    def expert_drives(self, labels: dict[str, np.ndarray]) -> bool:
        """Whether the expert's action is executed at this step (``labels``: this step's
        :func:`drivesim.dataset.labels.step_labels` and the expert's ``target_speed``, scalars)."""
        if self.mixing == "takeover":
            cause = self._trigger(labels)
            if self.hold == 0 and cause is not None:
                self.hold = self.takeover.hold_steps
                self.takeovers += 1
                self.causes[cause] += 1
                self.standing = 0
            if self.hold > 0:
                self.hold -= 1
                return True
        return bool(self.rng.random() < self.beta)

    def _trigger(self, labels: dict[str, np.ndarray]) -> str | None:
        """The first condition that calls the expert in at this step, or None."""
        cfg, target_speed = self.takeover, float(labels["target_speed"])
        stopped = float(labels["speed"]) < cfg.stall_speed and target_speed >= cfg.stall_speed
        self.standing = self.standing + 1 if stopped else 0
        if abs(float(labels["lateral_error"])) > cfg.lateral_m:
            return "lateral"
        if abs(float(labels["heading_error"])) > cfg.heading_rad:
            return "heading"
        if float(labels["speed"]) - target_speed > cfg.overspeed:
            return "overspeed"
        if self.standing >= cfg.stall_steps:
            return "stall"
        return None

    def summary(self) -> dict[str, int]:
        """Takeovers of the episode, in all and by cause (its shard's metadata)."""
        return {"takeovers": self.takeovers, **{f"takeovers_{k}": v for k, v in self.causes.items()}}
