"""Drawing a suite's routes from the lane graphs alone, and writing a new suite file.

    python -m drivesim.evaluation.suite_routes --name test --purpose test \\
        --towns Town01 Town02 Town03 Town04 --random-towns 20 --routes-per-town 2 1 ...

The file this writes is the suite: it is committed, and from then on only read.
"""
from __future__ import annotations

import argparse
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from scenes.town import Start, build_lane_graph, seeded_route


@lru_cache(maxsize=64)
def _graph(town: str) -> Any:
    from scenes.presets import resolve_spec

    return build_lane_graph(resolve_spec(town))


def draw(town: str, route_seed: int, route_length_m: tuple[float, float]) -> Start:
    """The route ``route_seed`` names in ``town`` (the lane graph only: a fraction of a second)."""
    return seeded_route(_graph(town), route_seed, *route_length_m)


def suite_routes(towns: list[tuple[str, int]], weathers: list[str], densities: list[float],
                 route_length_m: tuple[float, float], prefix: str) -> list[dict[str, Any]]:
    """``(town, count)`` → route entries: seeds 0..count-1 per town, weathers and densities
    cycled over the routes in order, each with its fingerprint."""
    out = []
    for town, count in towns:
        for route_seed in range(count):
            start = draw(town, route_seed, route_length_m)
            k = len(out)
            out.append({"id": f"{prefix}-{k:03d}", "town": town, "route_seed": route_seed,
                        "weather": weathers[k % len(weathers)], "traffic_density": densities[k % len(densities)],
                        "length_m": round(float(start.route.length), 1),
                        "start_xy": [round(float(v), 2) for v in start.position]})
    return out


def main(argv: list[str] | None = None) -> int:
    from scenes.presets import split_seeds

    p = argparse.ArgumentParser(prog="python -m drivesim.evaluation.suite_routes", description=__doc__.split("\n\n")[0])
    p.add_argument("--name", required=True)
    p.add_argument("--version", type=int, default=1)
    p.add_argument("--purpose", choices=("test", "dev"), required=True)
    p.add_argument("--description", default="")
    p.add_argument("--towns", nargs="*", default=[], help="preset towns (test suites only)")
    p.add_argument("--preset-routes", type=int, default=2, help="routes per preset town")
    p.add_argument("--random-towns", type=int, default=20, help="random towns of the purpose's split")
    p.add_argument("--random-offset", type=int, default=0, help="first seed of the split to use")
    p.add_argument("--weathers", required=True, help="a YAML file: {weathers: {...}, held_out_weathers: [...]}")
    p.add_argument("--densities", nargs="+", type=float, default=[2.0, 3.0, 4.0])
    p.add_argument("--route-length", nargs=2, type=float, default=[200.0, 500.0])
    p.add_argument("--traffic-seeds", nargs="+", type=int, default=[0, 1, 2])
    p.add_argument("--max-episode-steps", type=int, default=4000)
    p.add_argument("--out", required=True, help="the suite file to write")
    args = p.parse_args(argv)
    weather_file = yaml.safe_load(Path(args.weathers).read_text())
    split = "test" if args.purpose == "test" else "val"
    towns = [(t, args.preset_routes) for t in args.towns]
    towns += [(f"random:{s}", 1) for s in split_seeds(split, args.random_towns, args.random_offset)]
    lengths = (args.route_length[0], args.route_length[1])
    routes = suite_routes(towns, list(weather_file["weathers"]), args.densities, lengths, args.name)
    suite = {"name": args.name, "version": args.version, "purpose": args.purpose, "description": args.description,
             "route_length_m": list(lengths), "max_episode_steps": args.max_episode_steps,
             "traffic_seeds": args.traffic_seeds, **weather_file}
    text = yaml.safe_dump(suite, sort_keys=False, default_flow_style=None, width=120) + "routes:\n" + "".join(
        f"- {yaml.safe_dump(r, sort_keys=False, default_flow_style=True, width=1000).strip()}\n" for r in routes)
    Path(args.out).write_text(f"# drivesim benchmark suite {args.name}@{args.version}: data, not code; see "
                              "drivesim/evaluation/suite.py\n" + text)
    from drivesim.evaluation.suite import load_suite, verify_routes

    verify_routes(load_suite(args.out))
    print(f"wrote {args.out}: {len(routes)} routes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
