"""Encoders: output shapes / dtypes for both configs, input layouts, depth clipping."""
from __future__ import annotations

import pytest
import torch

from policies.configs import cpu_config, paper_config
from policies.encoders import DenseNetEncoder, PointNet2Encoder, ViTEncoder, build_encoder
from policies.encoders.inputs import prepare_depth, resample_points

from .helpers import tiny_densenet, tiny_vit


def _inputs(modality: str, cfg, b: int) -> torch.Tensor:
    if modality == "rgb":
        return torch.randint(0, 256, (b, cfg.image_size, cfg.image_size, 3), dtype=torch.uint8)
    if modality == "depth":
        return torch.rand(b, cfg.image_size, cfg.image_size) * 40
    return torch.randn(b, cfg.num_points, 3) * 10


@pytest.mark.parametrize("modality", ["rgb", "depth", "lidar"])
def test_cpu_encoders_shapes(modality) -> None:
    cfg = cpu_config().encoder(modality)
    enc = build_encoder(modality, cfg)
    out = enc(_inputs(modality, cfg, 3))
    assert out.shape == (3, cfg.out_dim) and out.dtype == torch.float32
    assert torch.isfinite(out).all()


@pytest.mark.parametrize("modality", ["rgb", "depth", "lidar"])
def test_paper_encoders_shapes(modality) -> None:
    cfg = paper_config().encoder(modality)
    enc = build_encoder(modality, cfg).eval()
    with torch.no_grad():
        out = enc(_inputs(modality, cfg, 1))
    assert out.shape == (1, cfg.out_dim) and out.dtype == torch.float32


@pytest.mark.parametrize("config", ["cpu", "paper"])
def test_training_mode_batch_of_one(config) -> None:
    """An RL actor runs single observations through the encoders in training mode."""
    cfgs = cpu_config() if config == "cpu" else paper_config()
    for modality in ("lidar",) if config == "paper" else ("rgb", "depth", "lidar"):
        cfg = cfgs.encoder(modality)
        enc = build_encoder(modality, cfg).train()
        out = enc(_inputs(modality, cfg, 1))
        out.sum().backward()
        assert out.shape == (1, cfg.out_dim)


def test_paper_vit_layout() -> None:
    enc = ViTEncoder(paper_config().vit)
    assert enc.pos_embed.shape == (1, 101, 768)  # 100 patch tokens + class token
    assert len(enc.blocks) == 10


def test_rgb_layouts_and_dtypes_agree() -> None:
    enc = ViTEncoder(tiny_vit()).eval()
    hwc = torch.randint(0, 256, (2, 32, 32, 3), dtype=torch.uint8)
    chw = hwc.permute(0, 3, 1, 2)
    as_float = hwc.float() / 255
    with torch.no_grad():
        ref = enc(hwc)
        assert torch.allclose(enc(chw), ref, atol=1e-5)
        assert torch.allclose(enc(as_float), ref, atol=1e-5)
        assert torch.allclose(enc(hwc.numpy()), ref, atol=1e-5)
        # one unbatched image works like a batch of one
        assert torch.allclose(enc(hwc[0]), ref[:1], atol=1e-5)


def test_rgb_is_resized_to_the_config_size() -> None:
    enc = ViTEncoder(tiny_vit()).eval()
    with torch.no_grad():
        out = enc(torch.randint(0, 256, (2, 80, 80, 3), dtype=torch.uint8))
    assert out.shape == (2, 64)
    with pytest.raises(ValueError, match="rgb"):
        enc(torch.zeros(2, 32, 32, 4))


def test_pool_switch_changes_output() -> None:
    torch.manual_seed(1)
    a = ViTEncoder(tiny_vit(pool="cls")).eval()
    b = ViTEncoder(tiny_vit(pool="mean")).eval()
    b.load_state_dict(a.state_dict())
    x = torch.randint(0, 256, (2, 32, 32, 3), dtype=torch.uint8)
    with torch.no_grad():
        assert not torch.allclose(a(x), b(x))


def test_depth_layouts_and_no_hit_values() -> None:
    d = torch.rand(2, 32, 32) * 20
    d[0, 0, 0] = float("inf")
    d[0, 0, 1] = float("nan")
    d[1, 5, 5] = 500.0
    x = prepare_depth(d, 32, 30.0)
    assert x.shape == (2, 1, 32, 32)
    assert x[0, 0, 0, 0] == 1.0 and x[0, 0, 0, 1] == 1.0 and x[1, 0, 5, 5] == 1.0
    assert torch.equal(prepare_depth(d.unsqueeze(1), 32, 30.0), x)
    assert torch.equal(prepare_depth(d.unsqueeze(-1).numpy(), 32, 30.0), x)
    enc = DenseNetEncoder(tiny_densenet()).eval()
    with torch.no_grad():
        assert torch.isfinite(enc(d)).all()


def test_resample_subsets_and_repeats() -> None:
    pts = torch.arange(2 * 10 * 3, dtype=torch.float32).view(2, 10, 3)
    sub = resample_points(pts, 6, torch.Generator().manual_seed(0))
    assert sub.shape == (2, 6, 3)
    for b in range(2):  # a subset without repeats
        rows = {tuple(r.tolist()) for r in sub[b]}
        assert len(rows) == 6 and rows <= {tuple(r.tolist()) for r in pts[b]}
    up = resample_points(pts, 25, torch.Generator().manual_seed(0))
    assert up.shape == (2, 25, 3)
    for b in range(2):  # every original point kept, the rest repeats
        assert {tuple(r.tolist()) for r in up[b]} == {tuple(r.tolist()) for r in pts[b]}


def test_lidar_extra_columns_are_ignored() -> None:
    from .helpers import tiny_pointnet2
    enc = PointNet2Encoder(tiny_pointnet2()).eval()
    xyz = torch.randn(2, 256, 3)
    with torch.no_grad():
        a = enc(xyz)
        b = enc(torch.cat([xyz, torch.rand(2, 256, 1)], -1))
    assert torch.equal(a, b)
