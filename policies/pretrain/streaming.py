"""BC over datasets larger than memory: the sensor frames stay in the shards.

:class:`StreamingDrivingDataset` keeps what is small in memory (actions, labels, the state
vector: tens of bytes a frame) and decodes the sensor frames (images, depth, LiDAR: tens of KiB
a frame) from the shards when a batch needs them, holding at most ``2 × window`` decoded
episodes. An epoch's order is a block shuffle, as streaming loaders (WebDataset's shuffle
buffer, tf.data's interleave) do: the episodes in a random order, ``window`` of them at a time,
their frames shuffled together. So memory does not grow with the dataset, and each batch mixes
``window`` episodes.
"""
from __future__ import annotations

import os
from collections import OrderedDict
from typing import Any, Sequence

import numpy as np
import torch

from drivesim.dataset import read_episode, select_state
from policies.pretrain.driving import stack_labels
from policies.rl.augment import augment_images

SMALL_GROUPS = ("state",)  # kept in memory with the actions and labels


class StreamingDrivingDataset:
    """The interface of :class:`~policies.pretrain.driving.DrivingDataset` that BC training and
    evaluation use (``len``, ``action``, ``labels``, ``groups``, :meth:`obs_spec`,
    :meth:`epoch_order`, :meth:`batch`), with the sensor frames streamed from ``episodes``."""

    def __init__(self, episodes: Sequence[str | os.PathLike], groups: Sequence[str] | None = None,
                 random_shift_pad: int = 0, state_layout: Sequence[str] | None = None, window: int = 8):
        if not episodes:
            raise ValueError("StreamingDrivingDataset: no episodes (check the dataset folder and the filters)")
        if window < 1:
            raise ValueError(f"stream_window: must be >= 1, got {window}")
        self.paths = [str(p) for p in episodes]
        self.random_shift_pad, self.window, self.state_layout = int(random_shift_pad), int(window), state_layout
        first = self._decode(0)
        self.groups = tuple(groups) if groups is not None else tuple(sorted(first))
        missing = [g for g in self.groups if g not in first]
        if missing:
            raise ValueError(f"{self.paths[0]}: has no sensor group {missing} (it holds {sorted(first)})")
        self._spec = {g: (tuple(first[g].shape[1:]), first[g].dtype) for g in self.groups}
        self._large = tuple(g for g in self.groups if g not in SMALL_GROUPS)
        small = [read_episode(p, obs_groups=SMALL_GROUPS) for p in self.paths]
        if state_layout is not None and "state" in self.groups:
            for p, ep in zip(self.paths, small):
                select_state(ep, state_layout, p)
        self.metas = [ep["meta"] for ep in small]
        lengths = torch.tensor([len(ep["action"]) for ep in small])
        self.offsets = torch.cat([torch.zeros(1, dtype=torch.long), lengths.cumsum(0)])
        self.episode_index = torch.repeat_interleave(torch.arange(len(small)), lengths)
        self.action = torch.from_numpy(np.concatenate([ep["action"] for ep in small])).float()
        self.labels = stack_labels(small)
        self.noisy = torch.from_numpy(np.concatenate([ep["noisy"] for ep in small]))
        self.small = {g: torch.from_numpy(np.concatenate([ep["obs"][g] for ep in small])).float()
                      for g in self.groups if g in SMALL_GROUPS}
        self._cache: OrderedDict[int, dict[str, torch.Tensor]] = OrderedDict()
        self.decoded = 1  # episodes decoded so far (the first, for the spec): what a test counts

    def __len__(self) -> int:
        return len(self.action)

    def obs_spec(self) -> dict[str, tuple[tuple[int, ...], torch.dtype]]:
        return dict(self._spec)

    def _decode(self, episode: int) -> dict[str, torch.Tensor]:
        ep = read_episode(self.paths[episode], obs_groups=None if not hasattr(self, "_large") else self._large)
        if self.state_layout is not None and "state" in ep["obs"]:
            select_state(ep, self.state_layout, self.paths[episode])
        out = {}
        for g, v in ep["obs"].items():
            t = torch.from_numpy(v)
            out[g] = t.float() if t.is_floating_point() else t  # float16 on disk; the encoders take float32
        return out

    def _episode(self, episode: int) -> dict[str, torch.Tensor]:
        if episode in self._cache:
            self._cache.move_to_end(episode)
            return self._cache[episode]
        frames = self._decode(episode)
        self.decoded += 1
        self._cache[episode] = frames
        while len(self._cache) > 2 * self.window:  # the window being read and the next one
            self._cache.popitem(last=False)
        return frames

    def epoch_order(self, gen: torch.Generator, weights: torch.Tensor | None = None) -> torch.Tensor:
        """Episodes in a random order, ``window`` at a time; within a window its frames shuffled
        (or, with ``weights``, as many draws by weight as it has frames)."""
        blocks = []
        episodes = torch.randperm(len(self.paths), generator=gen)
        for start in range(0, len(episodes), self.window):
            frames = torch.cat([torch.arange(self.offsets[e], self.offsets[e + 1])
                                for e in episodes[start:start + self.window].tolist()])
            if weights is None:
                blocks.append(frames[torch.randperm(len(frames), generator=gen)])
            else:
                blocks.append(frames[torch.multinomial(weights[frames], len(frames), replacement=True, generator=gen)])
        return torch.cat(blocks)

    def batch(self, index: torch.Tensor) -> tuple[dict[str, torch.Tensor], torch.Tensor, dict[str, torch.Tensor]]:
        """The frames at ``index`` as one augmented batch (decoding the episodes they lie in)."""
        index = torch.as_tensor(index, dtype=torch.long)
        episode = self.episode_index[index]
        local = index - self.offsets[episode]
        obs: dict[str, Any] = {g: v[index] for g, v in self.small.items()}
        for g in self._large:
            shape, dtype = self._spec[g]
            obs[g] = torch.empty((len(index), *shape), dtype=dtype)
        for e in episode.unique().tolist():
            rows = (episode == e).nonzero()[:, 0]
            frames = self._episode(e)
            for g in self._large:
                obs[g][rows] = frames[g][local[rows]]
        obs = {g: obs[g] for g in self.groups}
        return (augment_images(obs, self.random_shift_pad), self.action[index],
                {k: v[index] for k, v in self.labels.items()})
