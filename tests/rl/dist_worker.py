"""torchrun worker for test_distributed: the runner on Pendulum-v1, checking rank agreement after
every update (``check_sync``), then writing what it saw to ``<out>/rank<R>.pt``."""
from __future__ import annotations

import sys

import torch

from policies.rl import GymnasiumVecEnv, OffPolicyRunner
from policies.rl import distributed as dist_utils
from tests.rl.conftest import pendulum_cfg


def main(out: str) -> None:
    torch.set_num_threads(1)
    device = dist_utils.init_from_env("cpu")
    rank = dist_utils.rank()
    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0)
    cfg = pendulum_cfg(random_steps=32, learning_starts=32, log_interval=10, check_sync=True,
                       algorithm={"batch_size": 32})
    runner = OffPolicyRunner(env, cfg, f"{out}/run" if rank == 0 else None, device)
    runner.learn(80)
    torch.save({"world_size": dist_utils.world_size(), "num_updates": runner.alg.num_updates,
                "max_spread": runner.max_param_spread, "params": runner.policy.state_dict(),
                "log_alpha": runner.alg.log_alpha.detach().clone(),
                "states": runner.replay.obs["state"][: len(runner.replay)].clone(),
                "env_steps": runner.total_env_steps}, f"{out}/rank{rank}.pt")
    dist_utils.shutdown()


if __name__ == "__main__":
    main(sys.argv[1])
