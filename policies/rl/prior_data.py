"""Prior data for SAC with a frozen encoder: the transitions of expert and DAgger datasets
(``drivesim-render dataset``), encoded once into the replay's features.

Two uses, both switched by :class:`PriorDataConfig` (``train.prior_data``):

- **beside the online data** (RLPD, Ball et al. 2023): the recorded transitions (executed action,
  reward, next frame, termination) sit in the replay beside the online ones, so the critic
  learns from good driving and its recoveries from the first update. With ``mix`` > 0 they keep a
  buffer of their own and every batch draws that share from it (RLPD's symmetric sampling is 0.5),
  so online data neither dilutes nor overwrites them;
- **a calibrated critic first** (``critic_updates``): both Q-heads are fitted by regression to
  the episodes' discounted returns-to-go before online training, and copied to the target. A TD
  critic started at zero climbs towards returns of ~80 only a few units per thousand updates;
  an actor that follows the action gradient of such a critic unlearns its BC start.

Returns-to-go of an episode cut by the step limit (not terminated) are completed with the mean
reward of its last ``tail_steps`` steps as a constant tail, ``r / (1 - γ)``; terminated
episodes end at 0. A truncated episode's last transition (no next frame) is dropped.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import torch
import torch.nn.functional as F

from scenes.configtools import require


@dataclass
class PriorDataConfig:
    """Dataset folders whose transitions start the replay (and optionally fit the critic)."""

    paths: tuple[str, ...] = ()
    critic_updates: int = 0  # regression of Q on returns-to-go before training; 0 = off
    batch_size: int = 256
    tail_steps: int = 50  # reward mean for the tail of an episode the step limit cut
    encode_batch: int = 128  # frames per encoder pass while encoding the datasets
    mix: float = 0.0  # share of each batch from the prior data's own buffer; 0 = prior data in the replay

    def validate(self, prefix: str = "prior_data") -> None:
        for i, path in enumerate(self.paths):
            require(os.path.isdir(os.path.join(path, "episodes")), f"{prefix}.paths[{i}]",
                    f"not a dataset folder (no episodes/ in it): {path!r}")
        for name in ("batch_size", "tail_steps", "encode_batch"):
            require(getattr(self, name) >= 1, f"{prefix}.{name}", f"must be >= 1, got {getattr(self, name)}")
        require(self.critic_updates >= 0, f"{prefix}.critic_updates", f"must be >= 0, got {self.critic_updates}")
        require(self.paths or not self.critic_updates, f"{prefix}.critic_updates", "needs prior_data.paths")
        require(0.0 <= self.mix < 1.0, f"{prefix}.mix", f"must be in [0, 1), got {self.mix}")
        require(self.paths or not self.mix, f"{prefix}.mix", "needs prior_data.paths")


def returns_to_go(rewards: np.ndarray, gamma: float, terminated: bool, tail_steps: int) -> np.ndarray:
    """Discounted returns-to-go (T,) of one episode's rewards (T,)."""
    tail = 0.0 if terminated else float(rewards[-tail_steps:].mean()) / max(1.0 - gamma, 1e-6)
    out = np.empty(len(rewards), dtype=np.float64)
    g = tail
    for t in range(len(rewards) - 1, -1, -1):
        g = float(rewards[t]) + gamma * g
        out[t] = g
    return out.astype(np.float32)


@torch.no_grad()
def encode_frames(encoder: torch.nn.Module, obs: Mapping[str, np.ndarray], batch: int,
                  device: torch.device) -> torch.Tensor:
    """The frozen encoder's features (T, D) of one episode's frames (a frozen encoder is always in
    eval mode: :meth:`SACActorCritic.train`)."""
    n = len(next(iter(obs.values())))
    out = []
    for i in range(0, n, batch):
        chunk = {}
        for k, v in obs.items():
            t = torch.from_numpy(np.ascontiguousarray(v[i:i + batch]))
            chunk[k] = (t.float() if t.is_floating_point() else t).to(device)
        out.append(encoder(chunk).float())
    return torch.cat(out)


def load_prior_transitions(cfg: PriorDataConfig, encoder: torch.nn.Module,
                           obs_spec: Mapping[str, tuple[tuple[int, ...], Any]], gamma: float,
                           device: torch.device, state_layout: Sequence[str] | None = None) -> dict[str, torch.Tensor]:
    """All transitions of the ``cfg.paths`` dataset folders as features: ``features``, ``next_features`` (N, D),
    ``actions`` (N, A), ``rewards``, ``terminated``, ``ended`` (the last kept step of each
    episode), ``returns`` (N,). With ``state_layout`` (the run's state entries) the state is
    selected from each episode's by name. A folder recorded with other sensors than ``obs_spec``
    is refused, naming the episode file."""
    from drivesim.dataset import list_episodes, read_episode, select_state

    parts: dict[str, list[torch.Tensor]] = {k: [] for k in ("features", "next_features", "actions", "rewards",
                                                            "terminated", "ended", "returns")}
    for root in cfg.paths:
        episodes = list_episodes(root)
        if not episodes:
            raise ValueError(f"prior_data.paths: no episodes in {root}")
        for path in episodes:
            ep = read_episode(path)
            if state_layout is not None and "state" in obs_spec:
                select_state(ep, state_layout, path)
            for k, (shape, _) in obs_spec.items():
                got = ep["obs"].get(k)
                if got is None or tuple(got.shape[1:]) != tuple(shape):
                    raise ValueError(f"{path}: sensor group {k!r} is {None if got is None else got.shape[1:]}, "
                                     f"the run's env gives {tuple(shape)} (record the dataset with the run's sensors)")
            feats = encode_frames(encoder, {k: ep["obs"][k] for k in obs_spec}, cfg.encode_batch, device)
            steps = len(feats)
            ended = bool(ep["meta"].get("terminated", False))
            keep = steps if ended else steps - 1  # a truncated episode's last step has no next frame
            nxt = torch.cat([feats[1:], feats[-1:]])  # the terminal step's next features are masked out
            term = torch.zeros(steps)
            term[-1] = float(ended)
            g = returns_to_go(ep["reward"].astype(np.float64), gamma, ended, cfg.tail_steps)
            parts["features"].append(feats[:keep])
            parts["next_features"].append(nxt[:keep])
            parts["actions"].append(torch.from_numpy(ep["applied_action"][:keep]).float().to(device))
            parts["rewards"].append(torch.from_numpy(ep["reward"][:keep]).float().to(device))
            parts["terminated"].append(term[:keep].to(device))
            last = torch.zeros(keep)
            last[-1:] = 1.0  # the episode's last kept transition: n-step returns stop there
            parts["ended"].append(last.to(device))
            parts["returns"].append(torch.from_numpy(g[:keep]).to(device))
    return {k: torch.cat(v) for k, v in parts.items()}


def fit_critic(alg: Any, prior: Mapping[str, torch.Tensor], updates: int, batch_size: int,
               generator: torch.Generator | None = None) -> dict[str, float]:
    """Regress both Q-heads of ``alg.policy.critic`` on the returns-to-go (its own Adam), then copy
    the critic to its target. Returns the first and last batch losses and the mean Q and return."""
    critic = alg.policy.critic
    opt = torch.optim.Adam(critic.parameters(), lr=alg.critic_optimizer.param_groups[0]["lr"])
    n = len(prior["returns"])
    losses = []
    for _ in range(updates):
        idx = torch.randint(0, n, (batch_size,), generator=generator).to(prior["returns"].device)
        q1, q2 = critic(prior["features"][idx], prior["actions"][idx])
        target = prior["returns"][idx].unsqueeze(-1)
        loss = F.mse_loss(q1, target) + F.mse_loss(q2, target)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    alg.policy.critic_target.load_state_dict(critic.state_dict())
    with torch.no_grad():
        q = torch.min(*critic(prior["features"], prior["actions"])).mean()
    first, last = (losses[0], losses[-1]) if losses else (float("nan"), float("nan"))
    return {"first_loss": first, "last_loss": last, "q_mean": float(q), "return_mean": float(prior["returns"].mean()),
            "transitions": n}


def add_to_replay(replay: Any, prior: Mapping[str, torch.Tensor], features_key: str, chunk: int = 4096) -> None:
    """The prior transitions into the (feature) replay, in chunks."""
    n = len(prior["rewards"])
    for i in range(0, n, chunk):
        s = slice(i, min(i + chunk, n))
        replay.add({features_key: prior["features"][s]}, prior["actions"][s], prior["rewards"][s],
                   {features_key: prior["next_features"][s]}, prior["terminated"][s], ended=prior["ended"][s],
                   stride=1)  # consecutive steps of recorded episodes


def prior_buffer(like: Any, prior: Mapping[str, torch.Tensor], features_key: str) -> Any:
    """A replay buffer holding exactly the prior transitions, stored as ``like`` stores its groups."""
    from policies.rl.replay import ReplayBuffer

    n = len(prior["rewards"])
    buf = ReplayBuffer(like.spec, like.num_actions, like.device, capacity=n,
                       memory_budget_gb=1.01 * n * like.bytes_per_transition / 2**30,
                       compact_float=like.compact_float, compact_min_elements=like.compact_min_elements)
    add_to_replay(buf, prior, features_key)
    return buf


class MixedSampler:
    """Batches of which ``round(mix × batch_size)`` transitions come from ``prior`` and the rest
    from ``online`` (RLPD's symmetric sampling at ``mix`` = 0.5); ``len`` is the online count."""

    def __init__(self, online: Any, prior: Any, mix: float):
        self.online, self.prior, self.mix = online, prior, mix

    def __len__(self) -> int:
        return len(self.online)

    def sample(self, batch_size: int, n_step: int = 1, gamma: float = 0.99) -> dict[str, Any]:
        k = int(round(self.mix * batch_size))
        parts = [b.sample(m, n_step, gamma) for b, m in ((self.prior, k), (self.online, batch_size - k)) if m]
        return _concat(parts)


def _concat(parts: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    first = parts[0]
    return {key: _concat([p[key] for p in parts]) if isinstance(first[key], Mapping)
            else torch.cat([p[key] for p in parts]) for key in first}

