"""Config validation: named configs build, bad input is rejected with the key named."""
from __future__ import annotations

import pytest

from policies.configs import (FusionConfig, SCPConfig, config_from_dict, cpu_config, get_config,
                              paper_config, parse_overrides)


def test_named_configs_have_the_documented_sizes() -> None:
    p = paper_config()
    assert (p.vit.image_size, p.vit.patch_size, p.vit.depth, p.vit.num_tokens) == (320, 32, 10, 100)
    assert len(p.densenet.block_layers) == 3
    assert p.pointnet2.num_points == 4096
    c = cpu_config()
    assert 96 <= c.vit.image_size <= 128 and c.pointnet2.num_points == 1024
    assert get_config("cpu") == c and get_config("paper") == p


def test_round_trip_through_plain_data() -> None:
    for cfg in (paper_config(), cpu_config()):
        assert config_from_dict(cfg.to_dict()) == cfg


def test_overrides_apply_nested_values() -> None:
    cfg = get_config("cpu", parse_overrides(["vit.depth=5", "modalities=[rgb]", "fusion=baseline"]))
    assert cfg.vit.depth == 5 and cfg.modalities == ("rgb",) and cfg.fusion == "baseline"


@pytest.mark.parametrize("data, key", [
    ({"vit": {"depht": 3}}, "vit.depht"),
    ({"bogus": 1}, "bogus"),
    ({"pointnet2": {"levels": [{"npoint": 8, "radius": 0.2, "nsample": 4, "mlp": [8], "x": 1}]}},
     "pointnet2.levels[0].x"),
])
def test_unknown_key_is_named(data, key) -> None:
    with pytest.raises(ValueError, match=key.replace("[", r"\[").replace("]", r"\]")):
        config_from_dict(data)


@pytest.mark.parametrize("data, key", [
    ({"vit": {"depth": "ten"}}, "vit.depth"),
    ({"vit": {"depth": 0}}, "vit.depth"),
    ({"vit": {"dropout": 1.5}}, "vit.dropout"),
    ({"vit": {"pool": "max"}}, "vit.pool"),
    ({"densenet": {"max_depth": float("nan")}}, "densenet.max_depth"),
    ({"densenet": {"stem_pool": "yes"}}, "densenet.stem_pool"),
    ({"fusion": "everything"}, "fusion"),
    ({"modalities": ["rgb", "sonar"]}, "modalities"),
    ({"modalities": []}, "modalities"),
    ({"rta": {"residual": "multiply"}}, "rta.residual"),
    ({"pointnet2": {"num_points": 100}}, r"pointnet2.levels\[0\].npoint"),
])
def test_bad_value_is_named(data, key) -> None:
    with pytest.raises(ValueError, match=key):
        config_from_dict(data)


def test_modality_without_encoder_config() -> None:
    with pytest.raises(ValueError, match="densenet: modality 'depth' is on but has no encoder config"):
        config_from_dict({"densenet": None})
    # switched off, the missing encoder is fine
    cfg = config_from_dict({"densenet": None, "modalities": ["rgb", "lidar"]})
    assert cfg.modalities == ("rgb", "lidar")


def test_patch_must_divide_image() -> None:
    with pytest.raises(ValueError, match="vit.patch_size: 30 does not divide image_size 320"):
        config_from_dict({"vit": {"patch_size": 30}})


def test_k_larger_than_channels() -> None:
    with pytest.raises(ValueError, match="scp.k"):
        config_from_dict({"scp": {"k": 600}})  # paper encoders give C = 512
    # without SCP the same k is not used, so it is accepted
    assert config_from_dict({"scp": {"k": 600}, "fusion": "rta"}).scp == SCPConfig(k=600)


def test_direct_construction_is_validated_too() -> None:
    with pytest.raises(ValueError, match="fusion"):
        FusionConfig(fusion="nope")
    with pytest.raises(ValueError, match="config"):
        get_config("huge")
