"""drivesim-train: train SAC over the fusion model from a YAML config plus dotted overrides.

    drivesim-train lanekeep_cpu experiment.iterations=2000 train.algorithm.batch_size=64
    drivesim-train runs/lanekeep_cpu/config.yaml --resume

The run directory (``experiment.run_dir``/``experiment.name`` or ``--run-dir``) receives
``config.yaml`` (the resolved config), ``checkpoints/``, ``tb/`` (TensorBoard),
``metrics.csv``, ``learning_curve.png`` and, at the end, ``eval.md`` / ``eval.csv``.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any, Mapping

import yaml

from drivesim.cli.output_paths import require_writable
from drivesim.cli.run_lock import lock_or_exit
from drivesim.cli.program import program_parser

CONFIG_DIR = Path(__file__).resolve().parent / "configs"

def resolve_config_path(name: str) -> Path:
    """A path, or the name of a shipped config (``lanekeep_cpu`` -> drivesim/cli/configs/lanekeep_cpu.yaml)."""
    p = Path(name)
    if p.is_file():
        return p
    shipped = CONFIG_DIR / (name if name.endswith(".yaml") else f"{name}.yaml")
    if shipped.is_file():
        return shipped
    known = sorted(q.stem for q in CONFIG_DIR.glob("*.yaml"))
    raise ValueError(f"config: {name!r} is neither a file nor a shipped config (shipped: {known})")


def build_config(path: str | os.PathLike, overrides: list[str]) -> Any:
    """Defaults <- YAML file <- overrides, as a checked :class:`~policies.rl.config.RunConfig`;
    a bad key, type or value raises ValueError naming the dotted key."""
    from policies.rl.config import load_run_config

    return load_run_config(path, overrides)


def make_env(env_cfg: Any, device: Any, seed: int) -> Any:
    """DriveSim ids through the rsl_rl adapter; other gymnasium ids (Pendulum-v1) through GymnasiumVecEnv."""
    env_id = env_cfg.id
    if env_id.startswith("DriveSim-"):
        import drivesim  # noqa: F401  (registers the ids)
        from drivesim.vec_env import RslRlVecEnv

        return RslRlVecEnv(env_id, num_envs=env_cfg.num_envs, device=device, **env_cfg.kwargs)
    from policies.rl.gym_env import GymnasiumVecEnv

    return GymnasiumVecEnv(env_id, num_envs=env_cfg.num_envs, device=device, seed=seed, **env_cfg.kwargs)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    shipped = "shipped configs: " + ", ".join(sorted(q.stem for q in CONFIG_DIR.glob("*.yaml")))
    p = program_parser("drivesim-train", __doc__.strip() + "\n\n" + shipped)
    p.add_argument("config", help="YAML file or shipped config name (lanekeep_cpu, follow_cpu, lanekeep_paper)")
    p.add_argument("overrides", nargs="*", help="dotted overrides key.path=value (values parsed as YAML)")
    p.add_argument("--run-dir", help="run directory (default: experiment.run_dir/experiment.name)")
    resume = p.add_mutually_exclusive_group()
    resume.add_argument("--resume", action="store_true",
                        help="continue from the newest good checkpoint in the run dir (refused if there is none)")
    resume.add_argument("--resume-or-start", action="store_true",
                        help="continue from the newest good checkpoint, or start fresh where there is none "
                             "(a kill-and-resume loop)")
    p.add_argument("--no-eval", action="store_true", help="skip the evaluation table at the end")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (log lines instead)")
    p.add_argument("--print-config", action="store_true",
                   help="print the resolved config (defaults <- file <- overrides) as YAML and exit")
    return p.parse_intermixed_args(argv)  # overrides may come after the flags


def update_thread_warnings(update_threads: int, wait_policy: str, load: float, cores: int) -> list[str]:
    """Why ``train.update_threads`` > 1 would make the updates slower here, if it would: OpenMP's
    passive wait, or cores already busy (``drivesim-bench sac`` measures both)."""
    if update_threads <= 1:
        return []
    out = []
    if wait_policy.upper() == "PASSIVE":
        out.append(f"train.update_threads={update_threads} under OMP_WAIT_POLICY=PASSIVE: sleeping OpenMP workers "
                   "make multi-threaded updates slower than one thread (docs/architecture.md); unset it for training")
    if cores - load < update_threads - 0.5:
        out.append(f"train.update_threads={update_threads} with a load average of {load:.1f} on {cores} cores: "
                   "threads that share busy cores make the updates slower than one thread; "
                   "set train.update_threads=1 beside other work")
    return out


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        cfg = build_config(resolve_config_path(args.config), args.overrides)
    except ValueError as e:
        print(f"drivesim-train: error: {e}", file=sys.stderr)
        return 2
    from policies.rl.config import to_plain

    if args.print_config:
        print(yaml.safe_dump(to_plain(cfg), sort_keys=False), end="")
        return 0
    exp = cfg.experiment
    os.environ.setdefault("OMP_NUM_THREADS", str(exp.torch_threads))
    import torch

    torch.set_num_threads(int(exp.torch_threads))
    for warning in update_thread_warnings(cfg.train.update_threads, os.environ.get("OMP_WAIT_POLICY", ""),
                                          os.getloadavg()[0], os.cpu_count() or 1):
        print(f"drivesim-train: warning: {warning}", file=sys.stderr)
    from policies.rl import distributed as dist_utils
    from policies.rl.runner import OffPolicyRunner

    device = exp.device
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    device = dist_utils.init_from_env(device)
    rank = dist_utils.rank()
    run_dir = Path(args.run_dir or Path(exp.run_dir) / exp.name)
    require_writable("drivesim-train", "--run-dir" if args.run_dir else "experiment.run_dir", run_dir)
    from policies.rl.checkpoint import CheckpointError

    if cfg.train.policy.pretrained:
        from policies.rl.bc_file import BCFileError
        from policies.rl.resume_check import check_pretrained_sensors

        try:
            check_pretrained_sensors(cfg.train.policy.pretrained, cfg.env.kwargs)
        except BCFileError as e:
            print(f"drivesim-train: error: train.policy.pretrained: {e}", file=sys.stderr)
            return 2
    if rank == 0:
        lock_or_exit("drivesim-train", run_dir)  # one training per run directory at a time
    found = None
    resuming = args.resume or args.resume_or_start
    if resuming:  # a checkpoint of another policy shape or sensor suite is refused before the env is built
        from policies.rl.resume_check import check_resume

        try:
            found = check_resume(run_dir / "checkpoints", to_plain(cfg.train.policy), cfg.env.id, cfg.env.kwargs,
                                 required=args.resume)
        except CheckpointError as e:
            print(f"drivesim-train: error: --resume: {e}", file=sys.stderr)
            return 2
    if rank == 0:
        saved = run_dir / "config.yaml"
        if resuming and saved.exists():
            old = yaml.safe_load(saved.read_text())
            if old.get("train", {}).get("policy") != to_plain(cfg.train.policy):
                print(f"drivesim-train: warning: {saved} has another policy config; the checkpoint decides",
                      file=sys.stderr)
        saved.write_text(yaml.safe_dump(to_plain(cfg), sort_keys=False))
    env = None
    try:  # what only the env / networks can check (fusion modalities against the sensors) fails here
        env = make_env(cfg.env, device, seed=cfg.train.seed + rank)
        torch.set_num_threads(int(exp.torch_threads))  # the env set its own count (its torch_threads kwarg)
        runner = OffPolicyRunner(env, cfg.train, run_dir if rank == 0 else None, device)
    except ValueError as e:
        print(f"drivesim-train: error: {e}", file=sys.stderr)
        if env is not None:
            env.close()
        return 2
    if rank != 0:
        runner.ckpt_dir = run_dir / "checkpoints"  # every rank resumes from the same files
    try:
        resumed = runner.resume(found) if found is not None else None  # read once, by check_resume
    except CheckpointError as e:  # what the pre-check could not see (weights of another shape)
        print(f"drivesim-train: error: --resume: {e}", file=sys.stderr)
        env.close()
        return 2
    if resuming and rank == 0:
        print(f"resumed from {resumed} (iteration {runner.iteration}, {runner.total_env_steps} env steps)"
              if resumed else "no usable checkpoint to resume from: starting fresh", flush=True)
    remaining = exp.iterations - runner.iteration
    t0 = time.time()
    if remaining > 0:
        deadline = t0 + 60 * exp.max_minutes if exp.max_minutes else None
        runner.learn(remaining, callback=_progress(runner, exp.iterations, not args.no_progress, deadline,
                                                   quiet=rank != 0))
    wall = time.time() - t0
    if runner.stop_signal:
        if rank == 0:
            print(f"stopped by {runner.stop_signal} at iteration {runner.iteration} ({runner.total_env_steps} env steps);"
                  f" checkpoint saved in {run_dir / 'checkpoints'}; continue with --resume", flush=True)
        runner.close()
        env.close()
        dist_utils.shutdown()
        return 128 + int(getattr(signal, runner.stop_signal))  # the shell's code for a signalled stop
    if rank == 0:
        _summary(runner, cfg, run_dir, wall, evaluate=cfg.eval.enabled and not args.no_eval)
    runner.close()
    env.close()
    dist_utils.shutdown()
    return 0


def _progress(runner: Any, total: int, bar: bool, deadline: float | None = None, quiet: bool = False) -> Any:
    """A tqdm bar over iterations showing return, route completion and steps/s; stops the run
    (returns True) once the wall-clock ``deadline`` has passed."""
    from tqdm import tqdm

    pbar = tqdm(total=total, initial=runner.iteration, unit="it", dynamic_ncols=True, disable=quiet or not bar,
                mininterval=1.0)
    last = [runner.iteration]

    def callback(row: Mapping[str, Any]) -> bool:
        pbar.update(row["iteration"] - last[0])
        last[0] = row["iteration"]
        post = {"ret": f"{row.get('return_mean', float('nan')):.1f}", "sps": f"{row['train_steps_per_s']:.1f}",
                "ups": f"{row['updates_per_s']:.1f}"}
        if "route_completion" in row:
            post["rc"] = f"{row['route_completion']:.0%}"
        pbar.set_postfix(post, refresh=False)
        if not bar and not quiet:
            print(f"it {row['iteration']} steps {row['env_steps']} " + " ".join(f"{k} {v}" for k, v in post.items()),
                  flush=True)
        stop = deadline is not None and time.time() >= deadline
        if row["iteration"] >= total or stop:
            pbar.close()
        return stop

    return callback


def _summary(runner: Any, cfg: Any, run_dir: Path, wall: float, evaluate: bool) -> None:
    row = runner.last_row
    lines = ["", "== drivesim-train summary ==",
             f"iterations {runner.iteration}, env steps {runner.total_env_steps}, updates {runner.alg.num_updates}, "
             f"episodes {runner.episodes}, wall {wall:.0f} s",
             f"steps/s {row.get('train_steps_per_s', 0):.1f} overall ({row.get('env_steps_per_s', 0):.1f} while "
             f"collecting), SAC updates/s {row.get('updates_per_s', 0):.1f}, "
             f"NaN-skipped updates {sum(runner.alg.nan_skips.values())}"]
    if "return_mean" in row:
        lines.append(f"last episodes: return {row['return_mean']:.1f}"
                     + (f", route completion {row['route_completion']:.1%}" if "route_completion" in row else ""))
    print("\n".join(lines), flush=True)
    if evaluate and cfg.env.id.startswith("DriveSim-"):
        from drivesim.evaluation import evaluate_policies, write_tables
        from policies.evaluation import resolve_policy

        ev = cfg.eval
        env_kwargs = {k: v for k, v in cfg.env.kwargs.items() if k not in ("town", "start")}
        env_kwargs.update(ev.env_kwargs)
        if ev.max_episode_steps:
            env_kwargs["max_episode_steps"] = ev.max_episode_steps
        ckpts = sorted((run_dir / "checkpoints").glob("model_*.pt"))
        specs = [("trained", str(ckpts[-1]))] + [(b, b) for b in ev.baselines] if ckpts else []
        policies = {label: resolve_policy(spec, str(runner.device)) for label, spec in specs}
        results = evaluate_policies(policies, cfg.env.id, list(ev.towns), list(ev.starts), ev.episodes,
                                    env_kwargs, video_dir=run_dir / "videos" if ev.video else None,
                                    workers=ev.workers, video_policies=["trained"])
        md, _csv = write_tables(results, list(ev.towns), list(ev.starts), run_dir / "eval")
        print("\n" + md.read_text(), flush=True)
    print(f"checkpoints: {run_dir / 'checkpoints'}\nTensorBoard: tensorboard --logdir {run_dir / 'tb'}\n"
          f"metrics CSV: {run_dir / 'metrics.csv'}\nlearning curve: {run_dir / 'learning_curve.png'}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
