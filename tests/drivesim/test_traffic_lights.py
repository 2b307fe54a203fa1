"""Traffic lights: the phases of a signalised junction never give two axes a go at once, NPCs
wait at a red stop line and go on green, the expert stops for red, a car that runs a red light
is counted and its driving score takes CARLA's 0.70, and the lamp the camera sees is the
phase's colour."""
import gymnasium as gym
import numpy as np
import pytest
import torch

import drivesim  # noqa: F401  (registers the envs)
from drivesim.roads.lane_tensors import LaneTensors
from drivesim.world.traffic import Traffic, TrafficConfig
from drivesim.world.traffic_lights import AMBER, GREEN, NONE, RED, TrafficLightConfig, TrafficLights
from scenes import load_town

NO_SENSORS = {"rgb": {"enabled": False}, "depth": {"enabled": False}, "lidar": {"enabled": False}}
LIGHTS = {"traffic_lights": {"enabled": True}}


@pytest.fixture(scope="module")
def town():
    return load_town("Town01")


def _lights(town, cfg=None, num_envs=1) -> TrafficLights:
    lights = TrafficLights(town, cfg or TrafficLightConfig(enabled=True))
    lights.bind(LaneTensors(town.lanes), num_envs, "cpu")
    return lights


def test_each_junction_gives_one_axis_at_a_time_green_then_amber_then_red(town):
    cfg = TrafficLightConfig(enabled=True, green_s=4.0, amber_s=2.0, all_red_s=1.0)
    lights = _lights(town, cfg)
    assert lights.nodes == [n for n in range(len(town.network.nodes)) if town.network.degree(n) == 4]
    assert len(lights.approaches) == 4 * len(lights.nodes)
    lights.reset(torch.arange(1), np.random.default_rng(0))
    seen, dt = [], 0.05
    for _ in range(int(2 * cfg.cycle_s / dt)):
        colours = lights.colours()[0]
        for j in range(len(lights.nodes)):
            by_group = [{int(colours[l]) for a in lights.approaches if a.junction == j and a.group == g
                         for l in a.lanes} for g in (0, 1)]
            assert all(len(g) == 1 for g in by_group)  # every lane of an axis shows the same
            assert RED in (by_group[0] | by_group[1])  # never both axes going
        seen.append(int(colours[lights.approaches[0].lanes[0]]))
        lights.step(dt)
    assert int(colours[[l.index for l in town.lanes.lanes if l.is_junction][0]]) == NONE
    runs = [(c, len(list(g))) for c, g in __import__("itertools").groupby(seen)]
    steps = {c: [n for k, n in runs[1:-1] if k == c] for c in (GREEN, AMBER, RED)}
    assert steps[GREEN] and all(n == round(cfg.green_s / dt) for n in steps[GREEN])
    assert steps[AMBER] and all(n == round(cfg.amber_s / dt) for n in steps[AMBER])
    assert all(n == round((cfg.cycle_s / 2 + cfg.all_red_s) / dt) for n in steps[RED])
    with pytest.raises(ValueError, match="world.traffic_lights.junctions"):
        gym.make("DriveSim-LaneKeep-v0", world={"traffic_lights": {"enabled": True, "junctions": "y"}})


def test_npcs_wait_at_a_red_stop_line_and_go_on_green(town):
    lights = _lights(town, TrafficLightConfig(enabled=True, random_offsets=False))
    a = lights.approaches[0]
    lane = town.lanes.lanes[a.lanes[0]]
    tr = Traffic(lights.lanes, 1, TrafficConfig(density=0.0, max_vehicles=1))
    tr.place_routed(torch.arange(1), 0, [[lane.index, lane.successors[0]]], torch.tensor([lane.index]),
                    torch.tensor([max(0.0, lane.length - 40.0)]), torch.tensor([8.0]))
    red = torch.full_like(lights.colours(), RED)
    for _ in range(300):
        tr.step(0.05, None, None, None, signals=red)
    assert tr.lane[0, 0].item() == lane.index and tr.v[0, 0].item() < 0.05
    assert 0.8 < lane.length - tr.s[0, 0].item() < 4.0  # at the line: 1 m before the lane's end, IDM's gap
    green = torch.full_like(red, GREEN)
    for _ in range(200):
        tr.step(0.05, None, None, None, signals=green)
    assert tr.lane[0, 0].item() != lane.index


def _drive(policy: str, steps: int, seed: int = 3) -> tuple[dict, list[tuple[int, float, float]]]:
    from drivesim.expert import ScriptedExpert

    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0, world=LIGHTS,
                   sensors=NO_SENSORS, max_episode_steps=steps)
    expert = ScriptedExpert(env)
    env.reset(seed=seed)
    colours, info = [], {}
    for _ in range(steps):
        action = expert.act() if policy == "expert" else torch.tensor([[expert.act()[0, 0].item(), 1.0]])
        _, _, term, trunc, info = env.step(action)
        colours.append((int(info["traffic_light"][0]), float(info["speed"][0]), float(info["stop_line_distance"][0])))
        if term.any() or trunc.any():
            break
    env.close()
    return info, colours


@pytest.mark.slow
def test_the_expert_stops_for_red_and_a_car_that_does_not_is_penalised():
    info, steps = _drive("expert", 1500)
    waiting = [line for colour, speed, line in steps if colour == RED and speed < 0.1]
    assert waiting and all(1.0 < line < 4.0 for line in waiting)  # it met a red and waited at the line
    assert int(info["num_red_lights"][0]) == 0 and any(c == GREEN for c, _, _ in steps)
    info, _ = _drive("floor it", 600)  # steered by the expert, pedal down: through the reds
    runs = int(info["num_red_lights"][0])
    assert runs >= 1
    assert float(info["driving_score"][0]) == pytest.approx(float(info["route_completion"][0]) * 0.7 ** runs,
                                                           rel=1e-5)


@pytest.mark.slow
def test_the_lamp_in_the_camera_is_the_phase_colour(town):
    """The head of the ego's approach, seen from its stop line at 128 px: the lit lamp's pixels."""
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0,
                   world={"traffic_lights": {"enabled": True, "random_offsets": False}},
                   sensors={**NO_SENSORS, "rgb": {"enabled": True, "width": 128, "height": 128}})
    env.reset(seed=0)
    u = env.unwrapped
    a = u.lights.approaches[0]
    lane = town.lanes.lanes[a.lanes[0]]
    found = {}
    for colour in (RED, GREEN):
        phase = {RED: u.lights.cfg.cycle_s / 2 + 0.5, GREEN: 0.5}[colour] if a.group == 0 else \
            {RED: 0.5, GREEN: u.lights.cfg.cycle_s / 2 + 0.5}[colour]
        u.lights.time[:] = phase
        assert int(u.lights.colours()[0, lane.index]) == colour
        xy, yaw = town.lanes.pose_at(lane.index, lane.length - 8.0)
        u.vehicle.reset(torch.arange(1), torch.tensor([xy]), torch.tensor([yaw]))
        obs, *_ = env.step(torch.zeros(1, 2))
        rgb = obs["rgb"][0].float().numpy()
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        # lit lamps only: trees stay under 70 of green over red, the yellow lines under 40 of red over green
        found[colour] = (int((r - g > 80).sum()), int((g - r > 90).sum()))
    env.close()
    assert found[RED][0] > 0 and found[RED][1] == 0, found
    assert found[GREEN][1] > 0 and found[GREEN][0] == 0, found


def test_the_state_can_hold_the_light_as_a_privileged_entry():
    from drivesim.sensors.suite import SensorSuiteConfig

    state = SensorSuiteConfig.from_dict({"state": {"route": "command", "traffic_light": True}}).state
    assert state.layout()[-4:] == ["light_green", "light_amber", "light_red", "stop_line_distance"]
    assert state.privileged  # what the camera shows: named as a shortcut
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0,
                   world={"traffic_lights": {"enabled": True, "random_offsets": False}},
                   sensors={**NO_SENSORS, "state": {"route": "command", "traffic_light": True}})
    env.reset(seed=0)
    u = env.unwrapped
    lane = u.town.lanes.lanes[u.lights.approaches[0].lanes[0]]
    xy, yaw = u.town.lanes.pose_at(lane.index, lane.length - 20.0)
    u.vehicle.reset(torch.arange(1), torch.tensor([xy]), torch.tensor([yaw]))
    env.step(torch.zeros(1, 2))  # the state is read while the frame renders: from the last step's lane
    obs, _, _, _, info = env.step(torch.zeros(1, 2))
    light = obs["state"][0, -4:]
    colour = int(info["traffic_light"][0])
    assert colour in (GREEN, AMBER, RED) and light[:3].tolist() == [float(colour == c) for c in (GREEN, AMBER, RED)]
    assert float(light[3]) == pytest.approx(float(info["stop_line_distance"][0]), abs=0.5)
    env.close()


def test_the_light_red_label_is_one_exactly_while_the_approach_ahead_shows_red_or_amber():
    """The auxiliary label a BC model learns to read off the camera: on for red and amber within
    the command horizon, off for green, off for a line beyond the horizon and without lights."""
    from drivesim.dataset.labels import COMMAND_HORIZON, step_labels

    world = {"traffic_lights": {"enabled": True, "random_offsets": False, "green_s": 1.0, "amber_s": 0.5,
                                "all_red_s": 0.5}}
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0, world=world,
                   sensors={**NO_SENSORS, "state": {"route": "command"}})
    env.reset(seed=0)
    u = env.unwrapped
    far = COMMAND_HORIZON + 10.0
    lane = max((u.town.lanes.lanes[a.lanes[0]] for a in u.lights.approaches), key=lambda lane: lane.length)
    assert lane.length > far + 5.0
    seen = {}
    for before_line, inside in ((20.0, True), (far, False)):
        xy, yaw = u.town.lanes.pose_at(lane.index, lane.length - before_line)
        u.vehicle.reset(torch.arange(1), torch.tensor(np.array([xy])), torch.tensor([yaw]))
        for _ in range(int(2 * 3.0 / u.vehicle_cfg.dt) + 2):  # a whole cycle, the car standing
            _, _, _, _, info = env.step(torch.zeros(1, 2))
            colour = int(info["traffic_light"][0])
            label = float(step_labels(u)["light_red"][0])
            assert label == float(inside and colour in (RED, AMBER)), (before_line, colour, label)
            seen.setdefault(before_line, set()).add(colour)
    assert {GREEN, AMBER, RED} <= seen[20.0] and {GREEN, AMBER, RED} <= seen[far]
    env.close()
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0,
                   world={"traffic_lights": {"enabled": False}}, sensors={**NO_SENSORS, "state": {"route": "command"}})
    env.reset(seed=0)
    assert float(step_labels(env.unwrapped)["light_red"][0]) == 0.0
    env.close()
