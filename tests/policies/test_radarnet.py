"""The radar encoder: invariant to the detections' order and to empty rows, reads their
velocities, fuses as a fourth modality, and learns the speed of the car ahead from them."""
import pytest
import torch

from policies.configs import RadarNetConfig, get_config
from policies.encoders.radarnet import RadarNetEncoder
from policies.fusion.model import FusionModel
from tests.rl.helpers import TINY_FUSION


def _detections(batch: int, n: int, gen: torch.Generator) -> torch.Tensor:
    d = torch.stack([torch.rand(batch, n, generator=gen) * 80 + 1, (torch.rand(batch, n, generator=gen) - 0.5) * 0.5,
                     (torch.rand(batch, n, generator=gen) - 0.5) * 0.2, torch.randn(batch, n, generator=gen) * 3], -1)
    return d


def test_output_ignores_the_order_of_detections_and_empty_rows():
    enc = RadarNetEncoder(RadarNetConfig(point_mlp=(16, 32), out_dim=8)).eval()
    gen = torch.Generator().manual_seed(0)
    det = _detections(3, 10, gen)
    out = enc(det)
    assert torch.allclose(enc(det[:, torch.randperm(10, generator=gen)]), out, atol=1e-6)
    padded = torch.cat([det, torch.zeros(3, 6, 4)], 1)
    assert torch.allclose(enc(padded), out, atol=1e-6)
    empty = enc(torch.zeros(2, 5, 4))
    assert torch.isfinite(empty).all() and torch.allclose(empty[0], empty[1])
    faster = det.clone()
    faster[..., 3] += 2.0
    assert not torch.allclose(enc(faster), out, atol=1e-4)  # the velocities are read


def test_radar_fuses_as_a_fourth_modality():
    cfg = get_config("cpu", {**TINY_FUSION, "modalities": ["rgb", "depth", "lidar", "radar"], "fusion": "full"})
    model = FusionModel(cfg).eval()
    assert model.feature_dim == 4 * 32
    gen = torch.Generator().manual_seed(0)
    obs = {"rgb": torch.randint(0, 255, (2, 32, 32, 3), dtype=torch.uint8), "depth": torch.rand(2, 32, 32) * 30,
           "lidar": torch.randn(2, 128, 3) * 10, "radar": _detections(2, 16, gen)}
    assert model(obs).shape == (2, 128)


@pytest.mark.parametrize("key, value", [("point_mlp", []), ("range_scale", 0.0), ("out_dim", 0)])
def test_bad_radarnet_settings_are_refused_with_the_key(key, value):
    with pytest.raises(ValueError, match=f"radarnet.{key}"):
        get_config("cpu", {"modalities": ["radar"], "radarnet": {key: value}})


def _to_detections(x: torch.Tensor, y: torch.Tensor, z: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    r = torch.sqrt(x ** 2 + y ** 2 + z ** 2)
    return torch.stack([r, torch.atan2(y, x), torch.asin(z / r), v], -1)


def test_learns_the_relative_speed_of_the_car_in_the_lane_ahead():
    """Static roadside points (3-15 m to either side) and ground points, all closing at the ego's
    speed, and a lead car in the lane (a few detections within 0.9 m of the axis) whose relative
    speed is the target: the encoder must pick the lead out of the clutter and read its speed."""
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)

    def u(b: int, n: int, lo: float, hi: float) -> torch.Tensor:
        return torch.rand(b, n, generator=gen) * (hi - lo) + lo

    def batch(b: int) -> tuple[torch.Tensor, torch.Tensor]:
        ego = u(b, 1, 0.0, 10.0)
        side = torch.where(torch.rand(b, 16, generator=gen) < 0.5, -1.0, 1.0) * u(b, 16, 3.0, 15.0)
        roadside = _to_detections(u(b, 16, 2.0, 80.0), side, u(b, 16, -0.5, 4.0), -ego.expand(b, 16))
        ground = _to_detections(u(b, 8, 7.0, 80.0), u(b, 8, -6.0, 6.0), torch.full((b, 8), -0.6), -ego.expand(b, 8))
        rel = torch.randn(b, generator=gen) * 2
        lead = _to_detections(u(b, 1, 5.0, 45.0).expand(b, 4), u(b, 4, -0.9, 0.9), u(b, 4, -0.3, 1.0),
                              rel[:, None].expand(b, 4))
        rows = torch.cat([roadside, ground, lead], 1)
        return rows[:, torch.randperm(28, generator=gen)], rel

    enc = RadarNetEncoder(RadarNetConfig(point_mlp=(32, 64), out_dim=32))
    head = torch.nn.Sequential(torch.nn.ReLU(), torch.nn.Linear(32, 1))
    opt = torch.optim.Adam([*enc.parameters(), *head.parameters()], lr=3e-3)
    for _ in range(400):
        x, y = batch(64)
        loss = (head(enc(x))[:, 0] - y).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    x, y = batch(512)
    with torch.no_grad():
        err = (head(enc(x))[:, 0] - y).abs().mean()
    median_err = (y - y.median()).abs().mean()
    assert err < 0.3 * median_err, f"error {err:.3f} m/s against the median predictor's {median_err:.3f}"
