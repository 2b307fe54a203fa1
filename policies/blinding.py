"""Sensors blinded at test time: a policy whose chosen observation groups are held at their first
frame of each episode, so the drop in its score shows what it reads from them (a frozen frame,
not a blank one: the input stays in the range the model knows).

A policy spec ``SPEC#blind=rgb,depth`` names ``SPEC`` with those groups blinded;
``drivesim-eval --blind rgb depth`` adds such a row for each learned policy and group.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence

MARK = "#blind="


def split_blind(spec: str) -> tuple[str, tuple[str, ...]]:
    """``(base spec, blinded groups)`` of a spec (no groups: not blinded)."""
    if MARK not in spec:
        return spec, ()
    base, groups = spec.split(MARK, 1)
    return base, tuple(g for g in groups.split(",") if g)


def blinded_spec(spec: str, groups: Sequence[str]) -> str:
    return f"{spec}{MARK}{','.join(groups)}"


def blinded_items(items: Sequence[str], groups: Sequence[str], label_of: Callable[[str], tuple[str, str]],
                  baselines: Sequence[str]) -> list[str]:
    """``items`` (``--policy``) and, for each learned policy and group, ``label-blind-group=spec#blind=group``."""
    extra = []
    for item in items:
        label, spec = label_of(item)
        if spec not in baselines:
            extra += [f"{label}-blind-{g}={blinded_spec(spec, [g])}" for g in groups]
    return [*items, *extra]


def check_groups(groups: Sequence[str], sensors: Mapping[str, Any] | None, source: str) -> None:
    """Each group must be an observation group the policy reads (``ValueError`` naming it)."""
    from drivesim.sensors.suite import SensorSuiteConfig

    enabled = SensorSuiteConfig.from_dict(sensors).enabled
    for group in groups:
        if group not in enabled:
            raise ValueError(f"--blind: {group!r} is not a sensor {source} reads (it reads: {', '.join(enabled)})")


class BlindedPolicy:
    """``policy`` with ``groups`` of the observation held at their first frame of each episode.
    Picklable when ``policy`` is (the held frames are not sent)."""

    def __init__(self, policy: Callable[[Any, Any], Any], groups: Sequence[str]):
        self.policy, self.groups = policy, tuple(groups)
        self._held: dict[str, Any] = {}

    def reset_episode(self, episode_seed: int) -> None:
        self._held = {}
        if hasattr(self.policy, "reset_episode"):
            self.policy.reset_episode(episode_seed)

    def __call__(self, obs: Mapping[str, Any], env: Any) -> Any:
        for group in self.groups:
            if group not in self._held:
                self._held[group] = obs[group].clone()
        return self.policy({**obs, **self._held}, env)

    def __getstate__(self) -> dict:
        return {"policy": self.policy, "groups": self.groups, "_held": {}}
