"""Replay storage for off-policy learning, compact and sized by a memory budget.

Images stay ``uint8``; other float groups (depth, LiDAR points) are stored as ``float16`` (half
the bytes; depth keeps ~3 significant digits, points keep ~1 cm at 10 m) unless told otherwise;
small float groups (the state vector) and rewards/actions stay float32. The buffer lives on the
training device, so sampling on a GPU never copies through the host.
"""
from __future__ import annotations

import math
import os
from typing import Any, Mapping

import torch

from policies.rl.config import ReplayConfig, require
from scenes.configtools import from_dict
from policies.rl.networks import ObsSpec

GiB = 1024 ** 3


def available_memory_bytes(device: torch.device) -> int:
    """Free memory where the buffer would live: MemAvailable (host) or free CUDA memory."""
    if device.type == "cuda":
        free, _total = torch.cuda.mem_get_info(device)
        return int(free)
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES"))


class ReplayBuffer:
    """Ring buffer of transitions ``(obs, action, reward, next_obs, terminated)``.

    Each transition also keeps whether its episode ended there (terminated or truncated) and
    the distance to the same env's next transition (``stride``: the env count of its
    :meth:`add`), so that :meth:`sample` can build n-step returns along an episode.

    ``capacity``: a number of transitions, or "auto" for as many as ``memory_budget_gb`` holds.
    A capacity beyond the budget, or beyond the free memory of the device, is refused with a
    ``ValueError`` that gives the numbers.
    """

    def __init__(self, obs_spec: ObsSpec, num_actions: int, device: str | torch.device = "cpu",
                 capacity: int | str = "auto", memory_budget_gb: float = 2.0, compact_float: str = "float16",
                 compact_min_elements: int = 256) -> None:
        from_dict(ReplayConfig, dict(capacity=capacity, memory_budget_gb=memory_budget_gb, compact_float=compact_float,
                                     compact_min_elements=compact_min_elements), "replay")
        self.device = torch.device(device)
        self.spec = dict(obs_spec)
        self.compact_float, self.compact_min_elements = compact_float, compact_min_elements
        compact = getattr(torch, compact_float)
        # large float groups are compacted; small ones (the state vector) keep full precision
        self.store_dtype = {k: (compact if dt.is_floating_point and math.prod(shape) >= compact_min_elements else dt)
                            for k, (shape, dt) in self.spec.items()}
        per_obs = sum(math.prod(shape) * torch.empty((), dtype=self.store_dtype[k]).element_size()
                      for k, (shape, _) in self.spec.items())
        self.bytes_per_transition = 2 * per_obs + 4 * (num_actions + 4)
        budget = int(memory_budget_gb * GiB)
        if capacity == "auto":
            capacity = budget // self.bytes_per_transition
            require(capacity >= 1, "replay.memory_budget_gb",
                    f"{memory_budget_gb} GiB holds no transition of {self.bytes_per_transition} bytes")
        need = capacity * self.bytes_per_transition
        require(need <= budget, "replay.capacity",
                f"{capacity} transitions x {self.bytes_per_transition} B = {need / GiB:.2f} GiB exceeds "
                f"replay.memory_budget_gb = {memory_budget_gb} GiB (fits {budget // self.bytes_per_transition})")
        free = available_memory_bytes(self.device)
        require(need <= free, "replay.capacity",
                f"{capacity} transitions x {self.bytes_per_transition} B = {need / GiB:.2f} GiB does not fit in "
                f"the {free / GiB:.2f} GiB free on {self.device} (fits {free // self.bytes_per_transition}); "
                f"lower replay.capacity or replay.memory_budget_gb")
        self.capacity = int(capacity)
        self.num_actions = num_actions
        n, dev = self.capacity, self.device
        self.obs = {k: torch.empty((n, *shape), dtype=self.store_dtype[k], device=dev) for k, (shape, _) in self.spec.items()}
        self.next_obs = {k: torch.empty_like(v) for k, v in self.obs.items()}
        self.actions = torch.empty((n, num_actions), dtype=torch.float32, device=dev)
        self.rewards = torch.empty((n, 1), dtype=torch.float32, device=dev)
        self.terminated = torch.empty((n, 1), dtype=torch.float32, device=dev)
        self.ended = torch.empty((n, 1), dtype=torch.float32, device=dev)  # terminated or truncated
        self.stride = torch.empty((n,), dtype=torch.int32, device=dev)  # to the same env's next transition
        self.ptr = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def clear(self) -> None:
        """Forget every stored transition (the storage stays allocated)."""
        self.ptr = self.size = 0

    def add(self, obs: Mapping[str, torch.Tensor], actions: torch.Tensor, rewards: torch.Tensor,
            next_obs: Mapping[str, torch.Tensor], terminated: torch.Tensor, ended: torch.Tensor | None = None,
            stride: int | None = None) -> None:
        """Add a batch of B transitions: one per env (``stride`` B, the default), or B
        consecutive steps of recorded episodes (``stride`` 1). ``ended``: the episode ended
        after the transition, truncated included (default: ``terminated``)."""
        b = actions.shape[0]
        idx = (self.ptr + torch.arange(b, device=self.device)) % self.capacity
        for k in self.spec:
            self.obs[k][idx] = obs[k].to(self.device, self.store_dtype[k])
            self.next_obs[k][idx] = next_obs[k].to(self.device, self.store_dtype[k])
        self.actions[idx] = actions.to(self.device, torch.float32).reshape(b, -1)
        self.rewards[idx] = rewards.to(self.device, torch.float32).reshape(b, 1)
        self.terminated[idx] = terminated.to(self.device, torch.float32).reshape(b, 1)
        self.ended[idx] = (terminated if ended is None else ended).to(self.device, torch.float32).reshape(b, 1)
        self.stride[idx] = b if stride is None else stride
        self.ptr = int((self.ptr + b) % self.capacity)
        self.size = min(self.size + b, self.capacity)

    def as_stored(self, key: str, x: torch.Tensor) -> torch.Tensor:
        """``x`` as :meth:`sample` would give it back after storing it in group ``key``."""
        return x.to(self.device, self.store_dtype[key]).to(self.spec[key][1])

    def sample(self, batch_size: int, n_step: int = 1, gamma: float = 0.99) -> dict[str, Any]:
        """Uniform batch; compact groups come back in their original dtype (float32).

        ``n_step > 1``: ``rewards`` is the discounted sum of up to ``n_step`` rewards along the
        episode, stopping at its end and at the newest stored transition; ``next_obs`` and
        ``terminated`` are those of the last summed transition and ``discount`` is γ^m for the
        m rewards summed (the TD target's factor on the bootstrap)."""
        if self.size == 0:
            raise RuntimeError("replay buffer is empty")
        idx = torch.randint(0, self.size, (batch_size,), device=self.device)
        last, rewards, discount = idx, self.rewards[idx], None
        if n_step > 1:
            last, rewards, discount = self._n_step(idx, n_step, gamma)

        def restore(store: dict[str, torch.Tensor], at: torch.Tensor) -> dict[str, torch.Tensor]:
            return {k: v[at].to(self.spec[k][1]) for k, v in store.items()}

        out = {"obs": restore(self.obs, idx), "next_obs": restore(self.next_obs, last), "actions": self.actions[idx],
               "rewards": rewards, "terminated": self.terminated[last]}
        if discount is not None:
            out["discount"] = discount
        return out

    def _n_step(self, idx: torch.Tensor, n_step: int, gamma: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(index of the last summed transition, n-step reward sum, γ^m), each per sample."""
        ahead = (self.ptr - 1 - idx) % self.capacity  # transitions stored after idx, all still held
        last, offset = idx.clone(), torch.zeros_like(idx)
        rewards, discount = self.rewards[idx].clone(), torch.full_like(self.rewards[idx], gamma)
        alive = self.ended[idx, 0] == 0
        for _ in range(n_step - 1):
            step = offset + self.stride[last].long()
            alive = alive & (step <= ahead)
            j = (idx + step) % self.capacity
            a = alive.unsqueeze(-1)
            rewards = torch.where(a, rewards + discount * self.rewards[j], rewards)
            discount = torch.where(a, discount * gamma, discount)
            last, offset = torch.where(alive, j, last), torch.where(alive, step, offset)
            alive = alive & (self.ended[j, 0] == 0)
        return last, rewards, discount

    # ------------------------------------------------------------------ persistence
    def _groups(self) -> dict[str, torch.Tensor]:
        flat = {f"obs/{k}": v for k, v in self.obs.items()}
        flat.update({f"next_obs/{k}": v for k, v in self.next_obs.items()})
        flat.update(actions=self.actions, rewards=self.rewards, terminated=self.terminated, ended=self.ended,
                    stride=self.stride)
        return flat

    def state_dict(self) -> dict[str, Any]:
        """The stored transitions (filled part only) and the write position, for ``torch.save``."""
        full = self.size == self.capacity  # a full buffer is saved without a copy
        data = {k: (v if full else v[: self.size].clone()) for k, v in self._groups().items()}
        return {"capacity": self.capacity, "size": self.size, "ptr": self.ptr, "data": data,
                "spec": {k: (list(shape), str(dt)) for k, (shape, dt) in self.spec.items()}}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore transitions saved by :meth:`state_dict`. Another capacity keeps the newest
        ones that fit; another observation spec is refused with a ``ValueError``."""
        spec = {k: (list(shape), str(dt)) for k, (shape, dt) in self.spec.items()}
        if {k: (list(s), d) for k, (s, d) in state["spec"].items()} != spec:
            raise ValueError(f"replay: saved observation spec {state['spec']} differs from this buffer's {spec}")
        size, ptr, cap = int(state["size"]), int(state["ptr"]), int(state["capacity"])
        # chronological order of the saved ring, oldest first, then the newest that fit here
        order = torch.arange(size) if size < cap else (torch.arange(cap) + ptr) % cap
        order = order[-self.capacity:]
        groups = self._groups()
        data = dict(state["data"])
        # a replay saved before n-step returns: each transition on its own (1-step returns)
        data.setdefault("ended", torch.ones_like(data["terminated"]))
        data.setdefault("stride", torch.ones(len(data["terminated"]), dtype=torch.int32))
        for k, v in data.items():
            if k not in groups:
                raise ValueError(f"replay: saved group {k!r} is not in this buffer")
            groups[k][: len(order)] = v[order].to(self.device, groups[k].dtype)
        self.size = len(order)
        self.ptr = self.size % self.capacity
