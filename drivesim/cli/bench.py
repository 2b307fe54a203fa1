"""drivesim-bench: benchmarks (kept out of the timed tests).

    drivesim-bench env --env-id DriveSim-LaneKeep-v0 --steps 200
    drivesim-bench sac lanekeep_cpu --variant base= --rounds 3
"""
from __future__ import annotations

import sys

from drivesim.cli.program import dispatch, lazy_main

#: sub-command -> (what it measures, its module)
TARGETS = {
    "render": ("town frame cost vs a near-empty scene", "drivesim.cli.bench_render"),
    "env": ("env steps/s, split into rendering and the rest", "drivesim.cli.bench_env"),
    "model": ("encoder / fusion model parameters and milliseconds", "drivesim.cli.bench_model"),
    "sac": ("SAC updates/s of a training config, variants side by side", "drivesim.cli.bench_sac"),
    "train": ("training env steps/s and updates/s of a config, variants side by side", "drivesim.cli.bench_train"),
    "soak": ("endurance and faults: memory, descriptors, step time, gridlock, SIGKILL", "drivesim.cli.soak"),
    "bc-memory": ("BC training's peak memory as the dataset grows, in memory and streamed",
                  "drivesim.cli.bench_bc_memory"),
    "collect": ("dataset collection frames/s beside the env's own, local and on Ray", "drivesim.cli.bench_collect"),
}


def _runner(name: str, module: str):
    main = lazy_main(module)

    def run(argv: list[str]) -> int:
        from gymnasium.error import Error as GymError

        try:
            return int(main(argv) or 0)
        except (ValueError, GymError) as e:  # a bad config, town, env id or variant: one line, not a traceback
            print(f"drivesim-bench {name}: error: {e}", file=sys.stderr)
            return 2
    return run


SUBCOMMANDS = {name: (line, _runner(name, module)) for name, (line, module) in TARGETS.items()}


def main(argv: list[str] | None = None) -> int:
    return dispatch("drivesim-bench", __doc__, sys.argv[1:] if argv is None else argv, SUBCOMMANDS)


if __name__ == "__main__":
    sys.exit(main())
