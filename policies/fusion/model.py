"""The multi-sensor fusion model: encoders -> SCP per modality -> RTA -> F (paper 3.1)."""
from __future__ import annotations

import os
from typing import Any, Mapping

import torch
import torch.nn as nn

from policies.configs import FusionConfig, config_from_dict, get_config
from policies.encoders import build_encoder
from policies.encoders.pointnet2 import GEOMETRY_DTYPE, GEOMETRY_KEY
from policies.encoders.weights import load_encoder_weights, read_encoder_file
from policies.fusion.rta import ResidualTripletAttention
from policies.fusion.scp import SparseChannelPooling


class FusionModel(nn.Module):
    """Observation dict -> fused feature ``F`` of shape ``(B, feature_dim)``.

    ``forward(obs)`` takes a mapping with one entry per configured modality (extra keys are
    ignored, so a full env observation can be passed):

    - ``"rgb"``: ``(B, H, W, 3)`` channels-last (as the env gives it) or ``(B, 3, H, W)``,
      ``uint8`` or float in [0, 1]; resized to ``vit.image_size`` and normalised inside.
    - ``"depth"``: ``(B, H, W)`` or ``(B, 1, H, W)`` float metres (inf / NaN = no hit).
    - ``"lidar"``: ``(B, N, 3+)`` float, any N (resampled to ``pointnet2.num_points``).
    - ``"radar"``: ``(B, N, 4)`` detections (range, azimuth, altitude, radial velocity), zero rows empty.
    - ``"lidar_geometry"`` (optional): the clouds' sampling and grouping from :meth:`precompute`.

    ``feature_dim``: ``len(modalities) * rta.dim`` with RTA ("rta", "full"), otherwise the sum
    of the encoders' ``out_dim`` (SCP keeps all C positions and zeroes the dropped ones).
    """

    def __init__(self, cfg: FusionConfig) -> None:
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        self.modalities = tuple(cfg.modalities)
        self.encoders = nn.ModuleDict({m: build_encoder(m, cfg.encoder(m)) for m in self.modalities})
        dims = [self.encoders[m].out_dim for m in self.modalities]
        self.scp = nn.ModuleDict(
            {m: SparseChannelPooling(d, cfg.scp.k) for m, d in zip(self.modalities, dims)}
        ) if cfg.use_scp else None
        self.rta = ResidualTripletAttention(dims, cfg.rta.dim, cfg.rta.residual) if cfg.use_rta else None
        self.feature_dim = self.rta.out_dim if self.rta is not None else sum(dims)
        for m in self.modalities:
            path = cfg.encoder(m).weights
            if path:
                self.load_encoder_weights(path, m)

    @classmethod
    def from_config(cls, cfg: FusionConfig | Mapping[str, Any] | str) -> "FusionModel":
        """From a :class:`FusionConfig`, a nested dict, or a named config ("paper", "cpu")."""
        if isinstance(cfg, str):
            cfg = get_config(cfg)
        elif not isinstance(cfg, FusionConfig):
            cfg = config_from_dict(cfg)
        return cls(cfg)

    def load_encoder_weights(self, path: str | os.PathLike, modality: str | None = None) -> None:
        """Load pre-trained encoder weights; the modality is read from the file if not given."""
        if modality is None:
            modality = read_encoder_file(path)["modality"]
        if modality not in self.encoders:
            raise ValueError(f"{path}: modality {modality!r} is not in this model's {self.modalities}")
        load_encoder_weights(self.encoders[modality], path)

    def precomputable(self, spec: Mapping[str, tuple[tuple[int, ...], torch.dtype]]
                      ) -> dict[str, tuple[tuple[int, ...], torch.dtype]]:
        """The weight-independent inputs that :meth:`precompute` can derive from observations of
        ``spec`` (group -> (per-env shape, dtype)): today the LiDAR clouds' sampling and grouping
        when the clouds are not resampled. A replay stores them so that updates skip that work."""
        width = self._geometry_width(spec["lidar"][0][0]) if "lidar" in spec else None
        return {GEOMETRY_KEY: ((width,), GEOMETRY_DTYPE)} if width is not None else {}

    @torch.no_grad()
    def precompute(self, obs: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        """The groups of :meth:`precomputable` for a batch of observations."""
        if "lidar" not in obs or self._geometry_width(obs["lidar"].shape[-2]) is None:
            return {}
        return {GEOMETRY_KEY: self.encoders["lidar"].geometry(obs["lidar"])}

    def _geometry_width(self, cloud_points: int) -> int | None:
        return self.encoders["lidar"].geometry_width(cloud_points) if "lidar" in self.encoders else None

    def encode(self, obs: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        """Raw per-modality features ``{modality: (B, C_m)}``."""
        missing = [m for m in self.modalities if m not in obs]
        if missing:
            raise KeyError(f"observation lacks {missing}; got keys {sorted(obs)}")
        feats = {m: self.encoders[m](obs[m]) for m in self.modalities if m != "lidar"}
        if "lidar" in self.encoders:
            geometry = obs[GEOMETRY_KEY] if GEOMETRY_KEY in obs else None
            feats["lidar"] = self.encoders["lidar"](obs["lidar"], geometry=geometry)
        return feats

    def forward(self, obs: Mapping[str, Any]) -> torch.Tensor:
        feats = self.encode(obs)
        sizes = {f.shape[0] for f in feats.values()}
        if len(sizes) != 1:
            raise ValueError(f"modalities disagree on batch size: { {m: f.shape[0] for m, f in feats.items()} }")
        fs = [feats[m] for m in self.modalities]
        if self.scp is not None:
            fs = [self.scp[m](f) for m, f in zip(self.modalities, fs)]
        if self.rta is not None:
            return self.rta(fs)
        return torch.cat(fs, dim=-1)
