"""The drivesim action, ``[steer, pedal]`` in [-1, 1]²: validated, clipped, and the clipping counted."""
from __future__ import annotations

from typing import Any

import numpy as np
import torch


class ActionGate:
    """Turns whatever a policy returns into a (B, 2) float32 action on the env's device.

    None, non-numeric, wrongly shaped, NaN or inf actions raise ``ValueError`` naming
    ``action``; out-of-range values are clipped, and :meth:`count_clipping` records per env
    whether this step's action was clipped and how many were this episode."""

    def __init__(self, num_envs: int, device: torch.device):
        self.num_envs, self.device = num_envs, device
        self.clipped = torch.zeros(num_envs, dtype=torch.bool, device=device)
        self.num_clipped = torch.zeros(num_envs, dtype=torch.int32, device=device)
        self._unclipped: torch.Tensor | None = None

    def __call__(self, action: Any) -> torch.Tensor:
        if action is None:
            raise ValueError("action: None is not a valid drivesim action")
        try:
            a = torch.as_tensor(np.asarray(action, dtype=np.float32) if not isinstance(action, torch.Tensor)
                                else action, dtype=torch.float32).to(self.device)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"action: not a numeric array ({exc})") from None
        if a.shape == (2,):
            a = a.unsqueeze(0).expand(self.num_envs, 2) if self.num_envs == 1 else a
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"action: expected shape ({self.num_envs}, 2) or (2,), got {tuple(a.shape)}")
        if not torch.isfinite(a).all():
            raise ValueError(f"action: contains NaN or inf: {a.tolist()}")
        self._unclipped = a  # the clipping is counted later, while the frame renders
        return a.clamp(-1.0, 1.0)

    def count_clipping(self) -> None:
        """Record whether the last action was clipped (per env) and count it for the episode."""
        self.clipped = (self._unclipped.abs() > 1.0).any(dim=1)
        self.num_clipped += self.clipped.to(torch.int32)

    def reset(self, env_idx: torch.Tensor) -> None:
        self.num_clipped[env_idx] = 0
        self.clipped[env_idx] = False
