"""Networks of the SAC agent: observation encoder (fusion model + state), actor, twin critics.

The encoder turns an observation mapping into one vector: the fusion model's feature ``F``
(projected to ``latent_dim`` with LayerNorm + tanh, which keeps image-SAC critics stable) joined
with the ego state vector. With ``fusion=None`` it is the state-only path (e.g. Pendulum-v1).
"""
from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any, Mapping, Sequence

import torch
import torch.nn as nn
from rsl_rl.utils import resolve_nn_activation

from policies.encoders.pointnet2 import GEOMETRY_KEY
from policies.rl.config import PolicyConfig, require
from scenes.configtools import from_dict

#: observation spec: group name -> (per-env shape, dtype)
ObsSpec = dict[str, tuple[tuple[int, ...], torch.dtype]]
#: the replay group holding a frozen encoder's output instead of the observations
FEATURES = "features"


def obs_spec(obs: Mapping[str, torch.Tensor]) -> ObsSpec:
    """Per-env shapes and dtypes of a batched observation."""
    return {k: (tuple(int(s) for s in v.shape[1:]), v.dtype) for k, v in obs.items()}


def mlp(in_dim: int, hidden: list[int], out_dim: int, activation: str, layer_norm: bool = False) -> nn.Sequential:
    """Linear layers with ``activation`` between them; ``layer_norm``: a LayerNorm before each
    hidden activation (RLPD's critics: it keeps Q from growing without bound on many updates)."""
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), *([nn.LayerNorm(h)] if layer_norm else []), resolve_nn_activation(activation)]
        in_dim = h
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


def _match_depth_frames(cfg: Any, per_env_shape: tuple[int, ...]) -> Any:
    """``cfg`` (a FusionConfig) with the depth encoder taking as many input channels as the
    depth sensor stacks frames ((H, W): 1; (stack, H, W): stack); another count is refused."""
    frames = per_env_shape[0] if len(per_env_shape) == 3 else 1
    densenet = cfg.encoder("depth")
    require(densenet.in_channels in (1, frames), "policy.fusion_overrides.densenet.in_channels",
            f"is {densenet.in_channels}, but the depth observation {tuple(per_env_shape)} holds {frames} frame(s)")
    require(frames > 1 or not densenet.frame_difference, "policy.fusion_overrides.densenet.frame_difference",
            f"needs stacked depth frames (sensors.depth.stack > 1); the observation {tuple(per_env_shape)} has one")
    return dataclasses.replace(cfg, densenet=dataclasses.replace(densenet, in_channels=frames))


class ObservationEncoder(nn.Module):
    """Observation mapping -> (B, out_dim): [proj(F), state] or just the state."""

    def __init__(self, spec: ObsSpec, fusion: Any, fusion_overrides: Mapping[str, Any] | None,
                 latent_dim: int, state_key: str | None) -> None:
        super().__init__()
        self.state_key = state_key if state_key and state_key in spec else None
        state_dim = int(math.prod(spec[self.state_key][0])) if self.state_key else 0
        self.fusion = None
        self.proj = None
        fused = 0
        if fusion is not None:
            from policies.fusion.model import FusionModel
            from policies.configs import config_from_dict, get_config

            cfg = get_config(fusion, fusion_overrides) if isinstance(fusion, str) else config_from_dict(fusion)
            missing = [m for m in cfg.modalities if m not in spec]
            require(not missing, "policy.fusion", f"fusion modalities {missing} are not in the observation "
                    f"(groups: {sorted(spec)}); enable those sensors or change fusion.modalities")
            if "depth" in cfg.modalities:
                cfg = _match_depth_frames(cfg, spec["depth"][0])
            self.fusion = FusionModel(cfg)
            fused = self.fusion.feature_dim
            if latent_dim > 0:
                self.proj = nn.Sequential(nn.Linear(fused, latent_dim), nn.LayerNorm(latent_dim), nn.Tanh())
                fused = latent_dim
        require(fused + state_dim > 0, "policy.fusion", "no input: set a fusion config or provide a state group")
        self.out_dim = fused + state_dim

    @property
    def modalities(self) -> tuple[str, ...]:
        return self.fusion.modalities if self.fusion is not None else ()

    def precomputable(self, spec: ObsSpec) -> ObsSpec:
        """Groups a replay can store beside observations of ``spec`` to make encoding cheaper
        (:meth:`FusionModel.precomputable`); ``precompute(obs)`` computes them."""
        return self.fusion.precomputable(spec) if self.fusion is not None else {}

    def precompute(self, obs: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return self.fusion.precompute(obs) if self.fusion is not None else {}

    def with_precomputed(self, obs: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """``obs`` plus its :meth:`precompute` groups (what a replay stores and samples)."""
        return {**obs, **self.precompute(obs)}

    def sensor_features(self, obs: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """The fused (and projected) sensor feature, without the state vector."""
        f = self.fusion({k: obs[k] for k in (*self.fusion.modalities, GEOMETRY_KEY) if k in obs})
        return self.proj(f) if self.proj is not None else f

    def features(self, obs: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor | None, torch.Tensor]:
        """``(sensor feature or None, encoder output)`` from one pass of the fusion model."""
        parts = []
        sensor = self.sensor_features(obs) if self.fusion is not None else None
        if sensor is not None:
            parts.append(sensor)
        if self.state_key is not None:
            s = obs[self.state_key]
            parts.append(s.reshape(s.shape[0], -1).float())
        return sensor, (torch.cat(parts, dim=-1) if len(parts) > 1 else parts[0])

    def forward(self, obs: Mapping[str, torch.Tensor]) -> torch.Tensor:
        return self.features(obs)[1]


class Actor(nn.Module):
    """Tanh-squashed diagonal Gaussian over actions in [-1, 1]."""

    def __init__(self, in_dim: int, action_dim: int, hidden: list[int], activation: str,
                 log_std_min: float, log_std_max: float) -> None:
        super().__init__()
        self.net = mlp(in_dim, hidden, 2 * action_dim, activation)
        self.log_std_min, self.log_std_max = log_std_min, log_std_max

    def raw(self, h: torch.Tensor) -> torch.Tensor:
        """(B, 2A): the head's output, mean and unbounded log-std."""
        return self.net(h)

    def output_layers(self) -> list[nn.Linear]:
        """The linear layers whose outputs are the mean and log-std (one per head)."""
        return [self.net[-1]]

    def forward(self, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mu, log_std = self.raw(h).chunk(2, dim=-1)
        # smooth bound of log_std (as in SAC-AE/DrQ) instead of a hard clamp: keeps gradients
        log_std = self.log_std_min + 0.5 * (self.log_std_max - self.log_std_min) * (torch.tanh(log_std) + 1)
        return mu, log_std

    def sample(self, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reparameterised action and its log-probability (with the tanh Jacobian), (B, A), (B, 1)."""
        mu, log_std = self(h)
        std = log_std.exp()
        u = mu + std * torch.randn_like(mu)
        a = torch.tanh(u)
        logp = (-0.5 * ((u - mu) / std) ** 2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1, keepdim=True)
        # log(1 - tanh(u)^2) written stably: 2 (log 2 - u - softplus(-2u))
        logp = logp - (2 * (math.log(2.0) - u - nn.functional.softplus(-2 * u))).sum(-1, keepdim=True)
        return a, logp

    def deterministic(self, h: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self(h)[0])

    def log_prob(self, h: torch.Tensor, a: torch.Tensor, eps: float = 1e-4) -> torch.Tensor:
        """log π(a | h) of given actions in [-1, 1] (clamped inside by ``eps``), (B, 1)."""
        mu, log_std = self(h)
        a = a.clamp(-1 + eps, 1 - eps)
        u = torch.atanh(a)
        logp = (-0.5 * ((u - mu) / log_std.exp()) ** 2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1, keepdim=True)
        return logp - torch.log1p(-a.pow(2)).sum(-1, keepdim=True)


class ResidualActor(nn.Module):
    """A fixed base actor (the BC actor) plus a learned, bounded correction of its mean:
    ``μ = μ_base(h) + scale · tanh(μ_res(h))`` in the pre-tanh space, ``log σ`` from the residual
    network (Residual Policy Learning, Silver et al. 2018). The residual network starts as a copy
    of the base with its output layer zeroed, so the policy starts exactly at the base's mean and
    can never move further than ``scale`` from it, whatever the critic's gradient says."""

    def __init__(self, base: Actor, residual: Actor, scale: float) -> None:
        super().__init__()
        self.base, self.residual, self.scale = base.requires_grad_(False), residual, float(scale)
        self.log_std_min, self.log_std_max = residual.log_std_min, residual.log_std_max

    def start_at_base(self) -> None:
        """Copy the base into the residual network and zero its output layer."""
        self.residual.load_state_dict(self.base.state_dict())
        with torch.no_grad():
            for layer in self.residual.output_layers():
                layer.weight.zero_()
                layer.bias.zero_()

    def forward(self, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        with torch.no_grad():
            mu_base = self.base(h)[0]
        mu_res, log_std = self.residual(h)
        return mu_base + self.scale * torch.tanh(mu_res), log_std

    sample = Actor.sample
    deterministic = Actor.deterministic
    log_prob = Actor.log_prob

    def parameters(self, recurse: bool = True):  # what the actor optimiser trains: the residual only
        return self.residual.parameters(recurse)


class TwinQ(nn.Module):
    """Two independent Q heads on (features, action), with LayerNorm in their hidden layers when
    ``layer_norm``."""

    def __init__(self, in_dim: int, action_dim: int, hidden: list[int], activation: str,
                 layer_norm: bool = False) -> None:
        super().__init__()
        self.q1 = mlp(in_dim + action_dim, hidden, 1, activation, layer_norm)
        self.q2 = mlp(in_dim + action_dim, hidden, 1, activation, layer_norm)

    def forward(self, h: torch.Tensor, a: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = torch.cat([h, a], dim=-1)
        return self.q1(x), self.q2(x)


class SACActorCritic(nn.Module):
    """Encoder + actor + twin critics, and Polyak targets of the encoder and critics.

    The encoder belongs to the critic: it is trained by the critic loss only; the actor reads its
    output detached (image-RL practice, SAC-AE / DrQ). ``pretrained``: a BC file whose encoder
    (and, with ``pretrained_actor``, actor) weights are loaded by parameter name.
    ``residual_scale > 0``: SAC learns a bounded correction of that actor (:class:`ResidualActor`).
    ``freeze_encoder``: the encoder is a fixed feature map (no gradient, its own target), so an
    update needs one gradient-free encoder pass over the current and next observations together.
    """

    def __init__(self, obs_spec: ObsSpec, num_actions: int, fusion: Any = "cpu",
                 fusion_overrides: Mapping[str, Any] | None = None, latent_dim: int = 64,
                 actor_hidden_dims: list[int] | None = None, critic_hidden_dims: list[int] | None = None,
                 activation: str = "relu", log_std_min: float = -5.0, log_std_max: float = 2.0,
                 state_key: str | None = "state", pretrained: str | None = None,
                 pretrained_actor: bool = False, freeze_encoder: bool = False, residual_scale: float = 0.0,
                 actor_branches: str = "none", state_layout: Sequence[str] = (),
                 critic_layer_norm: bool = False, follow_target: bool = True) -> None:
        super().__init__()
        actor_hidden_dims = list(actor_hidden_dims or [256, 256])
        critic_hidden_dims = list(critic_hidden_dims or [256, 256])
        from_dict(PolicyConfig, dict(fusion=None, latent_dim=latent_dim, actor_hidden_dims=actor_hidden_dims,
                                     critic_hidden_dims=critic_hidden_dims, activation=activation,
                                     log_std_min=log_std_min, log_std_max=log_std_max), "policy")
        self.num_actions = num_actions
        self.encoder = ObservationEncoder(obs_spec, fusion, fusion_overrides, latent_dim, state_key)
        d = self.encoder.out_dim
        self.follow_target = bool(follow_target)
        self.actor = self._actor(obs_spec, num_actions, actor_hidden_dims, activation, log_std_min, log_std_max,
                                 actor_branches, state_layout)
        self.critic = TwinQ(d, num_actions, critic_hidden_dims, activation, critic_layer_norm)
        self.encoder_target = copy.deepcopy(self.encoder)
        self.critic_target = copy.deepcopy(self.critic)
        for p in [*self.encoder_target.parameters(), *self.critic_target.parameters()]:
            p.requires_grad_(False)
        if pretrained is not None:
            from policies.rl.bc_file import load_pretrained_into

            load_pretrained_into(self, pretrained, actor=pretrained_actor)
        if residual_scale > 0:  # the (BC) actor just loaded becomes the fixed base
            base = self.actor
            self.actor = ResidualActor(base, self._actor(obs_spec, num_actions, actor_hidden_dims, activation,
                                                         log_std_min, log_std_max, actor_branches, state_layout),
                                       residual_scale)
            self.actor.start_at_base()
        self.freeze_encoder = bool(freeze_encoder)
        if self.freeze_encoder:  # a fixed feature map: no gradient, BatchNorm statistics frozen too
            self.encoder.requires_grad_(False)
            self.encoder.eval()

    def _actor(self, spec: ObsSpec, num_actions: int, hidden: list[int], activation: str, log_std_min: float,
               log_std_max: float, branches: str, state_layout: Sequence[str]) -> "Actor":
        """The plain actor, or with ``branches="command"`` one head per command (CIL)."""
        d = self.encoder.out_dim
        if branches == "none":
            return Actor(d, num_actions, hidden, activation, log_std_min, log_std_max)
        from policies.rl.branched import ACTOR_BRANCHES, BranchedActor, command_offset, hidden_from_follow

        require(branches in ACTOR_BRANCHES, "policy.actor_branches",
                f"must be one of {', '.join(ACTOR_BRANCHES)}, got {branches!r}")
        key = self.encoder.state_key
        require(key is not None, "policy.actor_branches", "command branches need a state group in the observation")
        state_dim = int(math.prod(spec[key][0]))
        at = command_offset(state_layout, state_dim, d)
        hide = () if self.follow_target else hidden_from_follow(state_layout, state_dim, d)
        return BranchedActor(d, num_actions, hidden, activation, log_std_min, log_std_max, at, hide)

    def train(self, mode: bool = True) -> "SACActorCritic":
        """``mode`` for what learns; the target encoder, and a frozen encoder, stay in eval mode.
        An encoder already in its mode is not walked again: it holds hundreds of modules, and every
        update and env step sets the mode."""
        self.training = mode
        frozen = getattr(self, "freeze_encoder", False)
        for child in self.children():
            if child is self.encoder_target or (child is self.encoder and frozen):
                if child.training:
                    child.eval()
            elif child is not self.encoder or child.training != mode:
                child.train(mode)
        return self

    def critic_parameters(self) -> list[nn.Parameter]:
        if self.freeze_encoder:
            return list(self.critic.parameters())
        return [*self.encoder.parameters(), *self.critic.parameters()]

    @torch.no_grad()
    def soft_update(self, tau: float) -> None:
        pairs = [(self.critic, self.critic_target)]
        if not self.freeze_encoder:  # a frozen encoder is its own target
            pairs.insert(0, (self.encoder, self.encoder_target))
        for src, dst in pairs:  # one multi-tensor kernel per group instead of one call per tensor
            if params := list(src.parameters()):  # (a state-only encoder has none)
                torch._foreach_lerp_(list(dst.parameters()), params, tau)
            if buffers := list(src.buffers()):  # BatchNorm statistics follow exactly
                torch._foreach_copy_(list(dst.buffers()), buffers)

    @torch.no_grad()
    def act(self, obs: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """Stochastic action for exploration."""
        return self.actor.sample(self.encoder(obs))[0]

    @torch.no_grad()
    def act_inference(self, obs: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """Deterministic action (tanh of the mean)."""
        return self.actor.deterministic(self.encoder(obs))
