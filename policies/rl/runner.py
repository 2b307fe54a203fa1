"""Off-policy runner in rsl_rl's style: collect with the policy, store, update SAC, log, save.

``OffPolicyRunner(env, train_cfg, log_dir, device)`` takes any rsl_rl ``VecEnv`` whose
observations are a TensorDict of groups (DriveSim's ``RslRlVecEnv``, or ``GymnasiumVecEnv``)
and a ``train_cfg`` (a :class:`~policies.rl.config.TrainConfig`, or plain data for one) whose
``algorithm`` / ``policy`` / ``replay`` sections name their class in ``class_name`` (resolved like
rsl_rl does). One learning iteration collects
``num_steps_per_env`` steps of every env, then takes ``updates_per_step`` gradient steps per
collected transition.
"""
from __future__ import annotations

import collections
import contextlib
import copy
import os
import random
import time
import warnings
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

import numpy as np
import torch

from policies.rl import checkpoint as ckpt
from policies.rl import distributed as dist_utils
from policies.rl.builders import build_section
from policies.rl.config import TrainConfig, to_plain, train_config
from policies.rl.networks import FEATURES, obs_spec
from policies.rl.overlap import OverlappedCollection
from policies.rl.run_log import RunLogger
from policies.rl.stop_signals import StopSignals

REPLAY_FILE = "replay.pt"

EPISODE_KEYS = {"/episode/route_completion": "route_completion", "/episode/driving_score": "driving_score"}


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with ``n`` torch intra-op threads (0: as they are), then restore the count."""
    before = torch.get_num_threads()
    if n and n != before:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if torch.get_num_threads() != before:
            torch.set_num_threads(before)


class OffPolicyRunner:
    """Train SAC on a VecEnv; ``learn``, ``save``/``load``, ``get_inference_policy``."""

    def __init__(self, env: Any, train_cfg: Mapping[str, Any] | TrainConfig | None, log_dir: str | os.PathLike | None = None,
                 device: str | torch.device = "cpu") -> None:
        self.cfg = train_config(train_cfg)
        self.device = torch.device(device)
        self.env = env
        self.rank, self.world_size = dist_utils.rank(), dist_utils.world_size()
        if self.cfg.overlap_collection and self.world_size > 1:
            raise ValueError("train.overlap_collection: not with several ranks (torchrun); set it false")
        seed = int(self.cfg.seed) + self.rank
        random.seed(seed), np.random.seed(seed), torch.manual_seed(seed)
        obs = env.reset(seed=seed) if hasattr(env, "reset") else env.get_observations()
        self.obs_spec = obs_spec(obs)
        self.num_actions = int(env.num_actions)
        if self.cfg.policy.actor_branches != "none" and not self.cfg.policy.state_layout:
            # the branches find the command by name: the layout is saved with the config
            self.cfg.policy.state_layout = tuple(getattr(env, "state_layout", None) or ())
        self.policy = build_section(self.cfg.policy, "policy", self.obs_spec, self.num_actions)
        self.alg = build_section(self.cfg.algorithm, "algorithm", self.policy, self.device)
        # a frozen encoder's output is a fixed function of the observation: store it, not the images
        self.feature_replay = bool(getattr(self.policy, "freeze_encoder", False))
        # otherwise the replay also keeps what the encoder derives from an observation without its
        # weights (the LiDAR clouds' sampling and grouping), so that updates do not redo it
        self.precomputed = {} if self.feature_replay else self.policy.encoder.precomputable(self.obs_spec)
        replay_spec = {FEATURES: ((self.policy.encoder.out_dim,), torch.float32)} if self.feature_replay \
            else {**self.obs_spec, **self.precomputed}
        self.replay = build_section(self.cfg.replay, "replay", replay_spec, self.num_actions, self.device)
        self.sampler: Any = self.replay  # a MixedSampler once prior data with a mix is loaded
        self._current: Any = None  # the replay's form of the current observation (see _stored_form)
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.ckpt_dir = self.log_dir / "checkpoints" if self.log_dir is not None else None
        self.iteration, self.episodes = 0, 0
        self.total_env_steps = 0  # summed over envs and ranks
        self._update_debt = 0.0  # fractional updates carried to the next iteration
        self._stats: dict[str, collections.deque] = collections.defaultdict(
            lambda: collections.deque(maxlen=self.cfg.stats_window))
        self._ep_return, self._ep_len = (torch.zeros(env.num_envs, device=self.device) for _ in range(2))
        self.logger: RunLogger | None = None
        self.last_row: dict[str, Any] = {}
        self.max_param_spread = 0.0
        self.stop_signal = ""  # the signal that stopped the last learn(), if one did
        self.failed_saves = 0  # periodic checkpoints that could not be written (reported as warnings)
        self._prior_loaded = False
        self.prior_report: dict[str, Any] = {}

    # ------------------------------------------------------------------------------------------
    def learn(self, num_learning_iterations: int, init_at_random_ep_len: bool = False,
              callback: Callable[[dict[str, Any]], bool | None] | None = None) -> None:
        """Run ``num_learning_iterations`` iterations (after the resumed ones). ``callback(row)`` gets each
        metrics row; returning True stops early (after a checkpoint). SIGTERM / SIGINT stop the same
        way after the current iteration (:attr:`stop_signal` then names the signal); a second one
        stops at once."""
        del init_at_random_ep_len  # rsl_rl signature; off-policy needs no staggered starts
        if self.cfg.prior_data.paths and not self._prior_loaded:
            self.load_prior_data()
        with StopSignals() as stops:
            self._learn(num_learning_iterations, callback, stops)
        self.stop_signal = stops.name

    def _learn(self, num_learning_iterations: int, callback: Callable[[dict[str, Any]], bool | None] | None,
               stops: StopSignals) -> None:
        if self.log_dir is not None and self.rank == 0 and self.logger is None:
            self.logger = RunLogger(self.log_dir, resume_iteration=self.iteration if self.iteration else None)
        obs = self.env.get_observations().to(self.device)
        self._current = None
        cfg = self.cfg
        window_steps, window_updates = 0, 0
        env_time = upd_time = busy_time = 0.0
        start_wall = time.time()
        losses: dict[str, list[float]] = collections.defaultdict(list)
        end = self.iteration + num_learning_iterations
        overlap = OverlappedCollection(self) if cfg.overlap_collection else None
        try:
            while self.iteration < end:
                t0 = time.time()
                new = cfg.num_steps_per_env * self.env.num_envs
                if overlap is None:  # collect, then update on everything collected so far
                    for _ in range(cfg.num_steps_per_env):
                        obs = self._collect_step(obs)
                    t1 = time.time()
                    env_time += t1 - t0
                    n_upd = self._update(new, losses, cfg.update_threads)
                    upd_time += time.time() - t1
                else:  # update on what the earlier iterations collected while this one's steps are taken
                    pending = overlap.start(obs, cfg.num_steps_per_env)
                    n_upd = self._update(new, losses)
                    upd_time += time.time() - t0
                    obs, seconds = overlap.finish(pending)
                    env_time += seconds
                window_steps += new * self.world_size
                window_updates += n_upd
                busy_time += time.time() - t0
                self.iteration += 1
                if stops.received is not None and not dist_utils.is_distributed():
                    end = self.iteration  # log, checkpoint and return below
                if self.iteration % cfg.log_interval == 0 or self.iteration == end:
                    row = self._row(losses, window_steps, window_updates, env_time, upd_time, busy_time,
                                   time.time() - start_wall)
                    self.last_row = row
                    if self.logger is not None:
                        self.logger.log(row)
                    stop = bool(callback(row)) if callback is not None else False
                    stop = stop or stops.received is not None
                    if dist_utils.is_distributed():  # every rank must stop at the same iteration
                        stop = bool(dist_utils.all_sum(torch.tensor([float(stop)], device=self.device)).item() > 0)
                    if stop:
                        end = self.iteration
                    losses.clear()
                    window_steps, window_updates, env_time, upd_time, busy_time = 0, 0, 0.0, 0.0, 0.0
                if self.ckpt_dir is not None and (self.iteration % cfg.save_interval == 0 or self.iteration == end):
                    self._save_or_report(ckpt.checkpoint_path(self.ckpt_dir, self.iteration))
                    if self.logger is not None:
                        self.logger.plot()  # the curve on disk stays current while a long run goes on
        finally:
            if overlap is not None:
                overlap.close()
        if self.logger is not None:
            self.logger.writer.flush()

    def _update(self, new: int, losses: dict[str, list[float]], threads: int = 0) -> int:
        """The updates due for ``new`` collected transitions (``updates_per_step`` each, fractions
        carried to the next call; none before ``learning_starts``), with ``threads`` torch threads
        (0: the process's count); returns how many ran."""
        if len(self.replay) < max(self.cfg.learning_starts, 1):
            return 0
        self._update_debt += self.cfg.updates_per_step * new
        n_upd = int(self._update_debt)
        self._update_debt -= n_upd
        with torch_threads(threads if n_upd else 0):
            for _ in range(n_upd):
                batch = self.sampler.sample(self.alg.batch_size, self.alg.cfg.n_step, self.alg.gamma)
                for k, v in self.alg.update(batch).items():
                    losses[k].append(v)
                if self.cfg.check_sync:
                    self._check_sync()
        return n_upd

    def load_prior_data(self) -> dict[str, Any]:
        """``train.prior_data``: encode the datasets' transitions into an empty replay (a resume
        with a saved replay has them already) and, before the first update, fit the critic to
        their returns-to-go. Returns (and keeps in :attr:`prior_report`) what was done."""
        from policies.rl.prior_data import (MixedSampler, add_to_replay, fit_critic, load_prior_transitions,
                                            prior_buffer)

        cfg, t0 = self.cfg.prior_data, time.time()
        report: dict[str, Any] = {}
        if len(self.replay) == 0 or cfg.mix:  # a mix keeps them apart: a resume encodes them again
            prior = load_prior_transitions(cfg, self.policy.encoder, self.obs_spec, self.alg.gamma, self.device,
                                           getattr(self.env, "state_layout", None))
            if cfg.mix:
                self.sampler = MixedSampler(self.replay, prior_buffer(self.replay, prior, FEATURES), cfg.mix)
            else:
                add_to_replay(self.replay, prior, FEATURES)
            report.update(transitions=len(prior["rewards"]), encode_seconds=time.time() - t0)
            if cfg.critic_updates and self.alg.num_updates == 0:
                gen = torch.Generator().manual_seed(int(self.cfg.seed))
                report["critic_fit"] = fit_critic(self.alg, prior, cfg.critic_updates, cfg.batch_size, gen)
        self._prior_loaded = True
        self.prior_report = report
        if self.rank == 0 and report:
            fit = report.get("critic_fit")
            where = f"in their own buffer, {cfg.mix:.0%} of each batch" if cfg.mix else "in the replay"
            print(f"prior data: {report['transitions']} transitions from {len(cfg.paths)} dataset(s) {where}"
                  f" (encoded in {report['encode_seconds']:.0f} s)" + (
                      f"; critic fitted to their returns-to-go in {cfg.critic_updates} updates: loss "
                      f"{fit['first_loss']:.1f} -> {fit['last_loss']:.2f}, mean Q {fit['q_mean']:.1f} "
                      f"(mean return {fit['return_mean']:.1f})" if fit else ""), flush=True)
        return report

    def _collect_step(self, obs: Any, policy: Any = None, store: Callable[..., None] | None = None) -> Any:
        """One env step for all envs: act (with ``policy``, by default the learner's), step, store the
        true next observation (with ``store``, by default into the replay), track episodes."""
        policy = self.policy if policy is None else policy
        store = self.replay.add if store is None else store
        current = self._current if self._current is not None else self._stored_form(obs, policy)
        if self.total_env_steps < self.cfg.random_steps:
            actions = torch.rand(self.env.num_envs, self.num_actions, device=self.device) * 2 - 1
        else:
            policy.eval()
            if self.feature_replay:
                with torch.no_grad():
                    actions = policy.actor.sample(current[FEATURES])[0]
            else:  # on the stored form: the clouds' grouping, computed once for the replay, is reused
                actions = policy.act(current)
        next_obs, rewards, dones, extras = self.env.step(actions)
        next_obs = next_obs.to(self.device)
        rewards, dones = rewards.to(self.device).float(), dones.to(self.device).bool()
        time_outs = extras.get("time_outs", torch.zeros_like(dones)).to(self.device).bool()
        terminated = dones & ~time_outs  # truncation is not a terminal state: it bootstraps
        next_form = self._stored_form(next_obs, policy)
        stored = next_form
        if "final_observation" in extras:  # a reset env: store its last observation, act on the new one
            mask = extras["final_mask"].to(self.device).bool()
            stored_next = next_obs.clone()
            stored_next[mask] = extras["final_observation"].to(self.device)[mask]
            stored = self._stored_form(stored_next, policy)
        store(current, actions, rewards, stored, terminated, ended=dones)
        self._current = next_form
        self.total_env_steps += self.env.num_envs * self.world_size
        self._ep_return += rewards
        self._ep_len += 1
        if dones.any():
            for r, n in zip(self._ep_return[dones].tolist(), self._ep_len[dones].tolist()):
                self._stats["return_mean"].append(r)
                self._stats["episode_length"].append(n)
                self.episodes += 1
            self._ep_return[dones] = 0
            self._ep_len[dones] = 0
            log = extras.get("log", {})
            for key, name in EPISODE_KEYS.items():
                if key in log:
                    self._stats[name].append(float(log[key]))
            if "/episode/num_collisions_vehicle" in log:
                coll = float(log["/episode/num_collisions_vehicle"]) + float(log.get("/episode/num_collisions_static", 0.0))
                self._stats["collision_free"].append(float(coll == 0.0))
        return next_obs

    def _stored_form(self, obs: Any, policy: Any = None) -> Any:
        """What the replay keeps of an observation: the frozen encoder's features (feature
        replay), or the observation with the groups the encoder can precompute (derived from it
        as the replay will give it back: LiDAR points rounded to the stored dtype)."""
        encoder = (self.policy if policy is None else policy).encoder
        if self.feature_replay:
            with torch.no_grad():  # a frozen encoder stays in eval mode (SACActorCritic.train)
                return {FEATURES: encoder(obs)}
        if not self.precomputed:
            return obs
        return encoder.with_precomputed({k: self.replay.as_stored(k, obs[k]) for k in self.obs_spec})

    def _row(self, losses: Mapping[str, list[float]], steps: int, updates: int, env_time: float, upd_time: float,
             busy_time: float, wall: float) -> dict[str, Any]:
        """A metrics row; ``env_time`` / ``upd_time``: seconds collecting / updating (which overlap
        with ``train.overlap_collection``), ``busy_time``: the iterations' wall seconds."""
        row: dict[str, Any] = {"iteration": self.iteration, "env_steps": self.total_env_steps,
                               "updates": self.alg.num_updates, "episodes": self.episodes,
                               "env_steps_per_s": steps / max(env_time, 1e-9),
                               "train_steps_per_s": steps / max(busy_time, 1e-9),
                               "updates_per_s": updates / max(upd_time, 1e-9) if updates else 0.0,
                               "nan_skips_critic": self.alg.nan_skips["critic"],
                               "nan_skips_actor": self.alg.nan_skips["actor"], "wall_time_s": wall}
        for k, v in self._stats.items():
            if v:
                row[k] = float(np.mean(v))
        for k in ("critic_loss", "actor_loss", "alpha", "entropy", "q"):
            if losses.get(k):
                row[k] = float(np.mean(losses[k]))
        return row

    def _check_sync(self) -> None:
        spread = max(dist_utils.parameter_spread(self.policy),
                     dist_utils.parameter_spread(torch.nn.ParameterList([torch.nn.Parameter(self.alg.log_alpha.detach())])))
        self.max_param_spread = max(self.max_param_spread, spread)
        if spread > 0:
            raise RuntimeError(f"ranks disagree after update {self.alg.num_updates}: parameter spread {spread}")

    # ------------------------------------------------------------------------------------------
    def _save_or_report(self, path: Path) -> None:
        """A periodic save that cannot be written (a read-only or full disk) is reported and
        training goes on: the newest good checkpoint stays what ``--resume`` uses, and nothing
        half-written ever carries a final name (:func:`checkpoint.save_atomic`)."""
        try:
            self.save(path)
        except OSError as e:
            self.failed_saves += 1
            good = ckpt.list_checkpoints(path.parent)
            warnings.warn(f"checkpoint not written: {path}: {e.strerror or e}; the newest good one is "
                          f"{good[-1] if good else 'none'}", RuntimeWarning, stacklevel=2)

    def save(self, path: str | os.PathLike, infos: Mapping[str, Any] | None = None) -> Path | None:
        """Atomically write a checkpoint (rank 0 only) and prune old ones."""
        if self.rank != 0:
            return None
        payload = {"format": ckpt.FORMAT, "algorithm": self.alg.state_dict(), "iteration": self.iteration,
                   "total_env_steps": self.total_env_steps, "episodes": self.episodes,
                   "update_debt": self._update_debt, "config": to_plain(self.cfg),
                   "obs_spec": ckpt.spec_to_plain(self.obs_spec), "num_actions": self.num_actions,
                   "rng": ckpt.rng_state(), "stats": {k: list(v) for k, v in self._stats.items()},
                   "env_cfg": copy.deepcopy(dict(getattr(self.env, "cfg", {}) or {})), "infos": dict(infos or {}),
                   "env_episodes": self.env.episode_state() if hasattr(self.env, "episode_state") else None,
                   "episode_progress": [self._ep_return.tolist(), self._ep_len.tolist()]}
        path = ckpt.save_atomic(payload, path)
        if self.cfg.save_replay:
            # one file, replaced atomically after the checkpoint it belongs to: a crash in between
            # leaves the previous pair, which resume detects by the iteration
            ckpt.save_atomic({"iteration": self.iteration, "replay": self.replay.state_dict()},
                             path.parent / REPLAY_FILE)
        ckpt.prune(path.parent, self.cfg.keep_checkpoints)
        return path

    def load(self, path: str | os.PathLike, load_optimizer: bool = True) -> dict[str, Any]:
        """Restore networks, optimisers, temperature, counters and RNG state from ``path``."""
        payload = ckpt.load(path, self.obs_spec, self.num_actions, map_location=self.device)
        self._restore(payload, load_optimizer)
        return payload.get("infos", {})

    def resume(self, found: tuple[Path, Mapping[str, Any]] | None = None) -> Path | None:
        """Load the newest good checkpoint of this run (falling back past bad ones); None if none.
        ``found``: that checkpoint already read (``resume_check.check_resume``), not read again."""
        if self.ckpt_dir is None:
            return None
        ckpt.remove_stale_temps(self.ckpt_dir)  # a kill during a save left them
        if found is not None:
            ckpt.check_spaces(found[1], found[0], self.obs_spec, self.num_actions)
        else:
            found = ckpt.load_latest_good(self.ckpt_dir, self.obs_spec, self.num_actions, map_location=self.device)
        if found is None:
            return None
        path, payload = found
        try:
            self._restore(payload, True)
        except (RuntimeError, KeyError, ValueError) as e:  # weights of another shape
            raise ckpt.CheckpointError(f"{path}: does not fit this run's policy ({str(e).splitlines()[0][:300]})") from None
        if self.cfg.save_replay:
            ckpt.load_replay(path.parent / REPLAY_FILE, self.replay, self.iteration)
        if payload.get("env_episodes") is not None and hasattr(self.env, "restore_episode_state"):
            self.env.restore_episode_state(payload["env_episodes"])  # the env states of the save, replayed
            self._ep_return[:], self._ep_len[:] = (torch.tensor(v) for v in payload["episode_progress"])
        return path

    def _restore(self, payload: Mapping[str, Any], load_optimizer: bool) -> None:
        state = dict(payload["algorithm"])
        if not load_optimizer:
            for k in ("critic_optimizer", "actor_optimizer", "alpha_optimizer"):
                state[k] = getattr(self.alg, k).state_dict()
        self.alg.load_state_dict(state)
        self.iteration = int(payload["iteration"])
        self.total_env_steps = int(payload["total_env_steps"])
        self.episodes = int(payload.get("episodes", 0))
        self._update_debt = float(payload.get("update_debt", 0.0))
        for k, v in payload.get("stats", {}).items():
            self._stats[k].extend(v)
        ckpt.set_rng_state(payload["rng"])
        dist_utils.broadcast_module(self.policy)

    def get_inference_policy(self, device: str | torch.device | None = None) -> Callable[[Any], torch.Tensor]:
        """``policy(obs) -> action``: deterministic (tanh of the mean), eval mode, no grad."""
        self.policy.eval()
        if device is not None:
            self.policy.to(device)
        return self.policy.act_inference

    def close(self) -> None:
        if self.logger is not None:
            self.logger.close()
            self.logger = None
