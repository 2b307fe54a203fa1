"""The semantic camera: every piece of scenery has a class, the picture agrees pixel for pixel
with the depth camera of the same geometry (sky where nothing was drawn, the lead car where depth
reads its distance), and it is off by default."""
import gymnasium as gym
import numpy as np
import pytest
import torch

import drivesim  # noqa: F401
from drivesim.evaluation import NO_SENSORS
from drivesim.expert import ScriptedExpert
from drivesim.sensors.semantic import CLASS_ID, CLASSES, PALETTE, actor_class, colourise
from drivesim.sensors.suite import SensorSuiteConfig
from scenes.presets import load_town

SIZE = 96
CAMERA = {"width": SIZE, "height": SIZE}


def test_every_town_mesh_and_actor_kind_has_a_class():
    names = {name for town in ("Town01", "Town02", "Town03", "Town04") for name in load_town(town).meshes}
    classes = {name: CLASSES[actor_class(f"town_{name}")] for name in names}
    assert "unlabeled" not in classes.values(), classes
    assert classes["road"] == "road" and classes["marking_white"] == classes["marking_yellow"] == "lane_marking"
    assert classes["tree_crown"] == classes["tree_trunk"] == "vegetation" and classes["building_0"] == "building"
    assert CLASSES[actor_class("npc_3")] == CLASSES[actor_class("ego_body")] == "vehicle"
    assert actor_class("something_new") == CLASS_ID["unlabeled"]
    assert PALETTE.shape == (len(CLASSES), 3) and len({tuple(c) for c in PALETTE}) == len(CLASSES)
    assert colourise(np.array([[CLASS_ID["road"]]])).tolist() == [[[128, 64, 128]]]


def test_semantic_is_off_by_default_and_true_turns_it_on():
    assert not SensorSuiteConfig.from_dict({}).semantic.enabled
    suite = SensorSuiteConfig.from_dict({"semantic": True})
    assert suite.semantic.enabled
    assert (suite.semantic.width, suite.semantic.height) == (suite.rgb.width, suite.rgb.height)


@pytest.fixture(scope="module")
def follow_frames():
    """A Follow episode driven by the expert: the semantic picture beside depth of the same geometry."""
    env = gym.make("DriveSim-Follow-v0", town="Town01", start=1, sensors={
        **NO_SENSORS, "semantic": {"enabled": True, **CAMERA}, "depth": {"enabled": True, **CAMERA}})
    obs, _ = env.reset(seed=0)
    assert env.observation_space["semantic"].shape == (1, SIZE, SIZE) and obs["semantic"].dtype == torch.uint8
    expert = ScriptedExpert(env.unwrapped)
    frames = []
    for step in range(60):
        obs, _, _, _, info = env.step(expert.act())
        if step % 20 == 19:
            frames.append((obs["semantic"][0].numpy(), obs["depth"][0].numpy(), float(info["distance_gap"][0])))
    env.close()
    return frames


@pytest.mark.slow
def test_sky_is_where_depth_has_no_surface_and_the_road_is_below(follow_frames):
    for semantic, depth, _ in follow_frames:
        sky = semantic == CLASS_ID["sky"]
        assert sky.any() and np.array_equal(sky, depth >= 300.0)
        lower = semantic[SIZE * 3 // 4:]
        assert (lower == CLASS_ID["road"]).mean() > 0.5
        assert not sky[SIZE * 9 // 16:].any()  # only the town edge shows sky at the horizon (mid-height)
        assert {CLASS_ID[c] for c in ("building", "lane_marking", "sidewalk")} <= set(np.unique(semantic).tolist())


@pytest.mark.slow
def test_the_lead_car_is_a_vehicle_at_its_distance(follow_frames):
    """The vehicle pixels near the image centre read the lead's depth: bumper-to-bumper gap plus
    the camera's 2 m mount behind the ego's front (within a car's depth)."""
    for semantic, depth, gap in follow_frames:
        centre = np.zeros_like(semantic, dtype=bool)
        centre[SIZE // 3:SIZE * 2 // 3, SIZE // 3:SIZE * 2 // 3] = True
        lead = (semantic == CLASS_ID["vehicle"]) & centre
        assert lead.sum() >= 4, "no vehicle pixels ahead"
        seen = float(np.median(depth[lead]))
        assert gap + 0.5 < seen + 3.0 and seen < gap + 6.0, (seen, gap)
