"""A town env over several towns: ``town=[...]`` draws one of them at each full reset and rebuilds
the scene there (ManiSkill's reconfigure, about a second; each town's geometry is built once and
cached), so one env trains across the training towns as CARLA's ``client.load_world`` would.

The draw comes from the reset's seed when it has one (the same seed, the same town), else from the
pool's own generator, seeded by the first seeded reset: an env's sequence of towns is reproducible.
A partial reset (some envs of a batch) keeps the town the batch shares.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from scenes import Town, load_town, resolve_spec
from scenes.configtools import config_error

POOL_SALT = 0x70  # the pool's draw is a stream of its own beside the episode's


class TownPoolMixin:
    """``town`` given as a list: the pool's towns, drawn per full reset (see the module)."""

    town_pool: tuple[str, ...] = ()

    def _first_town(self, town: Any) -> Town:
        """The town to build first (a pool's first), each of a pool's names checked here."""
        names = list(town) if isinstance(town, (list, tuple)) else [town]
        if not names:
            raise config_error("town", "an empty list: name at least one town")
        specs = []
        for i, name in enumerate(names):
            try:
                specs.append(resolve_spec(name))
            except (ValueError, OSError) as exc:
                raise config_error("town" if len(names) == 1 and not isinstance(town, list) else f"town[{i}]",
                                   str(exc)) from None
        self.town_pool = tuple(names) if isinstance(town, (list, tuple)) else ()
        self._pool_specs, self._pool_index = specs, 0
        self._pool_rng: np.random.Generator | None = None
        return load_town(specs[0])

    def _pool_pick(self, seed: Any) -> int:
        if seed is not None:
            first = int(np.atleast_1d(seed)[0])
            if self._pool_rng is None:
                self._pool_rng = np.random.default_rng([first, POOL_SALT, 1])
            return int(np.random.default_rng([first, POOL_SALT]).integers(len(self.town_pool)))
        if self._pool_rng is None:
            self._pool_rng = np.random.default_rng([0, POOL_SALT, 1])
        return int(self._pool_rng.integers(len(self.town_pool)))

    def reset(self, seed: Any = None, options: dict | None = None):
        options = dict(options or {})
        if self.town_pool and options.get("env_idx") is None:
            k = self._pool_pick(seed)
            if k != self._pool_index:
                self.town, self._pool_index = load_town(self._pool_specs[k]), k
                options["reconfigure"] = True
        return super().reset(seed=seed, options=options)
