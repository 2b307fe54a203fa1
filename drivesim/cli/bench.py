"""drivesim-bench: benchmarks (kept out of the timed tests).

    drivesim-bench render   # town frame cost vs a near-empty scene
    drivesim-bench env      # env steps/s, split into rendering and the rest
    drivesim-bench model    # encoder / fusion model parameters and milliseconds
    drivesim-bench sac      # SAC updates/s of a training config, variants side by side
    drivesim-bench train    # training env steps/s and updates/s of a config, variants side by side
    drivesim-bench soak     # endurance and faults: memory, descriptors, step time, gridlock, SIGKILL
    drivesim-bench bc-memory  # BC training's peak memory as the dataset grows, in memory and streamed
    drivesim-bench collect  # dataset collection frames/s beside the env's own, local and on Ray
"""
from __future__ import annotations

import importlib
import sys

TARGETS = {"render": "drivesim.cli.bench_render", "env": "drivesim.cli.bench_env", "model": "drivesim.cli.bench_model",
           "sac": "drivesim.cli.bench_sac", "train": "drivesim.cli.bench_train", "soak": "drivesim.cli.soak",
           "bc-memory": "drivesim.cli.bench_bc_memory", "collect": "drivesim.cli.bench_collect"}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in TARGETS:
        print(__doc__)
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    module = importlib.import_module(TARGETS[argv[0]])
    from gymnasium.error import Error as GymError

    try:
        return int(module.main(argv[1:]) or 0)
    except (ValueError, GymError) as e:  # a bad config, town, env id or variant: one line, not a traceback
        print(f"drivesim-bench {argv[0]}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
