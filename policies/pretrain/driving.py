"""A torch ``Dataset`` over drivesim expert datasets (``drivesim-render dataset``): frames with
the expert's clean action and the per-step labels, batched with the same random-shift
augmentation SAC's update uses (:func:`policies.rl.augment.augment_images`)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from drivesim.dataset import list_episodes, read_episode, read_meta, select_state
from policies.rl.augment import augment_images

def stack_labels(episodes: Sequence[dict[str, Any]]) -> dict[str, torch.Tensor]:
    """The labels every one of ``episodes`` records, concatenated (a label added to the collection
    later is absent from older episodes; ``drivesim-pretrain`` refuses such data for a head that needs it)."""
    names = [k for k in episodes[0]["labels"] if all(k in ep["labels"] for ep in episodes)]
    return {k: torch.from_numpy(np.concatenate([ep["labels"][k] for ep in episodes])) for k in names}


def select_episodes(root: str | os.PathLike, towns: Iterable[str] | None = None, tasks: Iterable[str] | None = None,
                    seeds: Iterable[int] | None = None) -> list[Path]:
    """The episode shards under ``root`` whose town / task / seed is among the given ones."""
    towns, tasks, seeds = (set(x) if x is not None else None for x in (towns, tasks, seeds))
    out = []
    for p in list_episodes(root):
        m = read_meta(p)
        if (towns is None or m["town"] in towns) and (tasks is None or m["task"] in tasks) and \
                (seeds is None or m["seed"] in seeds):
            out.append(p)
    return out


def first_per_town(paths: Sequence[Path], k: int) -> list[Path]:
    """The episodes of the ``k`` lowest seeds of each town (and task) among ``paths``, whichever
    folders they lie in: a nested subset, so ``k`` episodes per town of several collections."""
    if k < 1:
        raise ValueError(f"--per-town: must be >= 1, got {k}")
    by_town: dict[tuple[str, str], list[tuple[int, str, Path]]] = {}
    for p in paths:
        m = read_meta(p)
        by_town.setdefault((m["task"], m["town"]), []).append((int(m["seed"]), str(p), p))
    kept = [p for group in by_town.values() for _, _, p in sorted(group)[:k]]
    return sorted(kept, key=str)


def split_episodes(paths: Sequence[Path], val_fraction: float, seed: int = 0) -> tuple[list[Path], list[Path]]:
    """Whole episodes (never frames of one episode on both sides) into train / validation."""
    order = np.random.default_rng(seed).permutation(len(paths))
    n_val = int(round(val_fraction * len(paths))) if len(paths) > 1 else 0
    n_val = min(max(n_val, 1 if val_fraction > 0 and len(paths) > 1 else 0), len(paths) - 1)
    val = sorted(paths[i] for i in order[:n_val])
    return sorted(p for p in paths if p not in val), val


def widen(obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Float groups as float32 (the encoders' input); others as they are."""
    return {g: v.float() if v.is_floating_point() else v for g, v in obs.items()}


class DrivingDataset(Dataset):
    """All frames of ``episodes`` in memory (decompressed once; float groups such as depth and
    LiDAR kept as stored, float16, and widened per batch). An item is ``(obs, action,
    labels)``: ``obs`` per sensor group in the env's layout (rgb (H, W, 3) uint8, depth (H, W),
    lidar (N, 3), state (D,) float32), ``action`` (2,) the expert's clean action, ``labels`` the
    per-step labels. :meth:`collate` stacks a batch and applies the SAC augmentation.
    ``state_layout`` keeps only those state entries, by name (:func:`select_state`)."""

    def __init__(self, episodes: Sequence[str | os.PathLike], groups: Sequence[str] | None = None,
                 random_shift_pad: int = 0, state_layout: Sequence[str] | None = None):
        if not episodes:
            raise ValueError("DrivingDataset: no episodes (check the dataset folder and the town / task filters)")
        self.random_shift_pad = int(random_shift_pad)
        self.groups: tuple[str, ...] = ()
        obs: dict[str, np.ndarray] = {}
        kept: list[dict[str, Any]] = []  # each episode without its frames
        total, at = sum(int(read_meta(p)["steps"]) for p in episodes), 0
        # each episode decoded, copied into arrays allocated once and dropped before the next: the
        # peak is the frames plus one episode (joining decoded episodes needed about 1.6x the frames)
        for p in episodes:
            ep = read_episode(p)
            if state_layout is not None:
                select_state(ep, state_layout, p)
            if not obs:
                self.groups = tuple(groups) if groups is not None else tuple(sorted(ep["obs"]))
            missing = [g for g in self.groups if g not in ep["obs"]]
            if missing:
                raise ValueError(f"{p}: has no sensor group {missing} (it holds {sorted(ep['obs'])})")
            steps = int(ep["meta"]["steps"])
            for g in self.groups:
                frames = ep["obs"].pop(g)
                if g not in obs:
                    obs[g] = np.empty((total, *frames.shape[1:]), frames.dtype)
                if frames.shape[1:] != obs[g].shape[1:] or len(frames) != steps:
                    raise ValueError(f"{p}: {g} frames {frames.shape} do not match the other episodes' "
                                     f"{obs[g].shape[1:]} or its {steps} steps")
                obs[g][at:at + steps] = frames
            at += steps
            del ep["obs"]  # with the groups not read
            kept.append(ep)
        self.obs = {g: torch.from_numpy(v) for g, v in obs.items()}
        self.action = torch.from_numpy(np.concatenate([ep["action"] for ep in kept])).float()
        self.labels = stack_labels(kept)
        self.noisy = torch.from_numpy(np.concatenate([ep["noisy"] for ep in kept]))
        self.metas = [ep["meta"] for ep in kept]
        self.episode_index = torch.cat([torch.full((m["steps"],), i) for i, m in enumerate(self.metas)])

    def __len__(self) -> int:
        return len(self.action)

    def obs_spec(self) -> dict[str, tuple[tuple[int, ...], torch.dtype]]:
        """Each sensor group's frame shape and dtype, as the model is built from them."""
        return {g: (tuple(v.shape[1:]), torch.float32 if v.is_floating_point() else v.dtype)
                for g, v in self.obs.items()}

    def frames(self, index: torch.Tensor) -> dict[str, torch.Tensor]:
        """The frames at ``index`` as the encoders take them (float groups as float32), unaugmented."""
        return widen({g: v[index] for g, v in self.obs.items()})

    def epoch_order(self, gen: torch.Generator, weights: torch.Tensor | None = None) -> torch.Tensor:
        """One epoch's frame order: a permutation, or ``len`` draws by ``weights``."""
        if weights is None:
            return torch.randperm(len(self), generator=gen)
        return torch.multinomial(weights, len(self), replacement=True, generator=gen)

    def __getitem__(self, i: int) -> tuple[dict[str, torch.Tensor], torch.Tensor, dict[str, torch.Tensor]]:
        return widen({g: v[i] for g, v in self.obs.items()}), self.action[i], {k: v[i] for k, v in self.labels.items()}

    def batch(self, index: torch.Tensor) -> tuple[dict[str, torch.Tensor], torch.Tensor, dict[str, torch.Tensor]]:
        """The frames at ``index`` as one augmented batch (faster than ``collate`` of items)."""
        return (augment_images(self.frames(index), self.random_shift_pad), self.action[index],
                {k: v[index] for k, v in self.labels.items()})

    def collate(self, items: list[Any]) -> tuple[dict[str, torch.Tensor], torch.Tensor, dict[str, torch.Tensor]]:
        """A ``DataLoader`` ``collate_fn``: stack the items, then the SAC augmentation."""
        obs = {g: torch.stack([it[0][g] for it in items]) for g in self.groups}
        labels = {k: torch.stack([it[2][k] for it in items]) for k in items[0][2]}
        return augment_images(obs, self.random_shift_pad), torch.stack([it[1] for it in items]), labels
