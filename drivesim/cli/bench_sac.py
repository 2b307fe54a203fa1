"""Benchmark one SAC update of a training config: updates/s of variants side by side.

Builds the config's policy on its observation layout (from the sensor config; nothing is
rendered), fills a synthetic replay batch, and times ``SAC.update`` for each variant in turn,
interleaved over ``--rounds`` rounds so that machine noise hits every variant alike. Variants are
dotted overrides of ``train.policy`` / ``train.algorithm`` (``base`` = the config as shipped).
``drivesim-bench sac ...`` calls :func:`main`.

    drivesim-bench sac lanekeep_cpu
    drivesim-bench sac lanekeep_cmd_cpu --variant frozen=train.policy.freeze_encoder=true

A frozen-encoder variant is timed twice: on observations (one gradient-free encoder pass over
s and s') and on stored features (the runner's feature replay: the MLP heads only). A trained
encoder with LiDAR is timed twice too: computing the clouds' sampling and grouping in the
update, and reading them from the batch (the runner's replay stores them). ``--obs`` gives the
observation layout where drivesim's sensor stack (SAPIEN) is not installed. ``--textbook`` adds a
twin of every variant that runs the textbook forms of the update's fast paths
(:mod:`policies.rl.textbook_forms`), so a speed-up is measured side by side in one process.
"""
from __future__ import annotations

import contextlib
import statistics
import sys
import time
from typing import Any, Sequence

import torch
from torch.utils.flop_counter import FlopCounterMode

from policies.rl.networks import FEATURES
from policies.rl.textbook_forms import textbook_forms
from drivesim.cli.program import program_parser

TEXTBOOK = " (textbook forms)"

DEFAULT_VARIANTS = ["train_encoder_loop_adam=train.policy.freeze_encoder=false,train.algorithm.fused_adam=false",
                    "train_encoder=train.policy.freeze_encoder=false", "frozen_encoder=train.policy.freeze_encoder=true"]


def observation_spec(sensors: dict[str, Any]) -> dict[str, tuple[tuple[int, ...], torch.dtype]]:
    """Per-env observation shapes of a sensor config (the env's layout), without building an env."""
    from drivesim.sensors.suite import SensorSuiteConfig

    suite = SensorSuiteConfig.from_dict(sensors)
    spec: dict[str, tuple[tuple[int, ...], torch.dtype]] = {}
    if suite.rgb.enabled:
        spec["rgb"] = ((suite.rgb.height, suite.rgb.width, 3), torch.uint8)
    if suite.depth.enabled:
        spec["depth"] = ((suite.depth.height, suite.depth.width), torch.float32)
    if suite.lidar.enabled:
        spec["lidar"] = ((suite.lidar.num_points, 3), torch.float32)
    if suite.state.enabled:
        spec["state"] = ((suite.state.dim,), torch.float32)
    return spec


def format_spec(spec: dict[str, tuple[tuple[int, ...], torch.dtype]]) -> str:
    """``spec`` as ``--obs`` takes it: ``rgb=64x64x3:uint8 depth=64x64 ...``."""
    return " ".join(f"{k}={'x'.join(map(str, shape))}{':uint8' if dtype == torch.uint8 else ''}"
                    for k, (shape, dtype) in spec.items())


def parse_spec(items: list[str]) -> dict[str, tuple[tuple[int, ...], torch.dtype]]:
    """``--obs NAME=AxB[:uint8]`` items as an observation layout; a malformed item raises
    ValueError naming it."""
    spec = {}
    for item in items:
        name, _, rest = item.partition("=")
        shape, _, dtype = rest.partition(":")
        try:
            dims = tuple(int(d) for d in shape.split("x"))
        except ValueError:
            dims = ()
        if not name or not dims or min(dims) < 1 or dtype not in ("", "uint8", "float32"):
            raise ValueError(f"--obs {item!r}: expected NAME=AxB[xC][:uint8|:float32], e.g. rgb=64x64x3:uint8")
        spec[name] = (dims, torch.uint8 if dtype == "uint8" else torch.float32)
    return spec


def synthetic_batch(spec: dict[str, Any], batch: int, num_actions: int, seed: int = 0) -> dict[str, Any]:
    g = torch.Generator().manual_seed(seed)

    def obs() -> dict[str, torch.Tensor]:
        out = {}
        for k, (shape, dtype) in spec.items():
            if dtype == torch.uint8:
                out[k] = torch.randint(0, 256, (batch, *shape), dtype=dtype, generator=g)
            else:
                out[k] = torch.rand(batch, *shape, generator=g) * (40.0 if k == "depth" else 10.0)
        return out

    return {"obs": obs(), "next_obs": obs(), "actions": torch.rand(batch, num_actions, generator=g) * 2 - 1,
            "rewards": torch.randn(batch, 1, generator=g), "terminated": torch.zeros(batch, 1)}


def to_device(batch: Any, device: torch.device) -> Any:
    """``batch`` (nested dicts of tensors) on ``device``."""
    if isinstance(batch, dict):
        return {k: to_device(v, device) for k, v in batch.items()}
    return batch.to(device)


def synchronize(device: torch.device) -> None:
    """Wait for the device's queued work, so a timer stops when the update has run."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def build(config: str, overrides: list[str], device: str = "cpu", spec: dict[str, Any] | None = None) -> Any:
    """SAC of ``config`` with ``overrides`` on ``device``, and its observation layout: ``spec``, or
    the one of the config's sensors (which needs drivesim's sensor stack, SAPIEN included)."""
    from policies.rl.networks import SACActorCritic
    from policies.rl.sac import SAC
    from drivesim.cli.train import build_config, resolve_config_path

    cfg = build_config(resolve_config_path(config), overrides)
    spec = spec or observation_spec(cfg.env.kwargs.get("sensors", {}))
    from policies.rl.config import section_kwargs

    _, pkw = section_kwargs(cfg.train.policy)
    _, akw = section_kwargs(cfg.train.algorithm)
    if pkw.get("actor_branches", "none") != "none" and not pkw.get("state_layout"):
        # the runner takes it from the env; here it comes from the sensor config alone
        from drivesim.sensors.suite import SensorSuiteConfig

        pkw["state_layout"] = tuple(SensorSuiteConfig.from_dict(cfg.env.kwargs.get("sensors", {})).state.layout())
    policy = SACActorCritic(spec, 2, **pkw)
    return SAC(policy, device, **akw), spec


def main(argv: Sequence[str] | None = None) -> int:
    p = program_parser("drivesim-bench sac", __doc__)
    p.add_argument("config", help="a training config (file or shipped name)")
    p.add_argument("--variant", action="append", metavar="NAME=OVERRIDE[,OVERRIDE]",
                   help=f"a variant (repeatable); default: {' '.join(DEFAULT_VARIANTS)}")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--updates", type=int, default=5, help="updates timed per variant and round")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--device", default="cpu", help="where the update runs: cpu, cuda or cuda:N")
    p.add_argument("--obs", action="append", metavar="NAME=AxB[:uint8]",
                   help="the observation layout instead of the config's sensors (repeatable), for a machine "
                        "without SAPIEN; the report's first line prints the layout a config gives")
    p.add_argument("--no-pretrained", action="store_true",
                   help="ignore train.policy.pretrained (random weights: same cost)")
    p.add_argument("--textbook", action="store_true",
                   help="also time each variant with the textbook forms of RTA's attention and the random shift")
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    try:
        given_layout = parse_spec(args.obs) if args.obs else None
    except ValueError as e:
        p.error(str(e))
    variants = {}
    for item in args.variant or DEFAULT_VARIANTS:
        name, _, over = item.partition("=")
        overrides = [o for o in over.split(",") if o]
        if args.no_pretrained:
            overrides += ["train.policy.pretrained=null", "train.policy.pretrained_actor=false"]
        variants[name] = build(args.config, overrides, args.device, given_layout)
    batches = {name: to_device(synthetic_batch(spec, alg.batch_size, 2), device)
               for name, (alg, spec) in variants.items()}
    for name in [n for n, (alg, _) in variants.items() if alg.policy.freeze_encoder]:
        # what the runner's feature replay hands the update: the frozen encoder's output
        alg, spec = variants[name]
        with torch.no_grad():
            feats = {key: {FEATURES: alg.policy.encoder(batches[name][key])} for key in ("obs", "next_obs")}
        variants[f"{name} (stored features)"] = (alg, spec)
        batches[f"{name} (stored features)"] = {**batches[name], **feats}
    for name in [n for n, (alg, _) in variants.items() if not alg.policy.freeze_encoder]:
        # what the runner's replay hands the update: the clouds' sampling and grouping stored
        alg, spec = variants[name]
        if alg.policy.encoder.precomputable(spec):
            variants[f"{name} (stored geometry)"] = (alg, spec)
            batches[f"{name} (stored geometry)"] = {
                **batches[name], **{key: alg.policy.encoder.with_precomputed(batches[name][key])
                                    for key in ("obs", "next_obs")}}

    if args.textbook:
        for name in list(variants):
            variants[name + TEXTBOOK], batches[name + TEXTBOOK] = variants[name], batches[name]

    def forms(name: str) -> contextlib.AbstractContextManager:
        return textbook_forms() if name.endswith(TEXTBOOK) else contextlib.nullcontext()

    times: dict[str, list[float]] = {name: [] for name in variants}
    flops: dict[str, int] = {}
    for name, (alg, _) in variants.items():  # warm-up (compiling, if asked), then the work counted once
        with forms(name):
            alg.update(batches[name])
        with forms(name), FlopCounterMode(display=False) as counter:
            alg.update(batches[name])
        flops[name] = counter.get_total_flops()
    for _ in range(args.rounds):
        for name, (alg, _) in variants.items():
            with forms(name):
                synchronize(device)
                t0 = time.perf_counter()
                for _ in range(args.updates):
                    alg.update(batches[name])
                synchronize(device)
                times[name].append((time.perf_counter() - t0) / args.updates)
    base = statistics.median(next(iter(times.values())))
    print(f"SAC update of {args.config} on {device}, batch {next(iter(variants.values()))[0].batch_size}, "
          f"{args.threads} thread(s), "
          f"{args.rounds} interleaved rounds x {args.updates} updates; observations: "
          f"{format_spec(next(iter(variants.values()))[1])}")
    print("| variant | ms / update (median) | min | updates/s | speed-up | GFLOP / update | GFLOP/s |\n"
          "|---|---|---|---|---|---|---|")
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"| {name} | {1000 * med:.0f} | {1000 * min(ts):.0f} | {1 / med:.2f} | {base / med:.2f}x "
              f"| {flops[name] / 1e9:.2f} | {flops[name] / med / 1e9:.1f} |")
    print("GFLOP: the matrix products, convolutions and attention torch's FlopCounterMode counts; the rest of an "
          "update (norms, pools, gathers, element-wise) moves memory and is not in it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
