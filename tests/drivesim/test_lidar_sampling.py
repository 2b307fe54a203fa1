"""LiDAR ring sampling in pure torch, on analytically rendered inverse-depth images."""
import math

import pytest
import torch

from drivesim.sensors.config import LidarConfig
from drivesim.sensors.suite import SensorSuiteConfig
from drivesim.sensors.lidar import LidarSampler, channel_elevations_deg, resample_fixed

MOUNT = (1.35, 0.0, 1.9)


def lidar_cfg(**kw) -> LidarConfig:
    return SensorSuiteConfig.from_dict({"lidar": {"mount_xyz": list(MOUNT), **kw}}).lidar


def inverse_depth(positions: torch.Tensor) -> torch.Tensor:
    """1 / (-z) of camera-frame position images (..., H, W, 4) (OpenGL: depth = -z; w = 1 on a
    hit), 0 where nothing was hit: what the ring pack's shader writes."""
    z = positions[..., 2]
    return torch.where((z < 0) & (positions[..., 3] > 0.5), z.reciprocal().neg_(), 0.0)


def render_ring(sampler: LidarSampler, planes, far: float = 200.0) -> torch.Tensor:
    """Ray-cast the ring cameras' pixel centres against planes (normal, offset, mask(p)),
    returning the (1, K, H, W) inverse depth the ring pack renders, from positions in
    SAPIEN's OpenGL camera convention."""
    g = sampler.geometry
    v, u = torch.meshgrid(torch.arange(g.height, dtype=torch.float64) + 0.5,
                          torch.arange(g.width, dtype=torch.float64) + 0.5, indexing="ij")
    left = -(u - g.cx) / g.fx
    up = -(v - g.cy) / g.fy
    origin = torch.tensor(MOUNT, dtype=torch.float64)
    images = []
    for yaw in g.yaws:
        c, s = math.cos(yaw), math.sin(yaw)
        d = torch.stack([c * 1.0 - s * left, s * 1.0 + c * left, up], -1)  # fwd component = 1
        best = torch.full(left.shape, math.inf, dtype=torch.float64)
        for normal, offset, mask in planes:
            n = torch.tensor(normal, dtype=torch.float64)
            denom = d @ n
            t = (offset - origin @ n) / denom
            p = origin + t.unsqueeze(-1) * d
            ok = (t > 0) & (t * d.norm(dim=-1) < far) & mask(p)
            best = torch.where(ok & (t < best), t, best)
        hit = torch.isfinite(best)
        t = torch.where(hit, best, torch.zeros_like(best))
        pos = torch.stack([-left * t, up * t, -t, hit.double()], -1)
        images.append(pos)
    return inverse_depth(torch.stack(images)[None].float())


GROUND = ((0.0, 0.0, 1.0), 0.0, lambda p: torch.ones(p.shape[:-1], dtype=torch.bool))


def wall_x(x: float, y_max: float = math.inf):
    return ((1.0, 0.0, 0.0), x, lambda p: p[..., 1] < y_max)


def test_ground_returns_lie_on_configured_channels():
    sampler = LidarSampler(lidar_cfg(num_points=8192))
    out = sampler(render_ring(sampler, [GROUND]), torch.Generator().manual_seed(0))
    pts = out.points[0].double()
    assert pts.shape == (8192, 3)
    assert pts[:, 2].abs().max() < 1e-3
    rel = pts - torch.tensor(MOUNT, dtype=torch.float64)
    elev = torch.rad2deg(torch.atan2(rel[:, 2], rel[:, :2].norm(dim=1)))
    channels = channel_elevations_deg(sampler.cfg)
    err = (elev[:, None] - channels[None]).abs().min(dim=1).values
    assert err.max() < 0.01
    # every downward channel that reaches the ground within range is present
    reach = [e for e in channels.tolist() if e < 0 and MOUNT[2] / math.sin(math.radians(-e)) <= 50.0]
    seen = channels[(elev[:, None] - channels[None]).abs().argmin(dim=1)].unique().tolist()
    assert sorted(reach) == sorted(seen)


def test_wall_points_are_on_the_wall_and_silhouettes_do_not_fly():
    sampler = LidarSampler(lidar_cfg())
    # near wall only on the right (y < 0), far wall behind it: an occlusion edge at y = 0
    ring = render_ring(sampler, [GROUND, wall_x(10.0, y_max=0.0), wall_x(30.0)])
    pts, valid = sampler.exact_returns(ring)
    p = pts[0][valid[0]]
    off_ground = p[p[:, 2] > 0.05]
    on_near = (off_ground[:, 0] - 10.0).abs() < 1e-3
    on_far = (off_ground[:, 0] - 30.0).abs() < 1e-3
    assert on_near.sum() > 100 and on_far.sum() > 100
    assert bool((on_near | on_far).all()), off_ground[~(on_near | on_far)][:5]


def test_point_count_subsample_repeat_and_empty():
    gen = torch.Generator().manual_seed(1)
    pts = torch.arange(30, dtype=torch.float32).view(1, 10, 3).repeat(2, 1, 1)
    valid = torch.zeros(2, 10, dtype=torch.bool)
    valid[0, :3] = True
    out, count = resample_fixed(pts, valid, 7, gen)
    assert out.shape == (2, 7, 3) and count.tolist() == [3, 0]
    rows = {tuple(r) for r in out[0].tolist()}
    assert rows == {tuple(r) for r in pts[0, :3].tolist()}  # all returns, repeated
    assert bool((out[1] == 0).all())
    valid[1] = True
    out, count = resample_fixed(pts, valid, 4, gen)
    assert len({tuple(r) for r in out[1].tolist()}) == 4  # a subset without repeats
    out, count = resample_fixed(pts, valid, 25, gen)  # more points asked than beams exist
    assert out.shape == (2, 25, 3)
    assert {tuple(r) for r in out[1].tolist()} == {tuple(r) for r in pts[1].tolist()}
    # subsets are uniform: over many draws every valid beam is picked about equally often
    hits = torch.zeros(10)
    for _ in range(400):
        out, _ = resample_fixed(pts[1:], valid[1:], 3, gen)
        hits += torch.isin(pts[1, :, 0], out[0, :, 0]).float()
    assert hits.min() > 80 and hits.max() < 160  # expected 120 each


def test_noise_and_dropoff_statistics():
    cfg = lidar_cfg(noise_std_m=0.1, dropoff_prob=0.5, num_points=4096)
    sampler = LidarSampler(cfg)
    ring = render_ring(sampler, [GROUND, wall_x(10.0)])
    exact_pts, exact_valid = sampler.exact_returns(ring)
    out = sampler(ring, torch.Generator().manual_seed(2))
    n_exact = int(exact_valid.sum())
    assert abs(int(out.num_returns[0]) - 0.5 * n_exact) < 0.05 * n_exact
    wall = out.points[0][(out.points[0][:, 2] > 0.5)]
    resid = wall[:, 0] - 10.0  # range noise on a wall facing the sensor ~ x noise
    assert 0.07 < float(resid.std()) < 0.13
    assert abs(float(resid.mean())) < 0.02


def test_batched_rows_are_independent():
    sampler = LidarSampler(lidar_cfg())
    a = render_ring(sampler, [GROUND, wall_x(10.0)])
    b = render_ring(sampler, [GROUND, wall_x(20.0)])
    pts, valid = sampler.exact_returns(torch.cat([a, b]))
    fwd = lambda i: pts[i][valid[i] & (pts[i][:, 2] > 0.5) & (pts[i][:, 1].abs() < 1)][:, 0]
    assert torch.allclose(fwd(0), torch.tensor(10.0), atol=1e-3)
    assert torch.allclose(fwd(1), torch.tensor(20.0), atol=1e-3)


def test_wrong_image_shape_is_rejected():
    sampler = LidarSampler(lidar_cfg())
    with pytest.raises(ValueError, match="ring inverse depth"):
        sampler.exact_returns(torch.zeros(1, 3, 8, 8))
    g = sampler.geometry
    with pytest.raises(ValueError, match="ring inverse depth"):  # a position image is not one
        sampler.exact_returns(torch.zeros(1, 4, g.height, g.width, 4))
