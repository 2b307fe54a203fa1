"""Batched point-cloud operations for PointNet++: farthest point sampling and ball query.

Both are vectorised over the batch and over points. FPS has one Python iteration per *sampled*
point (it is sequential by definition), never one per input point.
"""
from __future__ import annotations

import torch


def _augmented(xyz: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Rows ``[x, |x|^2, 1]`` and ``[-2x, 1, |x|^2]``: their dot product is ``|x - y|^2``.

    One small batched matmul then gives all squared distances; much cheaper on the CPU than
    subtracting, squaring and summing coordinates separately.
    """
    sq = (xyz * xyz).sum(-1, keepdim=True)
    ones = torch.ones_like(sq)
    return torch.cat([xyz, sq, ones], -1), torch.cat([-2.0 * xyz, ones, sq], -1)


@torch.no_grad()
def square_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``(B, S, 3), (B, N, 3) -> (B, S, N)`` squared Euclidean distances."""
    _, qa = _augmented(a)
    pb, _ = _augmented(b)
    return torch.bmm(qa, pb.transpose(1, 2)).clamp_min_(0.0)


@torch.no_grad()
def farthest_point_sample(xyz: torch.Tensor, npoint: int, block: int = 64) -> torch.Tensor:
    """Indices ``(B, npoint)`` of farthest point sampling on ``xyz`` ``(B, N, 3)``.

    The first point is the one farthest from the centroid (not index 0 or a random one), so
    the chosen set does not depend on the order of the input points.
    The arg-max over N is done in two stages (max per block of ``block`` points, then within
    the winning block) because ``amax`` is several times faster than ``max``-with-indices on
    the CPU, and this loop runs ``npoint`` times.
    """
    b, n, _ = xyz.shape
    if npoint > n:
        raise ValueError(f"farthest_point_sample: npoint {npoint} > {n} points")
    dev = xyz.device
    xyz = xyz.float()
    nb = -(-n // block)
    n_pad = nb * block
    p_rows, q_rows = _augmented(xyz)
    pts = torch.zeros(b, 5, n_pad, device=dev)  # padded columns give finite distances ...
    pts[:, :, :n] = p_rows.transpose(1, 2)
    centres = torch.zeros(b, n_pad, 1, 5, device=dev)
    centres[:, :n, 0] = q_rows
    centres = centres.view(b * n_pad, 1, 5)
    dist = torch.full((b, 1, n_pad), float("inf"), device=dev)
    dist[:, :, n:] = float("-inf")  # ... but stay at -inf under minimum(), so never win
    d = torch.empty_like(dist)
    blocks, rows = dist.view(b, nb, block), dist.view(b * nb, block)
    block_max = torch.empty(b, nb, device=dev)
    off = torch.arange(b, device=dev) * n_pad
    block_off = torch.arange(b, device=dev) * nb
    centroid = xyz.mean(1, keepdim=True)
    far = ((xyz - centroid) ** 2).sum(-1).argmax(1) + off  # flat index into (B * n_pad)
    picked = [far]
    for _ in range(npoint - 1):
        torch.bmm(centres.index_select(0, far), pts, out=d)
        torch.minimum(dist, d, out=dist)
        bi = torch.amax(blocks, 2, out=block_max).argmax(1).add_(block_off)  # flat block index
        # flat block index * block = flat index of the block's first point
        far = torch.add(rows.index_select(0, bi).argmax(1), bi, alpha=block)
        picked.append(far)
    return torch.stack(picked, 1) - off.unsqueeze(1)


@torch.no_grad()
def ball_query(xyz: torch.Tensor, centres: torch.Tensor, radius: float, nsample: int,
               max_elems: int = 1 << 24) -> torch.Tensor:
    """Indices ``(B, S, nsample)`` of the nearest ``nsample`` points within ``radius``.

    Slots with no point inside the ball repeat the nearest point (the centre itself when it
    belongs to ``xyz``). Taking the *nearest* points rather than the first ones in index
    order keeps the grouping independent of point order. Work is chunked over the batch so the
    ``(B, S, N)`` distance matrix stays under ``max_elems`` floats.
    """
    b, s, _ = centres.shape
    n = xyz.shape[1]
    if nsample > n:
        raise ValueError(f"ball_query: nsample {nsample} > {n} points")
    step = max(1, max_elems // max(1, s * n))
    out = []
    for i in range(0, b, step):
        d2 = square_distance(centres[i:i + step], xyz[i:i + step])
        vals, idx = d2.topk(nsample, dim=-1, largest=False, sorted=False)
        nearest = idx.gather(-1, vals.argmin(-1, keepdim=True))
        out.append(torch.where(vals > radius * radius, nearest, idx))
    return torch.cat(out, 0)


def gather_points(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``x (B, N, C)`` at ``idx (B, ...)`` -> ``(B, ..., C)``."""
    b, c = x.shape[0], x.shape[-1]
    flat = idx.reshape(b, -1)
    out = x.gather(1, flat.unsqueeze(-1).expand(-1, -1, c))
    return out.view(*idx.shape, c)
