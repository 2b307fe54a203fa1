"""The pedal from a predicted target speed: the law is the expert's own, the head reads the route
but not the ego entries, the mode survives the BC file, and SAC will not take its actor."""
import gymnasium as gym
import pytest
import torch

import drivesim  # noqa: F401  (registers the envs)
from drivesim.expert import ExpertConfig, ScriptedExpert
from drivesim.world.vehicle import VehicleConfig
from policies.pretrain.driving_model import DrivingModel, load_bc_model
from policies.pretrain.driving_train import BCConfig
from policies.pretrain.speed_control import SPEED_GAIN, pedal_towards, route_columns
from policies.rl.bc_file import BCFileError, load_pretrained_into
from policies.rl.config import PolicyConfig
from policies.rl.networks import SACActorCritic
from tests.policies.helpers import COMMAND_LAYOUT, TINY_BC_POLICY

NO_SENSORS = {"rgb": {"enabled": False}, "depth": {"enabled": False}, "lidar": {"enabled": False}}
LAYOUT = [n for n in COMMAND_LAYOUT if n != "acceleration"]  # speed, steering, 4 commands, junction distance
SPEC = {"rgb": ((32, 32, 3), torch.uint8), "depth": ((32, 32), torch.float32), "lidar": ((128, 3), torch.float32),
        "state": ((len(LAYOUT),), torch.float32)}
AUX = ("lateral_error", "target_speed")


def test_the_speed_law_gives_the_experts_pedal_in_traffic():
    """Wherever no car is inside the expert's emergency gap, its pedal is the law's for its target."""
    assert SPEED_GAIN == ExpertConfig().speed_gain
    env = gym.make("DriveSim-Navigate-v0", town="Town01", start=1, traffic_density=1.0, sensors=NO_SENSORS)
    env.reset(seed=3)
    u = env.unwrapped
    expert, checked, braking = ScriptedExpert(u), 0, 0
    for _ in range(800):  # until it has braked a while (a bend, a red light, a car ahead)
        if braking >= 10:
            break
        action, target = expert.plan()
        st = u.privileged_state()
        if float(st["lead_gap"][0]) >= 0.75 * ExpertConfig().min_gap:
            law = pedal_towards(target, st["speed"], u.vehicle_cfg)
            assert float(law[0]) == pytest.approx(float(action[0, 1]), abs=1e-6)
            checked += 1
            braking += float(action[0, 1]) < -0.05
        env.step(action)
    env.close()
    assert checked > 100 and braking >= 10


def _model(pedal: str = "target_speed") -> DrivingModel:
    torch.manual_seed(0)
    cfg = PolicyConfig(**TINY_BC_POLICY, state_layout=tuple(LAYOUT))
    return DrivingModel(SPEC, cfg, 2, {"target_speed": (6.0, 3.0)}, AUX, pedal).eval()


def _obs(n: int = 6) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(1)
    state = torch.zeros(n, len(LAYOUT))
    state[:, 0] = torch.linspace(0.0, 9.0, n)
    state[:, 2] = 1.0  # command: follow
    state[:, 6] = 30.0
    return {"rgb": torch.randint(0, 255, (n, 32, 32, 3), generator=g, dtype=torch.uint8),
            "depth": torch.rand(n, 32, 32, generator=g) * 20, "lidar": torch.randn(n, 128, 3, generator=g),
            "state": state}


def test_the_pedal_is_the_law_applied_to_the_head_and_the_steering_the_actors():
    model, obs = _model(), _obs()
    with torch.no_grad():
        action = model.act_inference(obs, VehicleConfig())
        direct, preds = model(obs)
    target = preds["target_speed"] * 3.0 + 6.0
    assert torch.allclose(action[:, 1], pedal_towards(target, obs["state"][:, 0], VehicleConfig()))
    assert torch.equal(action[:, 0], direct[:, 0])
    assert not torch.allclose(action[:, 1], direct[:, 1])
    assert torch.equal(_model("actor").act_inference(obs), _model("actor").policy.act_inference(obs))


def test_the_target_speed_head_reads_the_route_not_the_ego_entries():
    model, obs = _model(), _obs()
    assert route_columns(LAYOUT) == [2, 3, 4, 5, 6]
    with torch.no_grad():
        base = model(obs)[1]["target_speed"]
        ego = {**obs, "state": obs["state"].clone()}
        ego["state"][:, :2] = torch.randn(len(obs["state"]), 2) * 5  # speed and steering
        assert torch.equal(model(ego)[1]["target_speed"], base)
        turn = {**obs, "state": obs["state"].clone()}
        turn["state"][:, 2:6] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # command: left
        assert not torch.allclose(model(turn)[1]["target_speed"], base)


def test_the_pedal_source_survives_the_file_and_sac_refuses_its_actor(tmp_path):
    model, obs = _model(), _obs()
    path = model.save(tmp_path / "bc.pt", {"state_layout": LAYOUT})
    loaded, payload = load_bc_model(path)
    assert payload["pedal"] == "target_speed" and loaded.pedal == "target_speed"
    with torch.no_grad():
        assert torch.equal(loaded.act_inference(obs), model.act_inference(obs))
    sac = SACActorCritic(SPEC, 2, **{k: v for k, v in TINY_BC_POLICY.items()})
    with pytest.raises(BCFileError, match=r"bc\.pt: drives its pedal by a speed law"):
        load_pretrained_into(sac, path, actor=True)
    assert load_pretrained_into(sac, path, actor=False)  # its encoder is an ordinary one


@pytest.mark.parametrize("kwargs, message", [
    ({"pedal": "throttle"}, "pedal: must be one of actor, target_speed"),
    ({"pedal": "target_speed", "aux_labels": ("lateral_error",)}, "pedal: target_speed needs target_speed"),
])
def test_bad_pedal_settings_are_refused_naming_the_key(kwargs, message):
    with pytest.raises(ValueError, match=message):
        BCConfig(policy=PolicyConfig(**TINY_BC_POLICY), **kwargs).validate()
    with pytest.raises(ValueError, match="pedal"):
        DrivingModel(SPEC, PolicyConfig(**TINY_BC_POLICY, state_layout=("steering",)), 2, None, AUX, "target_speed")


def test_pretrain_refuses_a_speed_law_without_the_speed_in_the_state(tmp_path, capsys):
    from drivesim.cli.pretrain_driving import main
    from tests.policies.helpers import synthetic_folder

    data = synthetic_folder(tmp_path / "data", [("Town01", 0), ("Town01", 1)], extra_labels=("target_speed",))
    code = main(["--data", str(data), "--out", str(tmp_path / "bc"), "pedal=target_speed",
                 "aux_labels=[target_speed]", "sensors.state.ego=[steering]"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["drivesim-pretrain: error: pedal: target_speed needs the speed in the state (sensors.state.ego)"]
    assert not (tmp_path / "bc" / "bc.pt").exists()
