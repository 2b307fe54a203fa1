"""Validated configs for the fusion model and its encoders.

Two named configs: ``paper`` (sizes of the paper, section 3.1: 320x320 RGB with 32x32 patches,
10 ViT blocks, three dense blocks, 4096 LiDAR points) and ``cpu`` (small enough to train on two
CPU cores). Every size is a field; :func:`config_from_dict` builds a config from nested plain
data (YAML, CLI overrides) and rejects unknown keys and bad values with a ``ValueError`` that
names the dotted key.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping

from scenes.configtools import config_error, deep_update, from_dict, parse_overrides

__all__ = ["MODALITIES", "DEFAULT_MODALITIES", "ENCODER_FOR", "FUSION_MODES", "ViTConfig", "DenseNetConfig",
           "SALevel", "PointNet2Config", "RadarNetConfig", "SCPConfig", "RTAConfig", "FusionConfig", "paper_config",
           "cpu_config", "NAMED_CONFIGS", "get_config", "config_from_dict", "parse_overrides"]

#: every modality a fusion model can take; the default model fuses the paper's three
MODALITIES = ("rgb", "depth", "lidar", "radar")
DEFAULT_MODALITIES = ("rgb", "depth", "lidar")
#: which encoder config a modality needs (field name of :class:`FusionConfig`)
ENCODER_FOR = {"rgb": "vit", "depth": "densenet", "lidar": "pointnet2", "radar": "radarnet"}
FUSION_MODES = ("baseline", "scp", "rta", "full")


def _fail(key: str, msg: str) -> None:
    raise config_error(key, msg)


def _positive(key: str, value: float) -> None:
    if value <= 0:
        _fail(key, f"must be > 0, got {value!r}")


def _choice(key: str, value: str, options: tuple[str, ...]) -> None:
    if value not in options:
        _fail(key, f"must be one of {options}, got {value!r}")


@dataclass(frozen=True)
class ViTConfig:
    """Vision Transformer for RGB (paper 3.1.1). Input is resized to ``image_size``."""

    image_size: int = 320
    patch_size: int = 32
    embed_dim: int = 768
    depth: int = 10
    num_heads: int = 12
    mlp_ratio: float = 4.0
    dropout: float = 0.2
    activation: str = "relu"
    pool: str = "cls"  # "cls": class token, "mean": mean of all tokens
    out_dim: int = 512
    mean: tuple[float, ...] = (0.485, 0.456, 0.406)
    std: tuple[float, ...] = (0.229, 0.224, 0.225)
    weights: str | None = None  # encoder weights written by drivesim-pretrain

    def validate(self, p: str = "vit") -> None:
        for name in ("image_size", "patch_size", "embed_dim", "depth", "num_heads", "out_dim"):
            _positive(f"{p}.{name}", getattr(self, name))
        _positive(f"{p}.mlp_ratio", self.mlp_ratio)
        if self.image_size % self.patch_size:
            _fail(f"{p}.patch_size", f"{self.patch_size} does not divide image_size {self.image_size}")
        if self.embed_dim % self.num_heads:
            _fail(f"{p}.num_heads", f"{self.num_heads} does not divide embed_dim {self.embed_dim}")
        if not 0.0 <= self.dropout < 1.0:
            _fail(f"{p}.dropout", f"must be in [0, 1), got {self.dropout!r}")
        _choice(f"{p}.activation", self.activation, ("relu", "gelu"))
        _choice(f"{p}.pool", self.pool, ("cls", "mean"))
        if len(self.mean) != 3 or len(self.std) != 3:
            _fail(f"{p}.mean", "mean and std need 3 values (R, G, B)")
        if any(s <= 0 for s in self.std):
            _fail(f"{p}.std", f"must be > 0, got {self.std!r}")

    @property
    def num_tokens(self) -> int:
        return (self.image_size // self.patch_size) ** 2


@dataclass(frozen=True)
class DenseNetConfig:
    """DenseNet for depth images (paper 3.1.2): conv stem, dense blocks with transitions, FC."""

    image_size: int = 320
    max_depth: float = 50.0  # metres; larger / non-finite depths are clipped to it
    stem_channels: int = 64
    stem_kernel: int = 7
    stem_stride: int = 2
    stem_pool: bool = True  # 3x3 stride-2 max pool after the stem conv
    growth_rate: int = 32
    block_layers: tuple[int, ...] = (6, 12, 24)
    bn_size: int = 4  # bottleneck width = bn_size * growth_rate
    compression: float = 0.5  # channel factor of each transition layer
    out_dim: int = 512
    weights: str | None = None
    in_channels: int = 1  # depth frames per input (a stacked depth sensor gives several)
    # with several frames: feed the newest frame and its change from each older one, in units
    # of difference_scale_m and clipped to [-1, 1], instead of the raw frames (a 1 m change is
    # 2 % of a 50 m input range; as a difference it is half the input range)
    frame_difference: bool = False
    difference_scale_m: float = 2.0

    def validate(self, p: str = "densenet") -> None:
        for name in ("image_size", "max_depth", "in_channels", "difference_scale_m", "stem_channels", "stem_kernel",
                     "stem_stride", "growth_rate", "bn_size", "out_dim"):
            _positive(f"{p}.{name}", getattr(self, name))
        if not self.block_layers or any(n <= 0 for n in self.block_layers):
            _fail(f"{p}.block_layers", f"need >= 1 block of >= 1 layer, got {self.block_layers!r}")
        if not 0.0 < self.compression <= 1.0:
            _fail(f"{p}.compression", f"must be in (0, 1], got {self.compression!r}")
        if self.image_size < self.downsampling:
            _fail(f"{p}.image_size", f"{self.image_size} px is smaller than the network's "
                  f"total down-sampling x{self.downsampling}")

    @property
    def downsampling(self) -> int:
        return self.stem_stride * (2 if self.stem_pool else 1) * 2 ** (len(self.block_layers) - 1)


@dataclass(frozen=True)
class SALevel:
    """One PointNet++ set-abstraction level."""

    npoint: int  # centroids kept by farthest point sampling
    radius: float  # ball-query radius (in normalised units)
    nsample: int  # group size
    mlp: tuple[int, ...]  # shared MLP widths


@dataclass(frozen=True)
class PointNet2Config:
    """PointNet++ for LiDAR (paper 3.1.3): SA levels, a global level, an MLP to ``out_dim``."""

    num_points: int = 4096
    levels: tuple[SALevel, ...] = (
        SALevel(512, 0.2, 32, (64, 64, 128)),
        SALevel(128, 0.4, 64, (128, 128, 256)),
    )
    global_mlp: tuple[int, ...] = (256, 512, 1024)
    head: tuple[int, ...] = (512,)
    dropout: float = 0.2
    # "unit_sphere": centre on the centroid and scale into the unit ball (the paper's "centre
    # point normalisation", and what ModelNet pre-training expects); "ego": keep the ego origin
    # and divide by range_m.
    normalize: str = "unit_sphere"
    range_m: float = 50.0
    sample_seed: int = 0  # resampling seed used in eval mode, so evaluation is deterministic
    out_dim: int = 512
    weights: str | None = None

    def validate(self, p: str = "pointnet2") -> None:
        for name in ("num_points", "range_m", "out_dim"):
            _positive(f"{p}.{name}", getattr(self, name))
        if not self.levels:
            _fail(f"{p}.levels", "need at least one set-abstraction level")
        n_in = self.num_points
        for i, lv in enumerate(self.levels):
            key = f"{p}.levels[{i}]"
            _positive(f"{key}.npoint", lv.npoint)
            _positive(f"{key}.radius", lv.radius)
            _positive(f"{key}.nsample", lv.nsample)
            if lv.npoint > n_in:
                _fail(f"{key}.npoint", f"{lv.npoint} exceeds the {n_in} points entering this level")
            if lv.nsample > n_in:
                _fail(f"{key}.nsample", f"{lv.nsample} exceeds the {n_in} points entering this level")
            if not lv.mlp or any(w <= 0 for w in lv.mlp):
                _fail(f"{key}.mlp", f"need positive widths, got {lv.mlp!r}")
            n_in = lv.npoint
        for name in ("global_mlp", "head"):
            widths = getattr(self, name)
            if any(w <= 0 for w in widths) or (name == "global_mlp" and not widths):
                _fail(f"{p}.{name}", f"need positive widths, got {widths!r}")
        if not 0.0 <= self.dropout < 1.0:
            _fail(f"{p}.dropout", f"must be in [0, 1), got {self.dropout!r}")
        _choice(f"{p}.normalize", self.normalize, ("unit_sphere", "ego"))


@dataclass(frozen=True)
class RadarNetConfig:
    """PointNet over radar detections: a shared MLP per detection, max + mean pool, a linear map.
    A detection enters as its range, its lateral offset and height in the sensor frame, its
    radial velocity (each divided by its scale) and its azimuth and altitude (rad): the offset
    in metres is what tells a car in the ego's lane from the roadside at any range."""

    point_mlp: tuple[int, ...] = (64, 128)
    range_scale: float = 50.0  # m
    lateral_scale: float = 4.0  # m
    height_scale: float = 2.0  # m
    velocity_scale: float = 10.0  # m/s
    out_dim: int = 128
    weights: str | None = None

    def validate(self, p: str = "radarnet") -> None:
        for name in ("range_scale", "lateral_scale", "height_scale", "velocity_scale", "out_dim"):
            _positive(f"{p}.{name}", getattr(self, name))
        if not self.point_mlp or any(w <= 0 for w in self.point_mlp):
            _fail(f"{p}.point_mlp", f"need positive widths, got {self.point_mlp!r}")


@dataclass(frozen=True)
class SCPConfig:
    """Sparse Channel Pooling (eq. 1-5): keep the top-k of each modality's C channels."""

    k: int = 256

    def validate(self, p: str = "scp") -> None:
        _positive(f"{p}.k", self.k)


@dataclass(frozen=True)
class RTAConfig:
    """Residual Triplet-Attention (eq. 6-11)."""

    dim: int = 512  # C of the projections varsigma, tau, gamma
    residual: str = "subtract"  # paper eq. 10: f_bar = A - f ; "add": A + f

    def validate(self, p: str = "rta") -> None:
        _positive(f"{p}.dim", self.dim)
        _choice(f"{p}.residual", self.residual, ("subtract", "add"))


@dataclass(frozen=True)
class FusionConfig:
    """The whole fusion model: which modalities, which ablation, and each part's sizes.

    ``fusion``: "baseline" (concat raw features), "scp" (+SCP), "rta" (+RTA), "full" (SCP then
    RTA). Any non-empty subset of :data:`MODALITIES` is allowed (("rgb",) is the paper's RL
    baseline); ``radar`` (the radar's detections) is off unless listed.
    """

    modalities: tuple[str, ...] = DEFAULT_MODALITIES
    fusion: str = "full"
    vit: ViTConfig | None = field(default_factory=ViTConfig)
    densenet: DenseNetConfig | None = field(default_factory=DenseNetConfig)
    pointnet2: PointNet2Config | None = field(default_factory=PointNet2Config)
    radarnet: RadarNetConfig | None = field(default_factory=RadarNetConfig)
    scp: SCPConfig = field(default_factory=SCPConfig)
    rta: RTAConfig = field(default_factory=RTAConfig)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        if not self.modalities:
            _fail("modalities", "need at least one of " + ", ".join(MODALITIES))
        for m in self.modalities:
            _choice("modalities", m, MODALITIES)
        if len(set(self.modalities)) != len(self.modalities):
            _fail("modalities", f"duplicate entries in {self.modalities!r}")
        _choice("fusion", self.fusion, FUSION_MODES)
        for m in self.modalities:
            enc = getattr(self, ENCODER_FOR[m])
            if enc is None:
                _fail(ENCODER_FOR[m], f"modality {m!r} is on but has no encoder config")
            enc.validate(ENCODER_FOR[m])
        self.scp.validate()
        self.rta.validate()
        if self.use_scp:
            for m in self.modalities:
                c = self.encoder(m).out_dim
                if self.scp.k > c:
                    _fail("scp.k", f"{self.scp.k} exceeds {ENCODER_FOR[m]}.out_dim = {c}")

    @property
    def use_scp(self) -> bool:
        return self.fusion in ("scp", "full")

    @property
    def use_rta(self) -> bool:
        return self.fusion in ("rta", "full")

    def encoder(self, modality: str) -> ViTConfig | DenseNetConfig | PointNet2Config | RadarNetConfig:
        return getattr(self, ENCODER_FOR[modality])

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


# ---------------------------------------------------------------------------------------------
# named configs


def paper_config() -> FusionConfig:
    """Sizes of the paper (3.1, Tables 2-3): 320 px RGB in 32 px patches (100 tokens), 10 ViT
    blocks, dropout 0.2, ReLU; three dense blocks; 4096 points. What the paper leaves open
    follows common choices: ViT-B width (768, 12 heads), DenseNet-121's growth 32 and its first
    three blocks (6, 12, 24), the PointNet++ SSG classification levels, C = 512, k = C / 2."""
    return FusionConfig()


def cpu_config() -> FusionConfig:
    """Small enough to train on two CPU cores: 96 px images, 3 ViT blocks, 2-layer dense
    blocks, 1024 points, C = 128 (its cost: ``drivesim-bench model``)."""
    return FusionConfig(
        vit=ViTConfig(image_size=96, patch_size=16, embed_dim=96, depth=3, num_heads=3,
                      mlp_ratio=2.0, dropout=0.0, activation="gelu", out_dim=128),
        # stride-4 stem without max pool: the CPU max-pool kernel is slow at this size
        densenet=DenseNetConfig(image_size=96, max_depth=50.0, stem_channels=16, stem_kernel=5,
                                stem_stride=4, stem_pool=False, growth_rate=8,
                                block_layers=(2, 2, 2), bn_size=2, compression=0.5, out_dim=128),
        pointnet2=PointNet2Config(
            num_points=1024,
            levels=(SALevel(64, 0.3, 16, (16, 32)), SALevel(16, 0.6, 16, (64, 128))),
            global_mlp=(128, 256), head=(), dropout=0.0, out_dim=128),
        scp=SCPConfig(k=64),
        rta=RTAConfig(dim=128),
    )


NAMED_CONFIGS = {"paper": paper_config, "cpu": cpu_config}


def get_config(name: str, overrides: Mapping[str, Any] | None = None) -> FusionConfig:
    """A named config, optionally with nested ``overrides`` (same layout as ``to_dict``)."""
    if name not in NAMED_CONFIGS:
        _fail("config", f"unknown config {name!r}; known: {sorted(NAMED_CONFIGS)}")
    cfg = NAMED_CONFIGS[name]()
    if overrides:
        cfg = config_from_dict(deep_update(cfg.to_dict(), overrides))
    return cfg


# ---------------------------------------------------------------------------------------------
# building configs from plain data, with the offending key named on error


def config_from_dict(data: Mapping[str, Any]) -> FusionConfig:
    """Build (and validate: :class:`FusionConfig` checks itself on construction) a fusion config
    from nested plain data."""
    return from_dict(FusionConfig, data, "", validate=False)
