"""Chase-camera videos of evaluation episodes."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np


class EpisodeRecorder:
    """Wraps a policy to keep the chase-camera frames of the first episode of each cell (the env
    must be made with ``render_mode="rgb_array"``); :meth:`episode_done` writes them as MP4."""

    def __init__(self, policy: Callable, out_dir: Path, label: str) -> None:
        self.policy, self.out_dir, self.label = policy, out_dir, label
        self.frames: list[np.ndarray] = []
        self.recording = False
        self.env = None

    def __call__(self, obs: Any, env: Any) -> Any:
        if env is not self.env:  # one env per cell: record its first episode
            self.env, self.frames, self.recording = env, [], True
        if self.recording:
            frame = env.render()
            self.frames.append(np.asarray(frame.cpu() if hasattr(frame, "cpu") else frame)[0])
        return self.policy(obs, env)

    def episode_done(self, town: str, start: int) -> Path | None:
        if not self.recording or not self.frames:
            return None
        import imageio.v2 as imageio

        self.recording = False
        path = self.out_dir / f"{self.label}_{town}_start{start}.mp4"
        path.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimwrite(path, self.frames, fps=20, macro_block_size=1)
        self.frames = []
        return path
