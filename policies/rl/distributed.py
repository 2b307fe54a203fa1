"""Data-parallel learners over ``torch.distributed`` (launched by ``torchrun``).

Every rank runs its own envs and replay buffer and computes gradients on its own batches; the
gradients are averaged before each optimiser step, so all ranks keep identical parameters
(they start from rank 0's weights). NCCL on CUDA, gloo on the CPU. Without an initialised
process group every function here is a no-op, so single-process code pays nothing.
"""
from __future__ import annotations

import os
from typing import Iterable

import torch
import torch.distributed as dist
from rsl_rl.utils import reduce_gradients_in_buckets


def is_distributed() -> bool:
    return dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1


def rank() -> int:
    return dist.get_rank() if is_distributed() else 0


def world_size() -> int:
    return dist.get_world_size() if is_distributed() else 1


def init_from_env(device: str | torch.device) -> torch.device:
    """Join the torchrun group if ``WORLD_SIZE`` > 1; returns the device this rank should use."""
    device = torch.device(device)
    if int(os.environ.get("WORLD_SIZE", "1")) <= 1 or dist.is_initialized():
        return device
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if device.type == "cuda":
        device = torch.device("cuda", local_rank)
        torch.cuda.set_device(device)
        dist.init_process_group("nccl", device_id=device)
    else:
        dist.init_process_group("gloo")
    return device


def shutdown() -> None:
    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()


def broadcast_module(module: torch.nn.Module, src: int = 0) -> None:
    """Copy rank ``src``'s parameters and buffers to every rank."""
    if not is_distributed():
        return
    with torch.no_grad():
        for t in [*module.parameters(), *module.buffers()]:
            dist.broadcast(t.data, src)


def broadcast_tensor(t: torch.Tensor, src: int = 0) -> None:
    if is_distributed():
        dist.broadcast(t, src)


def average_gradients(params: Iterable[torch.nn.Parameter], bucket_mb: float = 25.0) -> None:
    """Average ``.grad`` over ranks (rsl_rl's bucketed all-reduce); missing grads become zeros so
    that every rank packs the same buckets."""
    if not is_distributed():
        return
    params = list(params)
    for p in params:
        if p.grad is None and p.requires_grad:
            p.grad = torch.zeros_like(p)
    reduce_gradients_in_buckets(params, world_size(), bucket_mb)


def all_min(x: torch.Tensor) -> float:
    """Minimum of a 1-element tensor over ranks (a NaN-skip vote)."""
    if is_distributed():
        x = x.clone()
        dist.all_reduce(x, op=dist.ReduceOp.MIN)
    return float(x.item())


def all_sum(x: torch.Tensor) -> torch.Tensor:
    if is_distributed():
        x = x.clone()
        dist.all_reduce(x, op=dist.ReduceOp.SUM)
    return x


def parameter_spread(module: torch.nn.Module) -> float:
    """max over parameters of (max over ranks − min over ranks); 0 when the ranks agree exactly."""
    if not is_distributed():
        return 0.0
    flat = torch.cat([p.detach().reshape(-1).float() for p in module.parameters()])
    hi, lo = flat.clone(), flat.clone()
    dist.all_reduce(hi, op=dist.ReduceOp.MAX)
    dist.all_reduce(lo, op=dist.ReduceOp.MIN)
    return float((hi - lo).abs().max().item())
