"""A per-env history of sensor frames, for sensors that return the last few frames stacked."""
from __future__ import annotations

import torch


class FrameHistory:
    """The last ``(stack - 1) * stride + 1`` frames of every env; :meth:`push` returns ``stack``
    of them, ``stride`` steps apart, newest first: (B, stack, *frame).

    An env whose step counter reads 0 has just been reset: its history is filled with the new
    frame, so a first observation holds no frames of the previous episode. An env whose counter
    did not move since the last push (the other envs of a partial reset, observed again without
    stepping) keeps its history; every other env shifts it by one frame."""

    def __init__(self, stack: int, stride: int = 1):
        self.stack, self.stride = int(stack), int(stride)
        self.length = (self.stack - 1) * self.stride + 1
        self._frames: torch.Tensor | None = None
        self._seen: torch.Tensor | None = None

    def push(self, frame: torch.Tensor, elapsed_steps: torch.Tensor) -> torch.Tensor:
        elapsed = elapsed_steps.to(frame.device).reshape(-1)
        filled = frame.unsqueeze(1).expand(-1, self.length, *frame.shape[1:])
        if self._frames is None or self._frames.shape[0] != frame.shape[0] or self._frames.shape[2:] != frame.shape[1:]:
            self._frames = filled.clone()
        else:
            view = (-1,) + (1,) * (self._frames.dim() - 1)
            moved = (elapsed != self._seen).reshape(view)
            shifted = torch.cat([frame.unsqueeze(1), self._frames[:, :-1]], dim=1)
            self._frames = torch.where(moved, shifted, self._frames)
            self._frames = torch.where((elapsed == 0).reshape(view), filled, self._frames)
        self._seen = elapsed.clone()
        return self._frames[:, ::self.stride]
