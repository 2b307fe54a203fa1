"""Stacked depth frames: the history per env (reset fill, stride, partial resets), the env's
observation, and the policy's depth encoder taking as many channels as the sensor stacks."""
import gymnasium as gym
import pytest
import torch

import drivesim  # noqa: F401
from drivesim.sensors.history import FrameHistory
from policies.rl.networks import SACActorCritic
from tests.rl.helpers import TINY_FUSION

DEPTH_ONLY = {"rgb": False, "lidar": False, "depth": {"width": 32, "height": 32}, "state": {"route": "command"}}


def _frame(value: float, envs: int = 2) -> torch.Tensor:
    return torch.full((envs, 2, 3), value)


def test_history_fills_on_reset_shifts_per_step_and_keeps_strided_frames():
    h = FrameHistory(stack=3, stride=2)  # frames t, t-2, t-4
    out = h.push(_frame(0), torch.tensor([0, 0]))
    assert out.shape == (2, 3, 2, 3) and (out == 0).all()  # a first frame fills the history
    for t in range(1, 6):
        out = h.push(_frame(t), torch.tensor([t, t]))
    assert out[0, :, 0, 0].tolist() == [5, 3, 1]
    # env 1 resets, env 0 is observed again without a step (a partial reset): env 0 keeps its history
    out = h.push(_frame(9), torch.tensor([5, 0]))
    assert out[0, :, 0, 0].tolist() == [5, 3, 1] and out[1, :, 0, 0].tolist() == [9, 9, 9]
    out = h.push(_frame(10), torch.tensor([6, 1]))
    assert out[0, :, 0, 0].tolist() == [10, 4, 2] and out[1, :, 0, 0].tolist() == [10, 9, 9]


def test_stacked_depth_holds_the_previous_frame_and_no_frame_of_the_last_episode():
    sensors = {**DEPTH_ONLY, "depth": {**DEPTH_ONLY["depth"], "stack": 2}}
    env = gym.make("DriveSim-Follow-v0", town="Town01", start=1, sensors=sensors)
    assert env.observation_space["depth"].shape == (1, 2, 32, 32)
    obs, _ = env.reset(seed=0)
    assert torch.equal(obs["depth"][:, 0], obs["depth"][:, 1])
    previous = obs["depth"][:, 0].clone()
    for _ in range(5):
        obs, *_ = env.step(torch.tensor([[0.0, 1.0]]))
        assert torch.equal(obs["depth"][:, 1], previous)
        previous = obs["depth"][:, 0].clone()
    assert not torch.equal(obs["depth"][:, 0], obs["depth"][:, 1])  # the ego moved between them
    obs, _ = env.reset(seed=1)
    assert torch.equal(obs["depth"][:, 0], obs["depth"][:, 1])
    env.close()


def test_a_channel_axis_gives_one_frame_the_layout_of_a_stack():
    frames = {}
    for axis in (False, True):
        sensors = {**DEPTH_ONLY, "depth": {**DEPTH_ONLY["depth"], "channel_axis": axis}}
        env = gym.make("DriveSim-Follow-v0", town="Town01", start=1, sensors=sensors)
        obs, _ = env.reset(seed=0)
        assert tuple(obs["depth"].shape) == env.observation_space["depth"].shape
        frames[axis] = obs["depth"]
        env.close()
    assert frames[True].shape == (1, 1, 32, 32) and torch.equal(frames[True][:, 0], frames[False])


@pytest.mark.parametrize("key, value", [("stack", 0), ("stack", 9), ("stack_stride", 0)])
def test_bad_stack_settings_are_refused_with_the_key(key, value):
    sensors = {**DEPTH_ONLY, "depth": {**DEPTH_ONLY["depth"], key: value}}
    with pytest.raises(ValueError, match=f"depth.{key}"):
        gym.make("DriveSim-LaneKeep-v0", town="Town02", sensors=sensors)


def _policy(frames: int, **densenet) -> SACActorCritic:
    spec = {"depth": ((frames, 32, 32), torch.float32), "state": ((8,), torch.float32)}
    fusion = {**TINY_FUSION, "densenet": {**TINY_FUSION["densenet"], **densenet}}
    return SACActorCritic(spec, 2, fusion="cpu", fusion_overrides={**fusion, "modalities": ["depth"]},
                          latent_dim=8, actor_hidden_dims=[16], critic_hidden_dims=[16])


def test_the_depth_encoder_takes_one_channel_per_stacked_frame():
    policy = _policy(3)
    assert policy.encoder.fusion.encoders["depth"].stem[0].in_channels == 3
    obs = {"depth": torch.rand(4, 3, 32, 32) * 20, "state": torch.zeros(4, 8)}
    assert policy.actor.deterministic(policy.encoder(obs)).shape == (4, 2)
    with pytest.raises(ValueError, match="3 stacked frames"):
        policy.encoder({"depth": torch.rand(4, 32, 32), "state": torch.zeros(4, 8)})
    with pytest.raises(ValueError, match="densenet.in_channels"):
        _policy(3, in_channels=2)


def test_frame_difference_feeds_the_newest_frame_and_its_clipped_change():
    from policies.encoders.densenet import DenseNetEncoder
    from tests.policies.helpers import tiny_densenet

    enc = DenseNetEncoder(tiny_densenet(in_channels=2, frame_difference=True, difference_scale_m=2.0, max_depth=50.0))
    seen = {}
    enc.stem.register_forward_pre_hook(lambda m, args: seen.update(x=args[0]))
    depth = torch.full((1, 2, 32, 32), 10.0)
    depth[:, 0, :, :16] = 11.0  # the left half moved 1 m away since the older frame
    depth[:, 1, :, 16:] = 40.0  # the right half came 30 m closer: clipped
    enc(depth)
    x = seen["x"]
    assert torch.allclose(x[0, 0, :, :16], torch.tensor(11.0 / 50)) and torch.allclose(x[0, 0, :, 16:], torch.tensor(0.2))
    assert torch.allclose(x[0, 1, :, :16], torch.tensor(0.5)) and torch.allclose(x[0, 1, :, 16:], torch.tensor(-1.0))


def test_frame_difference_without_stacked_frames_is_refused_with_the_key():
    spec = {"depth": ((32, 32), torch.float32), "state": ((8,), torch.float32)}
    fusion = {**TINY_FUSION, "densenet": {**TINY_FUSION["densenet"], "frame_difference": True}, "modalities": ["depth"]}
    with pytest.raises(ValueError, match="densenet.frame_difference: needs stacked depth frames"):
        SACActorCritic(spec, 2, fusion="cpu", fusion_overrides=fusion, latent_dim=8, actor_hidden_dims=[16],
                       critic_hidden_dims=[16])
