"""A client nobody here wrote: Stable-Baselines3 (a test extra) on the numpy adapter, through the
documented example ``examples/sb3_ppo.py``. Depth with its channel axis is an image to SB3."""
import importlib.util
import warnings
from pathlib import Path

import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import NatureCNN

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "sb3_ppo.py"


def _example():
    spec = importlib.util.spec_from_file_location("sb3_ppo", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_depth_with_its_channel_axis_passes_sb3s_checker_as_an_image():
    example = _example()
    env = example.make_env(max_episode_steps=20)
    try:
        depth = env.observation_space["depth"]
        assert depth.shape == (1, 64, 64) and is_image_space(depth, normalized_image=True)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env)
        assert not [w for w in caught if "unconventional shape" in str(w.message)]
    finally:
        env.close()


@pytest.mark.slow
def test_the_example_trains_ppo_with_a_cnn_on_depth_and_saves_it(tmp_path):
    example = _example()
    assert example.main(["--steps", "128", "--out", str(tmp_path)]) == 0
    model = PPO.load(tmp_path / "ppo_lanekeep.zip", device="cpu")
    assert model.num_timesteps >= 128
    assert isinstance(model.policy.features_extractor.extractors["depth"], NatureCNN)
