"""The town as SAPIEN renders it on the CPU: RGB looks like a street, depth is metric."""
import dataclasses

import numpy as np
import pytest

from drivesim.offline import OfflineRenderer
from scenes import PRESETS, TownSpec, build_town, load_town
from scenes.mesh import MeshBuilder

W = H = 128


def _label_share(frame, region, prefix):
    ids = [i for i, n in enumerate(frame.names) if n.startswith(f"town_{prefix}")]
    sub = frame.labels[region]
    return float(np.isin(sub, ids).mean()) if ids else 0.0


@pytest.mark.parametrize("name", [n if n == "Town02" else pytest.param(n, marks=pytest.mark.slow) for n in PRESETS])
def test_forward_rgb_shows_sky_road_and_buildings(name):
    town = load_town(name)
    start = town.start(1)
    frame = OfflineRenderer(town, W, H, 90.0).render(start.position, start.yaw)
    rgb = frame.rgb.astype(np.float32)
    assert frame.rgb.shape == (H, W, 3) and frame.rgb.dtype == np.uint8
    assert rgb.std() > 20.0  # not blank

    top = (slice(0, H // 4), slice(None))
    bottom = (slice(int(0.8 * H), H), slice(int(0.3 * W), int(0.7 * W)))
    # sky: nothing hit in part of the top band, and it looks blue
    sky = frame.labels[top] < 0
    assert sky.mean() > 0.1
    sky_px = rgb[top][sky]
    assert (sky_px[:, 2] > sky_px[:, 0] + 40).all()
    # road under the car: labelled road/markings, dark and grey
    assert _label_share(frame, bottom, "road") + _label_share(frame, bottom, "marking") > 0.9
    road_px = rgb[bottom].reshape(-1, 3)
    assert road_px.mean() < 0.75 * sky_px.mean()
    assert np.abs(road_px.mean(0) - road_px.mean()).max() < 25  # grey, not coloured
    # at least one building in view
    assert _label_share(frame, (slice(None), slice(None)), "building") > 0.01


@pytest.mark.parametrize("distance", [10.0, 40.0])
def test_depth_to_a_known_wall(distance):
    """A wall placed across the road `distance` metres ahead, also beyond ManiSkill's 32.767 m
    int16-millimetre limit: the depth image reads it within 2 cm."""
    spec = TownSpec(name="wall-test", blocks=(2, 1), block_size=100.0, building_density=0.0, tree_spacing=0.0,
                    pole_spacing=0.0, parked_car_density=0.0, seed=3)
    town = build_town(spec)
    lane = next(l for l in town.lanes.lanes if not l.is_junction and l.length > 60)
    p, yaw = town.lanes.pose_at(lane.index, 0.0)
    u = np.array([np.cos(yaw), np.sin(yaw)])
    wall = MeshBuilder()
    half = np.array([0.2, 4.0, 4.0])
    wall.box(np.array([*(p + (distance + half[0]) * u), half[2]]), yaw, half)
    town = dataclasses.replace(town, meshes={**town.meshes, "building_0": wall.build()})

    frame = OfflineRenderer(town, W, H, 60.0).render(p, yaw, height=2.0)
    centre = frame.depth[H // 2 - 2:H // 2 + 2, W // 2 - 2:W // 2 + 2]
    assert np.abs(centre - distance).max() < 0.02
    wall_id = frame.names.index("town_building_0")
    assert (frame.labels[H // 2, W // 2] == wall_id)
    # ground in front of the wall: depth grows towards the horizon row and matches z = h f / (v - cy)
    f = (H / 2) / np.tan(np.deg2rad(60.0) / 2)
    v = H - 3
    expected = 2.0 * f / (v + 0.5 - H / 2)
    assert abs(frame.depth[v, W // 2] - expected) < 0.02 * expected
