#!/usr/bin/env bash
# Build a wheel of drivesim, install it with its dependencies into a fresh venv (no editable
# install, no source tree on the path) and make an env there: what `pip install .` gives a user.
#   bash tools/check_wheel.sh        (make wheel-check; minutes: torch and ManiSkill install anew)
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python3}"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "[wheel-check] building the wheel"
"$PY" -m pip wheel --no-deps -q -w "$work/dist" .
echo "[wheel-check] fresh venv $work/venv"
"$PY" -m venv "$work/venv"
"$work/venv/bin/python" -m pip install -q --upgrade pip
# torch first, at the tested version, as tools/setup.sh does (an unpinned resolve pulls a CUDA
# build); the rest resolves from the wheel's own ranges, as a user's pip install does
"$work/venv/bin/python" -m pip install -q -c constraints.txt torch
"$work/venv/bin/python" -m pip install -q "$work"/dist/drivesim-*.whl
cd "$work"
"$work/venv/bin/python" - <<'PY'
import importlib.util
import gymnasium as gym
import drivesim
assert "/venv/" in drivesim.__file__, drivesim.__file__
# the programs live under drivesim: nothing installs generic top-level names
assert importlib.util.find_spec("tools") is None and importlib.util.find_spec("experiments") is None
env = gym.make("drivesim:DriveSim-LaneKeep-v0", town="Town02", sensors={"rgb": {"width": 32, "height": 32},
               "depth": {"width": 32, "height": 32}, "lidar": {"num_points": 64, "ring_width": 32, "ring_height": 16,
               "horizontal_resolution_deg": 6.0}})
obs, info = env.reset(seed=0)
obs, *_ = env.step(env.action_space.sample())
print("[wheel-check] ok:", drivesim.__file__, {k: tuple(v.shape) for k, v in obs.items()})
PY
for cmd in drivesim-render drivesim-train drivesim-eval drivesim-bench drivesim-pretrain drivesim-experiment; do
  "$work/venv/bin/$cmd" --help >/dev/null
done
echo "[wheel-check] console scripts answer --help"
