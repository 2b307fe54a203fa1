"""The fusion model: feature sizes per ablation, gradients, paper forward pass, weight loading."""
from __future__ import annotations

import pytest
import torch

from policies.configs import FusionConfig, SCPConfig, RTAConfig, cpu_config, get_config
from policies.encoders import build_encoder
from policies.encoders.weights import save_encoder
from policies.fusion import FusionModel

from .helpers import tiny_densenet, tiny_pointnet2, tiny_vit


def tiny_cfg(**kw) -> FusionConfig:
    base = dict(vit=tiny_vit(), densenet=tiny_densenet(), pointnet2=tiny_pointnet2(),
                scp=SCPConfig(k=16), rta=RTAConfig(dim=24))
    return FusionConfig(**{**base, **kw})


def env_obs(b: int = 2, image: int = 48, points: int = 300) -> dict[str, torch.Tensor]:
    """What an env would hand over: uint8 HWC RGB, depth in metres, xyz points."""
    return {"rgb": torch.randint(0, 256, (b, image, image, 3), dtype=torch.uint8),
            "depth": torch.rand(b, image, image) * 40,
            "lidar": torch.randn(b, points, 3) * 10,
            "state": torch.zeros(b, 5)}  # extra keys are ignored


@pytest.mark.parametrize("fusion, modalities, dim", [
    ("baseline", ("rgb", "depth", "lidar"), 64 * 3),
    ("scp", ("rgb", "depth", "lidar"), 64 * 3),
    ("rta", ("rgb", "depth", "lidar"), 24 * 3),
    ("full", ("rgb", "depth", "lidar"), 24 * 3),
    ("baseline", ("rgb",), 64),
    ("full", ("rgb", "lidar"), 48),
])
def test_feature_dim_per_ablation(fusion, modalities, dim) -> None:
    model = FusionModel(tiny_cfg(fusion=fusion, modalities=modalities))
    out = model(env_obs())
    assert model.feature_dim == dim and out.shape == (2, dim) and out.dtype == torch.float32
    assert (model.scp is not None) == (fusion in ("scp", "full"))
    assert (model.rta is not None) == (fusion in ("rta", "full"))
    assert set(model.encoders) == set(modalities)


def test_baseline_is_concat_of_raw_features() -> None:
    model = FusionModel(tiny_cfg(fusion="baseline")).eval()
    obs = env_obs()
    with torch.no_grad():
        feats = model.encode(obs)
        assert torch.equal(model(obs), torch.cat([feats[m] for m in ("rgb", "depth", "lidar")], -1))


def test_scp_mode_zeroes_all_but_k_per_modality() -> None:
    model = FusionModel(tiny_cfg(fusion="scp")).eval()
    with torch.no_grad():
        out = model(env_obs()).view(2, 3, 64)
    assert ((out != 0).sum(-1) == 16).all()


@pytest.mark.parametrize("name", ["cpu", "paper"])
def test_named_configs_forward(name) -> None:
    model = FusionModel.from_config(name).eval()
    b = 1 if name == "paper" else 2
    with torch.no_grad():
        out = model(env_obs(b, image=320, points=4096))
    assert out.shape == (b, model.feature_dim) and torch.isfinite(out).all()
    assert model.feature_dim == {"cpu": 3 * 128, "paper": 3 * 512}[name]


def test_gradients_reach_every_encoder() -> None:
    model = FusionModel(cpu_config())
    out = model(env_obs(3, image=96, points=1024))
    out.pow(2).mean().backward()
    first = {"rgb": model.encoders["rgb"].patch_embed.weight,
             "depth": model.encoders["depth"].stem[0].weight,
             "lidar": model.encoders["lidar"].levels[0].mlp.net[0].weight}
    for m, w in first.items():  # the earliest layer of each encoder
        assert w.grad is not None and w.grad.abs().sum() > 0, m
    for m in model.modalities:
        assert model.scp[m].alpha.weight.grad.abs().sum() > 0
    assert all(p.grad.abs().sum() > 0 for p in model.rta.parameters())


def test_from_config_accepts_dicts_and_rejects_missing_inputs() -> None:
    model = FusionModel.from_config({"modalities": ["rgb"], "fusion": "baseline",
                                     "vit": {"image_size": 32, "patch_size": 8, "embed_dim": 32,
                                             "depth": 1, "num_heads": 2, "out_dim": 16}})
    assert model.feature_dim == 16
    with pytest.raises(KeyError, match="rgb"):
        model({"depth": torch.zeros(1, 8, 8)})


def test_pretrained_weights_load_by_name(tmp_path) -> None:
    enc = build_encoder("lidar", tiny_pointnet2())
    with torch.no_grad():
        for p in enc.parameters():
            p.add_(1.0)
    path = save_encoder(enc, tmp_path / "lidar_pointnet2.pt")
    model = FusionModel(tiny_cfg())
    model.load_encoder_weights(path)  # modality read from the file
    for k, v in enc.state_dict().items():
        assert torch.equal(model.encoders["lidar"].state_dict()[k], v)
    # the same through the config key
    cfg = tiny_cfg(pointnet2=tiny_pointnet2(weights=str(path)))
    model2 = FusionModel(cfg)
    assert torch.equal(model2.encoders["lidar"].head[-1].weight, enc.head[-1].weight)


def test_wrong_or_corrupt_weights_are_rejected(tmp_path) -> None:
    path = save_encoder(build_encoder("rgb", tiny_vit()), tmp_path / "rgb.pt")
    model = FusionModel(tiny_cfg())
    with pytest.raises(ValueError, match="holds a rgb/vit encoder"):
        model.load_encoder_weights(path, "lidar")
    bigger = FusionModel(tiny_cfg(vit=tiny_vit(embed_dim=32)))
    with pytest.raises(ValueError, match="do not fit"):
        bigger.load_encoder_weights(path)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="bad.pt"):
        model.load_encoder_weights(bad)
    only_rgb = FusionModel(tiny_cfg(modalities=("rgb",)))
    lidar_path = save_encoder(build_encoder("lidar", tiny_pointnet2()), tmp_path / "l.pt")
    with pytest.raises(ValueError, match="not in this model"):
        only_rgb.load_encoder_weights(lidar_path)
