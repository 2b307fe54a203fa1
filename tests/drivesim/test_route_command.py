"""The ``command`` route signal: CARLA's high-level command at the next junction and the distance
to it, with no route geometry in the state vector."""
import gymnasium as gym
import numpy as np
import pytest
import torch

from drivesim.evaluation import NO_SENSORS
from drivesim.expert import ScriptedExpert
from drivesim.roads.route_tracker import COMMANDS, RouteTracker
from drivesim.sensors.config import StateConfig
from scenes.polyline import wrap_angle
from scenes.presets import load_town

HORIZON = 50.0
COMMAND_STATE = {**NO_SENSORS, "state": {"route": "command", "command_horizon_m": HORIZON}}


@pytest.fixture(scope="module")
def town01():
    return load_town("Town01")


def _heading_change(points: np.ndarray) -> float:
    d_in, d_out = points[1] - points[0], points[-1] - points[-2]
    return float(wrap_angle(np.arctan2(d_out[1], d_out[0]) - np.arctan2(d_in[1], d_in[0])))


def test_command_layout_holds_no_route_geometry():
    cfg = StateConfig(route="command")
    assert cfg.layout() == ["speed", "steering", "acceleration", "command_follow", "command_left",
                            "command_straight", "command_right", "junction_distance"]
    assert cfg.dim == 8 and not cfg.privileged
    assert not any(name.startswith("waypoint") for name in cfg.layout())
    assert StateConfig().privileged and StateConfig().dim == 23  # today's default: 10 waypoints
    assert StateConfig(route="none").layout() == ["speed", "steering", "acceleration"]


def test_junctions_of_a_preset_route_match_their_geometry(town01):
    """Start 4 of Town01 turns left, goes straight and turns right: each junction's entry lies on
    the route where its connector begins, and its turn agrees with the connector's heading change
    (left = counter-clockwise)."""
    route = town01.starts[3].route
    junctions = route.junctions()
    assert {turn for _, _, turn in junctions} == {"left", "straight", "right"}
    connectors = [town01.lanes.lanes[k] for k in route.lanes if town01.lanes.lanes[k].turn in COMMANDS]
    assert len(connectors) == len(junctions)
    for (s_in, s_out, turn), lane in zip(junctions, connectors):
        s_proj, lateral = route.project(lane.points[[0, -1]])
        assert s_proj == pytest.approx([s_in, s_out], abs=0.3) and np.abs(lateral).max() < 0.05
        change = np.degrees(_heading_change(lane.points))
        assert {"left": change > 45, "right": change < -45, "straight": abs(change) < 20}[turn], (turn, change)


def test_command_and_distance_along_a_route(town01):
    route = town01.starts[3].route
    tracker = RouteTracker(1, "cpu", waypoint_spacing=2.0)
    tracker.set_routes(torch.tensor([0]), [route])
    junctions = route.junctions()
    exits = [0.0] + [s_out for _, s_out, _ in junctions]
    for (s_in, s_out, turn), prev_exit in zip(junctions, exits):
        expected = COMMANDS.index(turn)
        for s, want_cmd, want_dist in ((s_in - 10.0, expected, 10.0),  # approaching
                                       ((s_in + s_out) / 2, expected, 0.0),  # inside the junction
                                       (s_in - HORIZON - 5.0, 0, HORIZON)):  # too far: follow the lane
            if s <= prev_exit:
                continue  # the previous junction is still ahead there
            tracker.s = torch.tensor([s])
            command, distance = tracker.command(HORIZON)
            assert int(command) == want_cmd, (turn, s)
            assert float(distance) == pytest.approx(want_dist, abs=1e-3), (turn, s)
    tracker.s = torch.tensor([route.length])  # past the last junction
    command, distance = tracker.command(HORIZON)
    assert int(command) == 0 and float(distance) == HORIZON


@pytest.mark.slow
def test_expert_drive_sees_left_then_straight_in_the_command_state(town01):
    """Driving Town01 Start 4, the state's one-hot announces the left turn, its distance falls to 0
    in the junction, then the straight crossing follows."""
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=4, traffic_density=0.0, sensors=COMMAND_STATE)
    obs, _ = env.reset(seed=0)
    assert env.observation_space["state"].shape == (1, 8)
    expert = ScriptedExpert(env.unwrapped)
    seen, dists = [], []
    for _ in range(600):
        if float(env.unwrapped.route.s[0]) > 155.0:  # inside the straight crossing
            break
        state = obs["state"][0]
        one_hot = state[3:7]
        assert float(one_hot.sum()) == 1.0 and set(one_hot.tolist()) <= {0.0, 1.0}
        cmd = COMMANDS[int(one_hot.argmax())]
        if not seen or seen[-1] != cmd:
            seen.append(cmd)
        dists.append((cmd, float(state[7])))
        obs, *_ = env.step(expert.act())
    env.close()
    assert seen[:4] == ["follow", "left", "follow", "straight"], seen
    left = [d for c, d in dists if c == "left"]
    assert left[0] == pytest.approx(HORIZON, abs=1.5) and min(left) == 0.0
    assert all(a >= b for a, b in zip(left, left[1:]))  # the distance only falls towards the junction


def test_ego_entries_pick_the_state_columns():
    """``ego`` leaves out the acceleration (the last pedal, which imitation can copy): the
    vector is the full one less that column, step by step."""
    full_cfg, short = StateConfig(route="command"), {**COMMAND_STATE["state"], "ego": ["speed", "steering"]}
    assert StateConfig(route="command", ego=("speed", "steering")).layout() == \
        [name for name in full_cfg.layout() if name != "acceleration"]
    envs = [gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0, sensors=sensors)
            for sensors in (COMMAND_STATE, {**NO_SENSORS, "state": short})]
    obs = [env.reset(seed=0)[0] for env in envs]
    assert envs[1].observation_space["state"].shape == (1, 7)
    keep = [i for i, name in enumerate(full_cfg.layout()) if name != "acceleration"]
    for step in range(12):
        action = torch.tensor([[0.1, 1.0 if step < 8 else -0.5]])
        obs = [env.step(action)[0] for env in envs]
        assert torch.equal(obs[1]["state"], obs[0]["state"][:, keep])
    assert float(obs[0]["state"][0, 2]) < 0  # the braking steps: the dropped column was not constant
    for env in envs:
        env.close()


@pytest.mark.parametrize("ego, route, message", [(["speed", "sonar"], "command", "unknown entry 'sonar'"),
                                                 (["speed", "speed"], "command", "twice"),
                                                 ([], "none", "needs an entry")])
def test_bad_ego_entries_are_refused_naming_the_key(ego, route, message):
    from scenes.configtools import from_dict

    with pytest.raises(ValueError, match=f"sensors.state.ego: .*{message}"):
        from_dict(StateConfig, {"ego": ego, "route": route}, "sensors.state")


def test_the_route_table_lists_the_commands_the_env_gives_along_each_route(tmp_path, capsys):
    """`drivesim-render routes`: each start's junctions are the ones the env's route tracker holds,
    in order, at the same fraction of the route."""
    from scenes.route_summary import route_rows
    from drivesim.cli import route_table

    rows = route_rows(["Town02"])
    assert [r["start"] for r in rows] == [1, 2, 3, 4]
    for row in rows:
        env = gym.make("DriveSim-LaneKeep-v0", town="Town02", start=row["start"], num_envs=1, sensors=NO_SENSORS,
                       traffic_density=0.0)
        try:
            env.reset(seed=0)
            tracker = env.unwrapped.route
            length = float(tracker.length[0])
            spans, turns = tracker._junction_s[0].tolist(), tracker._junction_turn[0].tolist()
            expected = " ".join(f"{COMMANDS[t]}@{s_in / length:.2f}" for (s_in, _), t in zip(spans, turns)
                                if s_in != float("inf"))
        finally:
            env.close()
        assert row["junctions"] == expected and abs(row["length_m"] - length) < 0.1, row
        lefts = [float(j.split("@")[1]) for j in expected.split() if j.startswith("left@")]
        assert (row["first_left"] is None) if not lefts else abs(row["first_left"] - lefts[0]) <= 0.005
    assert route_table.main(["--towns", "Town02", "--csv", str(tmp_path / "r.csv")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("| town | start |") and out.count("| Town02 |") == 4
    assert (tmp_path / "r.csv").read_text().startswith("town,start,length_m,junctions,first_left")
    assert route_table.main(["--towns", "Nowhere"]) == 2
