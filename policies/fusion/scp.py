"""Sparse Channel Pooling (paper 3.1.4, eq. 1-5)."""
from __future__ import annotations

import math

import torch
import torch.nn as nn


class SparseChannelPooling(nn.Module):
    """Keep the k most important of C channels of ``f`` ``(B, C)``; the rest become exactly 0.

    eq. 1-2: f_alpha = alpha(f), f_beta = beta(f) -- two 1x1 convolutions on a C x 1 vector,
    i.e. C -> C linear maps.
    eq. 3-4: I = f_alpha f_beta^T and I_D = sum_j I_ij. Since I is an outer product,
    I_D,i = f_alpha,i * sum_j f_beta,j, computed without forming the C x C matrix.
    eq. 5, f' = f (.) I_D[:k]: read literally as "multiply f by a 0/1 mask of the top-k
    channels", alpha and beta would get no gradient (top-k indices are piecewise constant).
    Our reading keeps the hard top-k selection and also *gates* each kept channel by a
    squashing of its degree:

        f'_i = f_i * 2 * sigmoid(I_D,i / sqrt(C))   if i is among the top-k of I_D,  else 0.

    The gate is 1 when I_D,i = 0 (features pass unchanged at neutral importance), lies in
    (0, 2), and is differentiable in alpha and beta, so they learn which channels to keep.
    Dividing by sqrt(C) keeps I_D (a sum over C products) in the sigmoid's responsive range.
    """

    def __init__(self, channels: int, k: int) -> None:
        super().__init__()
        if not 0 < k <= channels:
            raise ValueError(f"scp.k: must be in [1, {channels}], got {k}")
        self.channels, self.k = channels, k
        self.alpha = nn.Linear(channels, channels)
        self.beta = nn.Linear(channels, channels)

    def degree(self, f: torch.Tensor) -> torch.Tensor:
        """Degree vector I_D ``(B, C)`` of eq. 4."""
        return self.alpha(f) * self.beta(f).sum(dim=-1, keepdim=True)

    def forward(self, f: torch.Tensor) -> torch.Tensor:
        deg = self.degree(f)
        idx = deg.topk(self.k, dim=-1).indices
        gate = 2.0 * torch.sigmoid(deg.gather(-1, idx) / math.sqrt(self.channels))
        # scatter into zeros so the dropped channels are exactly 0 whatever f holds
        return torch.zeros_like(f).scatter(-1, idx, f.gather(-1, idx) * gate)
