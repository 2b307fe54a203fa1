"""``train.overlap_collection``: an iteration's env steps are collected in a background thread
while the main thread runs the iteration's SAC updates, so rendering and learning use different
cores (or the CPU and a GPU) at once.

The collector acts with its own copy of the policy, synchronised with the learner's weights at
the start of each iteration (the updates change the learner's in place; acting on them mid-step
would read half-updated weights), and keeps its transitions in a list that the main thread adds
to the replay after the updates: the replay is never read and written at once. So an
iteration's updates see the transitions of the iterations before it, not its own, and the
collector acts with the weights the learner had when the iteration began: the same as
collecting first and updating after, except for that one iteration of lag. Both threads draw
from torch's one global generator, so the order of their draws, and with it the run, is not
bit-reproducible; the sequential default is. Nothing runs in the background while the runner
logs, saves a checkpoint or returns: ``--resume`` and the checkpoint contract are as without it.
"""
from __future__ import annotations

import copy
import time
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import torch

if TYPE_CHECKING:
    from policies.rl.runner import OffPolicyRunner


class OverlappedCollection:
    """Runs ``steps`` env steps of ``runner`` in one background thread (:meth:`start`) and hands
    their transitions to its replay (:meth:`finish`)."""

    def __init__(self, runner: OffPolicyRunner):
        self.runner = runner
        self.acting = copy.deepcopy(runner.policy).eval()
        # acting reads the encoder and the actor (not the critics), and a frozen encoder never changes
        self.synced = ("actor",) if runner.feature_replay else ("encoder", "actor")
        self._pairs = [pair for name in self.synced
                       for pair in self._tensor_pairs(getattr(self.acting, name), getattr(runner.policy, name))]
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="drivesim-collector")

    @staticmethod
    def _tensor_pairs(dst: torch.nn.Module, src: torch.nn.Module) -> list[tuple[torch.Tensor, torch.Tensor]]:
        d, s = dst.state_dict(keep_vars=True), src.state_dict(keep_vars=True)
        return [(d[k], s[k]) for k in s]

    def sync(self) -> None:
        """Copy the learner's current weights (and batch-norm statistics) of :attr:`synced` into the
        acting copy."""
        with torch.no_grad():
            for dst, src in self._pairs:
                dst.copy_(src)

    def start(self, obs: Any, steps: int) -> Future:
        """Collect ``steps`` steps from ``obs`` in the background; the future gives
        ``(next obs, transitions, seconds spent collecting)``."""
        self.sync()
        return self._pool.submit(self._collect, obs, steps)

    def _collect(self, obs: Any, steps: int) -> tuple[Any, list, float]:
        t0 = time.time()
        transitions: list[tuple[tuple, dict]] = []
        for _ in range(steps):
            obs = self.runner._collect_step(obs, self.acting, lambda *a, **k: transitions.append((a, k)))
        return obs, transitions, time.time() - t0

    def finish(self, pending: Future) -> tuple[Any, float]:
        """Wait for the collection, add its transitions to the replay; returns the next observation
        and the seconds the collector spent."""
        obs, transitions, seconds = pending.result()
        for args, kwargs in transitions:
            self.runner.replay.add(*args, **kwargs)
        return obs, seconds

    def close(self) -> None:
        self._pool.shutdown(wait=True)
