"""Where a collection's cells run: in this process, in local spawned processes, or as Ray tasks.

Ray (``backend="ray"``) runs each cell as a task of one CPU on a cluster (``address``, e.g.
``auto``) or on a local Ray started here; every worker must see the dataset folder (a shared
file system), since each writes its shards there. Finished shards are whole on any backend,
so a collection stopped anywhere continues when run again.
"""
from __future__ import annotations

import time
from typing import Any, Callable, Sequence

BACKENDS = ("local", "ray")


def run_cells(fn: Callable[..., int], jobs: Sequence[tuple], workers: int = 1, backend: str = "local",
              address: str | None = None, on_cell: Callable[[int], None] | None = None,
              tick: Callable[[], None] | None = None) -> None:
    """``fn(*job)`` for every job (each returns the episodes it wrote, given to ``on_cell``);
    ``tick`` is called about once a second while they run (a progress bar's refresh)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "ray":
        _run_on_ray(fn, jobs, address, on_cell, tick)
    elif workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            written = fn(*job)
            if tick is not None:
                tick()
            if on_cell is not None:
                on_cell(written)
    else:
        import multiprocessing

        with multiprocessing.get_context("spawn").Pool(min(workers, len(jobs))) as pool:
            pending = [pool.apply_async(fn, job) for job in jobs]
            while pending:
                time.sleep(1.0)
                if tick is not None:
                    tick()
                for r in [r for r in pending if r.ready()]:
                    pending.remove(r)
                    written = r.get()  # a worker's exception surfaces here
                    if on_cell is not None:
                        on_cell(written)


def _run_on_ray(fn: Callable[..., int], jobs: Sequence[tuple], address: str | None,
                on_cell: Callable[[int], None] | None, tick: Callable[[], None] | None) -> None:
    try:
        import ray
    except ImportError:
        raise RuntimeError("--backend ray needs Ray: pip install 'drivesim[ray]'") from None
    started = not ray.is_initialized()  # a Ray started here is stopped here; a caller's is left running
    if started:
        # a Ray started here runs its workers at the normal priority: by default it nices them to 15,
        # and beside any other job they starve (a tenth of the local processes' rate was measured)
        system = {"worker_niceness": 0} if address is None else None
        ray.init(address=address, include_dashboard=False, log_to_driver=False, _system_config=system)
    task = ray.remote(num_cpus=1)(fn)
    pending: list[Any] = [task.remote(*job) for job in jobs]
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=1.0)
            if tick is not None:
                tick()
            for ref in ready:
                written = ray.get(ref)  # a task's exception surfaces here
                if on_cell is not None:
                    on_cell(written)
    finally:
        for ref in pending:  # stopped (Ctrl-C, an error): leave no task running on the cluster
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
