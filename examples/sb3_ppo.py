"""Train a Stable-Baselines3 PPO agent on DriveSim-LaneKeep-v0 through the plain numpy adapter.

    pip install "stable-baselines3>=2.3"
    python examples/sb3_ppo.py --steps 2048 --out runs/sb3_ppo

The observation is the depth camera with its channel axis, (1, H, W) float32 metres, and the state
vector: SB3's ``MultiInputPolicy`` puts its ``NatureCNN`` on depth (``normalize_images=False``,
since depth is not a 0..255 picture) and an MLP on the state. A few hundred steps show the wiring,
not a driver: drivesim's own runner (``drivesim-train``) is the tuned path.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym

import drivesim  # noqa: F401  (registers the ids)
from drivesim.wrappers import SingleEnvNumpyWrapper

SENSORS = {"rgb": False, "lidar": False, "state": {"route": "command"},
           "depth": {"width": 64, "height": 64, "far": 50.0, "channel_axis": True}}


def make_env(town: str = "Town02", max_episode_steps: int = 300) -> gym.Env:
    """One LaneKeep env in the single-env numpy API that SB3 expects."""
    return SingleEnvNumpyWrapper(gym.make("DriveSim-LaneKeep-v0", town=town, sensors=SENSORS,
                                          max_episode_steps=max_episode_steps))


def train(steps: int, out: Path, seed: int = 0) -> Path:
    """PPO for ``steps`` env steps; returns the saved model's path."""
    from stable_baselines3 import PPO

    env = make_env()
    model = PPO("MultiInputPolicy", env, n_steps=64, batch_size=32, n_epochs=2, seed=seed, verbose=0,
                policy_kwargs={"normalize_images": False})
    model.learn(total_timesteps=steps)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "ppo_lanekeep.zip"
    model.save(path)
    env.close()
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=256, help="env steps to train for")
    parser.add_argument("--out", type=Path, default=Path("runs/sb3_ppo"), help="folder for the saved model")
    parser.add_argument("--seed", type=int, default=0, help="SB3's seed")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps: must be >= 1, got {args.steps}")
    print(train(args.steps, args.out, args.seed))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
