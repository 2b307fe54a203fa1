"""Soft Actor-Critic (Haarnoja et al. 2018) with the image-RL conventions of SAC-AE / DrQ.

One :meth:`SAC.update` is one gradient step on critic, actor and temperature:

- critic: ``y = r + γ (1 − terminated) (min Q̄(s', a') − α log π(a'|s'))``; truncated transitions
  are stored with ``terminated = 0``, so they bootstrap. With ``n_step > 1`` the replay's batch
  holds the n-step reward sum, the n-th next observation and its ``discount`` γ^m, which
  replaces γ;
- the encoder is trained by the critic loss only; the actor and temperature see its output
  detached;
- temperature: ``α = exp(log α)`` tuned towards the target entropy (−|A| by default);
- targets: Polyak averaging of the encoder and critics with rate ``tau``;
- ``actor_objective="awac"``: the actor maximises the advantage-weighted likelihood of the
  replay's actions instead (AWAC, for fine-tuning a pretrained actor), without entropy term.

A non-finite loss skips the whole step (no optimiser moves) and is counted; more than
``max_consecutive_nan`` skips in a row raise :class:`NonFiniteLossError` naming the loss and
which inputs were non-finite. With ``torch.distributed`` initialised, gradients are averaged
over the ranks before every optimiser step and skip decisions are agreed on by all ranks.
"""
from __future__ import annotations

import copy
from typing import Any, Mapping

import torch
import torch.nn.functional as F

from policies.rl import distributed as dist_utils
from policies.rl.augment import augment_images
from policies.rl.compiled import compiled
from policies.rl.config import AlgorithmConfig
from policies.rl.networks import FEATURES, SACActorCritic
from scenes.configtools import from_dict


class NonFiniteLossError(RuntimeError):
    """Too many consecutive updates skipped because a loss was NaN/inf."""


class SAC:
    """SAC learner over a :class:`SACActorCritic`; defaults follow the paper's Table 4."""

    def __init__(self, policy: SACActorCritic, device: str | torch.device = "cpu", **hyper: Any) -> None:
        """``hyper``: fields of :class:`AlgorithmConfig` (unknown keys and bad values are refused
        with their ``algorithm.`` key)."""
        hyper.pop("class_name", None)
        cfg = from_dict(AlgorithmConfig, hyper, "algorithm")
        self.cfg = cfg
        target_entropy = -float(policy.num_actions) if cfg.target_entropy == "auto" else cfg.target_entropy
        self.device = torch.device(device)
        self.policy = policy.to(self.device)
        # the update's encoder passes (compiled with algorithm.compile_encoder; acting stays eager)
        self._encode, self._encode_target = policy.encoder, policy.encoder_target
        if cfg.compile_encoder:
            self._encode, self._encode_target = compiled(policy.encoder), compiled(policy.encoder_target)
        self.gamma, self.tau, self.batch_size = cfg.gamma, cfg.tau, cfg.batch_size
        self.actor_update_freq, self.target_update_freq = cfg.actor_update_freq, cfg.target_update_freq
        self.actor_warmup_updates = cfg.actor_warmup_updates
        self.random_shift_pad, self.max_grad_norm = cfg.random_shift_pad, cfg.max_grad_norm
        self.max_consecutive_nan = cfg.max_consecutive_nan
        self.target_entropy = float(target_entropy)
        betas = cfg.adam_betas
        self.log_alpha = torch.tensor(float(torch.log(torch.tensor(cfg.init_temperature))), device=self.device,
                                      requires_grad=True)
        fused = {"fused": True} if cfg.fused_adam else {}
        self.critic_optimizer = torch.optim.Adam(policy.critic_parameters(), lr=cfg.critic_lr, betas=betas, **fused)
        self.actor_optimizer = torch.optim.Adam(policy.actor.parameters(), lr=cfg.actor_lr, betas=betas, **fused)
        self.alpha_optimizer = torch.optim.Adam([self.log_alpha], lr=cfg.alpha_lr, betas=betas, **fused)
        self.bc_weight, self.bc_decay_updates = cfg.bc_weight, cfg.bc_decay_updates
        # the actor as it starts (the BC actor of a pretrained policy): the reference of the BC term
        self.bc_actor = copy.deepcopy(policy.actor).requires_grad_(False) if cfg.bc_weight > 0 else None
        self.num_updates = 0  # gradient steps taken (skipped ones excluded)
        self.nan_skips = {"critic": 0, "actor": 0}
        self.consecutive_nan = 0
        dist_utils.broadcast_module(self.policy)  # every rank starts from rank 0's weights
        dist_utils.broadcast_tensor(self.log_alpha.data)

    @property
    def alpha(self) -> torch.Tensor:
        return self.log_alpha.exp()

    # ------------------------------------------------------------------------------------------
    def update(self, batch: Mapping[str, Any]) -> dict[str, float]:
        """One gradient step from a replay batch; returns the losses (empty dict if skipped)."""
        pol = self.policy
        pol.train()  # the target encoder stays in eval mode (SACActorCritic.train)
        obs, next_obs = batch["obs"], batch["next_obs"]
        if self.random_shift_pad:
            obs = augment_images(obs, self.random_shift_pad)
            next_obs = augment_images(next_obs, self.random_shift_pad)
        reward, terminated, action = batch["rewards"], batch["terminated"], batch["actions"]
        discount = batch.get("discount")  # n-step batches: γ^m per sample
        alpha = self.alpha.detach()

        if pol.freeze_encoder:
            if FEATURES in obs:  # the runner stored the fixed encoder's features (feature replay)
                h, h_next = obs[FEATURES], next_obs[FEATURES]
            else:  # one gradient-free pass over s and s' together
                with torch.no_grad():
                    h_both = self._encode({k: torch.cat([obs[k], next_obs[k]]) for k in obs})
                h, h_next = h_both.split([len(action), len(action)])
            y = self.td_target_from_features(reward, terminated, h_next, discount)
        else:
            y = self.td_target(reward, terminated, next_obs, discount)
            h = self._encode(obs)
        q1, q2 = pol.critic(h, action)
        critic_loss = F.mse_loss(q1, y) + F.mse_loss(q2, y)
        if not self._finite(critic_loss):
            return self._skip("critic", critic_loss, batch)
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self._step(self.critic_optimizer, pol.critic_parameters())
        out = {"critic_loss": critic_loss.item(), "q": q1.mean().item(), "alpha": alpha.item()}

        actor_step = self.num_updates >= self.actor_warmup_updates and self.num_updates % self.actor_update_freq == 0
        if actor_step and self.cfg.actor_objective == "awac":
            actor_loss = self._awac_loss(h.detach(), action)
            if not self._finite(actor_loss):
                return self._skip("actor", actor_loss, batch, partial=out)
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            self._step(self.actor_optimizer, list(pol.actor.parameters()))
            out.update(actor_loss=actor_loss.item())
        elif actor_step:
            h_d = h.detach()
            a, logp = pol.actor.sample(h_d)
            q1_pi, q2_pi = pol.critic(h_d, a)
            q_pi = torch.min(q1_pi, q2_pi)
            actor_loss = (alpha * logp - q_pi).mean()
            bc = self._bc_term(h_d, q_pi)
            if bc is not None:
                actor_loss = actor_loss + bc
            alpha_loss = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
            if not self._finite(actor_loss + alpha_loss):
                # the critic already stepped; count it, but the step is not fully skipped
                return self._skip("actor", actor_loss + alpha_loss, batch, partial=out)
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            self._step(self.actor_optimizer, list(pol.actor.parameters()))
            self.alpha_optimizer.zero_grad(set_to_none=True)
            alpha_loss.backward()
            self._step(self.alpha_optimizer, [self.log_alpha])
            out.update(actor_loss=actor_loss.item(), alpha_loss=alpha_loss.item(), entropy=-logp.mean().item())

        if self.num_updates % self.target_update_freq == 0:
            pol.soft_update(self.tau)
        self.num_updates += 1
        self.consecutive_nan = 0
        return out

    def _awac_loss(self, h: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """AWAC (Nair et al. 2020): ``−mean(w · log π(a|s))`` over the replay's actions, with
        ``w = B · softmax(A / λ)``, ``A = min Q(s, a) − min Q(s, a'), a' ~ π``. The actor only
        moves towards actions that were taken and scored better than its own: it never follows
        the critic's gradient into actions the data does not hold."""
        pol = self.policy
        with torch.no_grad():
            q_data = torch.min(*pol.critic(h, action))
            q_pi = torch.min(*pol.critic(h, pol.actor.sample(h)[0]))
            weights = torch.softmax((q_data - q_pi).squeeze(-1) / self.cfg.awac_lambda, 0) * len(h)
        return -(weights.unsqueeze(-1) * pol.actor.log_prob(h, action)).mean()

    def bc_scale(self) -> float:
        """The BC term's weight at this update (linear decay to 0 over ``bc_decay_updates``)."""
        if self.bc_actor is None:
            return 0.0
        if self.bc_decay_updates <= 0:
            return self.bc_weight
        return self.bc_weight * max(0.0, 1.0 - self.num_updates / self.bc_decay_updates)

    def _bc_term(self, h: torch.Tensor, q_pi: torch.Tensor) -> torch.Tensor | None:
        """``w · mean|Q| · ‖tanh(μ(h)) − a_BC(h)‖²``: TD3+BC's balance of value and imitation."""
        w = self.bc_scale()
        if w <= 0:
            return None
        with torch.no_grad():
            reference = self.bc_actor.deterministic(h)
        return w * q_pi.detach().abs().mean() * F.mse_loss(self.policy.actor.deterministic(h), reference)

    @torch.no_grad()
    def td_target(self, reward: torch.Tensor, terminated: torch.Tensor, next_obs: Mapping[str, torch.Tensor],
                  discount: torch.Tensor | None = None) -> torch.Tensor:
        """``r + γ (1 − terminated) (min Q̄(s', a') − α log π(a'|s'))``, a' ~ π(s'); (B, 1).
        ``discount``: the bootstrap's factor per sample instead of γ (n-step batches)."""
        # the target encoder's features also pick a': one encoder pass on s' instead of two
        return self.td_target_from_features(reward, terminated, self._encode_target(next_obs), discount)

    @torch.no_grad()
    def td_target_from_features(self, reward: torch.Tensor, terminated: torch.Tensor, h_next: torch.Tensor,
                                discount: torch.Tensor | None = None) -> torch.Tensor:
        """The TD target from the next observations' encoder features ``h_next``."""
        pol = self.policy
        a_next, logp_next = pol.actor.sample(h_next)
        q1_t, q2_t = pol.critic_target(h_next, a_next)
        target_v = torch.min(q1_t, q2_t) - self.alpha.detach() * logp_next
        return reward + (self.gamma if discount is None else discount) * (1.0 - terminated) * target_v

    # ------------------------------------------------------------------------------------------
    def _finite(self, loss: torch.Tensor) -> bool:
        ok = torch.isfinite(loss.detach()).float().reshape(1)
        return dist_utils.all_min(ok) > 0.5  # every rank skips if any rank saw a NaN

    def _step(self, opt: torch.optim.Optimizer, params: list[torch.nn.Parameter]) -> None:
        dist_utils.average_gradients(params)
        if self.max_grad_norm > 0:
            torch.nn.utils.clip_grad_norm_(params, self.max_grad_norm)
        opt.step()

    def _skip(self, which: str, loss: torch.Tensor, batch: Mapping[str, Any],
              partial: dict[str, float] | None = None) -> dict[str, float]:
        self.nan_skips[which] += 1
        self.consecutive_nan += 1
        for opt in (self.critic_optimizer, self.actor_optimizer, self.alpha_optimizer):
            opt.zero_grad(set_to_none=True)
        if self.consecutive_nan >= self.max_consecutive_nan:
            raise NonFiniteLossError(
                f"{self.consecutive_nan} consecutive updates skipped: the {which} loss is {loss.item()} "
                f"(after {self.num_updates} good updates). Source: {describe_nonfinite(batch, self)}")
        return dict(partial or {})

    # ------------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {"policy": self.policy.state_dict(), "log_alpha": self.log_alpha.detach().cpu(),
                "critic_optimizer": self.critic_optimizer.state_dict(),
                "actor_optimizer": self.actor_optimizer.state_dict(),
                "alpha_optimizer": self.alpha_optimizer.state_dict(),
                "num_updates": self.num_updates, "nan_skips": dict(self.nan_skips),
                **({"bc_actor": self.bc_actor.state_dict()} if self.bc_actor is not None else {})}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.policy.load_state_dict(state["policy"])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"].to(self.device))
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.alpha_optimizer.load_state_dict(state["alpha_optimizer"])
        self.num_updates = int(state["num_updates"])
        self.nan_skips = dict(state["nan_skips"])
        if self.bc_actor is not None and "bc_actor" in state:  # the reference of the run, not the new start
            self.bc_actor.load_state_dict(state["bc_actor"])


def describe_nonfinite(batch: Mapping[str, Any], alg: SAC) -> str:
    """Which inputs or parameters hold NaN/inf — the place a NaN loss came from."""
    bad = []
    for group in ("obs", "next_obs"):
        for k, v in batch[group].items():
            if v.is_floating_point() and not torch.isfinite(v).all():
                # depth 'inf' means no hit and is legal; NaN is not
                if k == "depth" and not torch.isnan(v).any():
                    continue
                bad.append(f"{group}.{k}")
    for k in ("rewards", "actions", "terminated"):
        if not torch.isfinite(batch[k]).all():
            bad.append(k)
    for name, p in alg.policy.named_parameters():
        if not torch.isfinite(p).all():
            bad.append(f"parameter {name}")
            break
    if not torch.isfinite(alg.log_alpha).all():
        bad.append("log_alpha")
    return ("non-finite " + ", ".join(bad)) if bad else "all inputs and parameters finite: the networks' outputs overflowed"
