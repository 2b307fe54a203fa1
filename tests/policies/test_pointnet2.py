"""PointNet++: FPS and ball query against brute force, permutation invariance, any N."""
from __future__ import annotations

import pytest
import torch

from policies.configs import cpu_config
from policies.encoders import PointNet2Encoder
from policies.encoders.point_ops import ball_query, farthest_point_sample, gather_points, square_distance

from .helpers import tiny_pointnet2


def _fps_reference(xyz: torch.Tensor, npoint: int) -> torch.Tensor:
    """Textbook FPS, one cloud at a time, starting from the point farthest from the centroid."""
    out = []
    for cloud in xyz.double():
        far = int(((cloud - cloud.mean(0)) ** 2).sum(-1).argmax())
        dist = torch.full((len(cloud),), float("inf"), dtype=torch.float64)
        picked = []
        for _ in range(npoint):
            picked.append(far)
            dist = torch.minimum(dist, ((cloud - cloud[far]) ** 2).sum(-1))
            far = int(dist.argmax())
        out.append(picked)
    return torch.tensor(out)


def test_fps_matches_reference_including_padded_sizes() -> None:
    g = torch.Generator().manual_seed(3)
    for n, s in [(200, 40), (100, 100), (64, 10)]:  # 200 and 100 are not multiples of the block
        xyz = torch.rand(3, n, 3, generator=g)
        idx = farthest_point_sample(xyz, s)
        assert idx.shape == (3, s) and idx.dtype == torch.long
        assert torch.equal(idx, _fps_reference(xyz, s))
        assert all(len(set(row.tolist())) == s for row in idx)  # no point twice


def test_square_distance_and_ball_query_match_brute_force() -> None:
    g = torch.Generator().manual_seed(4)
    xyz = torch.rand(2, 300, 3, generator=g)
    centres = xyz[:, :20]
    d2 = square_distance(centres, xyz)
    ref = ((centres.unsqueeze(2) - xyz.unsqueeze(1)) ** 2).sum(-1)
    assert torch.allclose(d2, ref, atol=1e-6)
    radius, k = 0.2, 16
    idx = ball_query(xyz, centres, radius, k)
    assert idx.shape == (2, 20, k)
    for b in range(2):
        for s in range(20):
            inside = (ref[b, s] <= radius ** 2).nonzero().flatten()
            want = inside[ref[b, s, inside].argsort()[:k]]  # the nearest k inside the ball
            got = set(idx[b, s].tolist())
            assert set(want.tolist()) == got
            if len(inside) < k:  # the empty slots repeat the nearest point: the centre itself
                assert idx[b, s].tolist().count(s) == k - len(inside) + 1


def test_ball_query_chunks_give_the_same_answer() -> None:
    xyz = torch.rand(5, 128, 3)
    centres = gather_points(xyz, farthest_point_sample(xyz, 16))
    full = ball_query(xyz, centres, 0.3, 8)
    chunked = ball_query(xyz, centres, 0.3, 8, max_elems=16 * 128)  # one cloud per chunk
    assert torch.equal(full, chunked)


def test_permutation_invariance() -> None:
    enc = PointNet2Encoder(cpu_config().pointnet2).eval()
    pts = torch.randn(2, 1024, 3) * 10
    perm = torch.randperm(1024)
    with torch.no_grad():
        a = enc(pts, generator=torch.Generator().manual_seed(0))
        b = enc(pts[:, perm], generator=torch.Generator().manual_seed(0))
    assert (a - b).abs().max() < 1e-5
    # the same holds with the sampling seed the encoder uses on its own in eval mode
    with torch.no_grad():
        assert (enc(pts) - enc(pts[:, perm])).abs().max() < 1e-5


def test_other_point_counts() -> None:
    enc = PointNet2Encoder(cpu_config().pointnet2).eval()
    with torch.no_grad():
        for n in (3000, 6000, 500):
            out = enc(torch.randn(2, n, 3) * 10)
            assert out.shape == (2, 128) and torch.isfinite(out).all()
        # eval-mode resampling is seeded: the same cloud gives the same feature
        pts = torch.randn(1, 6000, 3)
        assert torch.equal(enc(pts), enc(pts))
    enc.train()
    out = enc(torch.randn(4, 3000, 3))
    assert out.shape == (4, 128)


def test_normalisation_modes() -> None:
    pts = torch.randn(2, 256, 3) * 20
    unit = PointNet2Encoder(tiny_pointnet2(normalize="unit_sphere")).eval()
    with torch.no_grad():
        # unit_sphere: shifting and scaling the whole cloud does not change the feature
        assert torch.allclose(unit(pts), unit(pts * 3 + 5), atol=1e-4)
        ego = PointNet2Encoder(tiny_pointnet2(normalize="ego")).eval()
        assert not torch.allclose(ego(pts), ego(pts + 5), atol=1e-3)


def test_max_pool_gives_the_gradients_of_amax(monkeypatch) -> None:
    """The cheaper max-with-indices pooling is the same maths: the same parameter gradients as
    amax, on clouds with repeated points (ball-query padding) where the ties are."""
    from policies.encoders import pointnet2

    g = torch.Generator().manual_seed(5)
    cloud = torch.randn(4, 96, 3, generator=g) * 5
    cloud[:, 48:] = cloud[:, :48]  # every point twice

    def grads() -> dict[str, torch.Tensor]:
        torch.manual_seed(0)
        enc = PointNet2Encoder(tiny_pointnet2()).train()
        enc(cloud).square().sum().backward()
        return {n: p.grad.clone() for n, p in enc.named_parameters() if p.grad is not None}

    fast = grads()
    monkeypatch.setattr(pointnet2, "max_pool", lambda x, dim: x.amax(dim=dim))
    reference = grads()
    assert fast.keys() == reference.keys() and fast
    for name in fast:  # within float32 summation-order noise of each tensor's scale
        err = (fast[name] - reference[name]).abs().max() / reference[name].abs().max()
        assert err < 1e-4, (name, float(err))


def test_stored_geometry_gives_the_same_features_and_gradients() -> None:
    g = torch.Generator().manual_seed(7)
    cloud = torch.randn(4, 256, 3, generator=g) * 8
    enc = PointNet2Encoder(tiny_pointnet2()).train()
    assert enc.geometry_width(256) == 32 * 17 + 8 * 9 and enc.geometry_width(300) is None
    geometry = enc.geometry(cloud)
    assert geometry.shape == (4, enc.geometry_width(256)) and geometry.dtype == torch.int16
    # one cloud at a time gives the rows of the batch (a replay computes them one step at a time)
    assert torch.equal(torch.cat([enc.geometry(c.unsqueeze(0)) for c in cloud]), geometry)
    grads = []
    for geo in (None, geometry):
        enc.zero_grad()
        out = enc(cloud, geometry=geo)
        out.square().sum().backward()
        grads.append((out.detach(), [p.grad.clone() for p in enc.parameters()]))
    torch.testing.assert_close(grads[0][0], grads[1][0], rtol=0, atol=0)
    for a, b in zip(grads[0][1], grads[1][1]):
        torch.testing.assert_close(a, b)


def test_geometry_of_resampled_or_misshapen_clouds_is_refused() -> None:
    enc = PointNet2Encoder(tiny_pointnet2()).train()
    with pytest.raises(ValueError, match="clouds of 300 points are resampled to 256"):
        enc.geometry(torch.randn(2, 300, 3))
    with pytest.raises(ValueError, match="lidar_geometry given for clouds that are resampled"):
        enc(torch.randn(2, 300, 3), geometry=torch.zeros(2, 616, dtype=torch.int16))
    with pytest.raises(ValueError, match=r"lidar_geometry: expected \(B, 616\), got shape \(2, 10\)"):
        enc(torch.randn(2, 256, 3), geometry=torch.zeros(2, 10, dtype=torch.int16))
