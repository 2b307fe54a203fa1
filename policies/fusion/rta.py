"""Residual Triplet-Attention (paper 3.1.5, eq. 6-11)."""
from __future__ import annotations

import math
from typing import Sequence

import torch
import torch.nn as nn
import torch.nn.functional as F


class ResidualTripletAttention(nn.Module):
    """Fuse M modality features ``[(B, C_m)]`` into ``F`` ``(B, M * dim)``.

    eq. 6-8: one 1x1 projection per modality (varsigma for the first, tau for the second,
    gamma for the third), each a C_m -> dim linear map.
    eq. 9: with f_gamma as the value, A_gamma = softmax(f_varsigma f_tau^T / sqrt(C)) f_gamma:
    a (dim x dim) attention map over *channels* built from the other two modalities (query
    varsigma, key tau), softmax over its rows, applied to the value vector.
    Every modality takes its turn as the value, the roles rotating cyclically: for value v
    the query is modality (v + 1) mod M and the key (v + 2) mod M. With M = 3 that gives
    exactly eq. 9 for gamma (query varsigma, key tau) and the same rotation for varsigma
    (query tau, key gamma) and tau (query gamma, key varsigma). With fewer modalities the
    same rule still applies (M = 1 is attention of a feature with itself).
    eq. 10: f_bar = A - f (``residual="subtract"``, the paper) or A + f (``"add"``).
    eq. 11: F = concat of the f_bar, in modality order (varsigma, tau, gamma).
    """

    def __init__(self, in_dims: Sequence[int], dim: int, residual: str = "subtract") -> None:
        super().__init__()
        if residual not in ("subtract", "add"):
            raise ValueError(f"rta.residual: must be 'subtract' or 'add', got {residual!r}")
        self.dim, self.sign = dim, -1.0 if residual == "subtract" else 1.0
        self.proj = nn.ModuleList(nn.Linear(c, dim) for c in in_dims)
        self.out_dim = dim * len(in_dims)

    def forward(self, feats: Sequence[torch.Tensor]) -> torch.Tensor:
        if len(feats) != len(self.proj):
            raise ValueError(f"rta: expected {len(self.proj)} features, got {len(feats)}")
        f = [p(x) for p, x in zip(self.proj, feats)]
        m, scale = len(f), 1.0 / math.sqrt(self.dim)
        out = []
        for v in range(m):
            q, k = f[(v + 1) % m], f[(v + 2) % m]
            out.append(channel_attention(q, k, f[v], scale) + self.sign * f[v])
        return torch.cat(out, dim=-1)


def channel_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, scale: float) -> torch.Tensor:
    """``softmax(q k^T * scale) v`` per sample for channel vectors ``(B, C)``: attention over C
    positions with one-dimensional heads. As fused attention (one head of size 1) it never
    stores the (B, C, C) map, so forward and backward cost less than the explicit softmax and
    product (``drivesim-bench sac --textbook`` compares them)."""
    def heads(x: torch.Tensor) -> torch.Tensor:
        return x[:, None, :, None]

    return F.scaled_dot_product_attention(heads(q), heads(k), heads(v), scale=scale)[:, 0, :, 0]
