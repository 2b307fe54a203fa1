"""The fusion model inside rsl_rl's PPO: an ``MLPModel`` whose latent is the fused feature.

rsl_rl's ``OnPolicyRunner`` builds its actor and critic as ``class_name(obs, obs_groups, obs_set,
output_dim, **cfg)``; :class:`FusionMLPModel` keeps that signature and rsl_rl's MLP head and
output distribution, and replaces the flat concatenation of 1-D groups by
:class:`policies.rl.networks.ObservationEncoder` (fusion of rgb/depth/lidar + the state vector).
Use ``"class_name": "policies.rl.ppo_models:FusionMLPModel"`` in the ``actor``/``critic`` sections.
"""
from __future__ import annotations

from typing import Any, Mapping

import torch
from rsl_rl.models import MLPModel
from tensordict import TensorDict

from policies.rl.config import require
from policies.rl.networks import ObservationEncoder, obs_spec


class FusionMLPModel(MLPModel):
    """rsl_rl ``MLPModel`` over [fusion(rgb, depth, lidar), state]; the obs set lists the groups it reads."""

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 fusion: Any = "cpu", fusion_overrides: Mapping[str, Any] | None = None, latent_dim: int = 64,
                 hidden_dims: tuple[int, ...] | list[int] = (256, 256), activation: str = "elu",
                 obs_normalization: bool = False, distribution_cfg: dict | None = None) -> None:
        require(not obs_normalization, f"{obs_set}.obs_normalization",
                "not supported over images; the fusion encoders normalise their inputs")
        # read by _get_obs_dim, which MLPModel.__init__ calls before the MLP head is sized
        self.__dict__["_encoder_args"] = (fusion, fusion_overrides, latent_dim)
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims, activation, False, distribution_cfg)

    def _get_obs_dim(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str) -> tuple[list[str], int]:
        groups = list(obs_groups[obs_set])
        fusion, overrides, latent_dim = self.__dict__.pop("_encoder_args")
        spec = obs_spec({g: obs[g] for g in groups})
        self.encoder = ObservationEncoder(spec, fusion, overrides, latent_dim, "state" if "state" in groups else None)
        return groups, self.encoder.out_dim

    def get_latent(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: Any = None) -> torch.Tensor:
        return self.encoder(obs)

    def update_normalization(self, obs: TensorDict) -> None:
        """No running normalisation (see ``obs_normalization``)."""
