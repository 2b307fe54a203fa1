"""Benchmark suites: fixed, versioned lists of Navigate routes (files in ``drivesim/suites``).

A suite is data, not code: each route names its town, the seed of its route
(`scenes.town.seeded_route`), its weather and traffic density, and the route's length and
start as this code draws them (a fingerprint: if the code's towns or routes change, the suite
is refused until it gets a new version). A result names ``name@version`` and the file's
SHA-256. ``purpose: test`` suites are read only to report results; ``purpose: dev`` suites, on
validation-split towns, are for choosing models.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from drivesim.world.weather import WeatherState, randomize_can_draw
from scenes.configtools import config_error

SUITE_DIR = Path(__file__).resolve().parent.parent / "suites"
PURPOSES = {"test": ("test",), "dev": ("val",)}  # which random-town split each purpose may use
ENV_ID = "DriveSim-Navigate-v0"
WEATHER_KEYS = ("time_of_day_h", "fog_visibility_m", "rain")
ROUTE_KEYS = ("id", "town", "route_seed", "weather", "traffic_density", "length_m", "start_xy")
TOP_KEYS = ("name", "version", "purpose", "description", "route_length_m", "max_episode_steps", "traffic_seeds",
            "weathers", "held_out_weathers", "routes")
FINGERPRINT_TOLERANCE_M = 0.5


@dataclass(frozen=True)
class SuiteRoute:
    id: str
    town: str
    route_seed: int
    weather: str
    traffic_density: float
    length_m: float
    start_xy: tuple[float, float]


@dataclass(frozen=True)
class Suite:
    name: str
    version: int
    purpose: str
    description: str
    route_length_m: tuple[float, float]
    max_episode_steps: int
    traffic_seeds: tuple[int, ...]
    weathers: dict[str, dict[str, float]]
    held_out_weathers: tuple[str, ...]
    routes: tuple[SuiteRoute, ...]
    path: Path
    sha256: str

    @property
    def label(self) -> str:
        return f"{self.name}@{self.version}"

    def route(self, route_id: str) -> SuiteRoute:
        return next(r for r in self.routes if r.id == route_id)

    def reset_options(self, route: SuiteRoute) -> dict[str, Any]:
        """The ``env.reset`` options that put an episode on ``route``."""
        return {"route_seed": route.route_seed}

    def env_kwargs(self, route: SuiteRoute) -> dict[str, Any]:
        """The Navigate kwargs of ``route`` (lights, walkers and lane changes on: Navigate's default)."""
        return {"town": route.town, "route_length": list(self.route_length_m), "traffic_density": route.traffic_density,
                "max_episode_steps": self.max_episode_steps,
                "world": {"weather": {"enabled": True, **self.weathers[route.weather]}}}


def suite_path(name: str) -> Path:
    """A shipped suite's file (``name``) or a YAML path."""
    path = Path(name)
    if path.suffix in (".yaml", ".yml"):
        return path
    shipped = SUITE_DIR / f"{name}.yaml"
    if not shipped.is_file():
        known = sorted(p.stem for p in SUITE_DIR.glob("*.yaml"))
        raise ValueError(f"--suite: no suite {name!r} (shipped: {', '.join(known)}; or a .yaml path)")
    return shipped


def load_suite(name: str) -> Suite:
    """The checked suite ``name`` (shipped name or path): ``ValueError`` naming the first bad key."""
    path = suite_path(name)
    try:
        text = path.read_text()
    except OSError as e:
        raise ValueError(f"--suite: cannot read {path}: {e.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: not YAML ({str(e).splitlines()[0]})") from None
    return _parse(data, path, hashlib.sha256(text.encode()).hexdigest())


def _parse(data: Any, path: Path, digest: str) -> Suite:
    def need(ok: bool, key: str, message: str) -> None:
        if not ok:
            raise config_error(f"{path.name}: {key}", message)

    need(isinstance(data, dict), "suite", "must be a mapping")
    unknown = sorted(set(data) - set(TOP_KEYS))
    need(not unknown, unknown[0] if unknown else "", f"unknown key (valid: {', '.join(TOP_KEYS)})")
    missing = [k for k in TOP_KEYS if k not in data and k != "description"]
    need(not missing, missing[0] if missing else "", "missing")
    need(isinstance(data["name"], str) and data["name"].isidentifier(), "name", "must be an identifier")
    need(isinstance(data["version"], int) and data["version"] >= 1, "version", "must be an integer >= 1")
    need(data["purpose"] in PURPOSES, "purpose", f"must be one of {', '.join(PURPOSES)}, got {data['purpose']!r}")
    lengths = data["route_length_m"]
    need(isinstance(lengths, list) and len(lengths) == 2 and 50 <= lengths[0] <= lengths[1], "route_length_m",
         "must be [min, max] metres, min >= 50")
    need(isinstance(data["max_episode_steps"], int) and data["max_episode_steps"] >= 1, "max_episode_steps",
         "must be an integer >= 1")
    seeds = data["traffic_seeds"]
    need(isinstance(seeds, list) and seeds and all(isinstance(s, int) and s >= 0 for s in seeds)
         and len(set(seeds)) == len(seeds), "traffic_seeds", "must be distinct non-negative integers")
    weathers = _weathers(data["weathers"], need)
    held_out = data["held_out_weathers"]
    need(isinstance(held_out, list) and all(w in weathers for w in held_out), "held_out_weathers",
         f"must name weathers of the suite ({', '.join(weathers)})")
    for name in held_out:
        need(not randomize_can_draw(WeatherState.from_dict(weathers[name])), f"held_out_weathers.{name}",
             "is a weather that world.weather.randomize can draw: training data may hold it")
    for name in (w for w in weathers if w not in held_out):  # a training weather is one training data can hold
        need(randomize_can_draw(WeatherState.from_dict(weathers[name])), f"weathers.{name}",
             "is not held out, but world.weather.randomize never draws it: declare it in held_out_weathers")
    routes = _routes(data["routes"], data["purpose"], weathers, need)
    return Suite(name=data["name"], version=data["version"], purpose=data["purpose"],
                 description=str(data.get("description", "")), route_length_m=(float(lengths[0]), float(lengths[1])),
                 max_episode_steps=data["max_episode_steps"], traffic_seeds=tuple(seeds), weathers=weathers,
                 held_out_weathers=tuple(held_out), routes=routes, path=path, sha256=digest)


def _weathers(raw: Any, need: Any) -> dict[str, dict[str, float]]:
    from drivesim.world.weather import WeatherConfig

    need(isinstance(raw, dict) and raw, "weathers", "must map names to weathers")
    out = {}
    for name, values in raw.items():
        need(isinstance(values, dict) and set(values) <= set(WEATHER_KEYS), f"weathers.{name}",
             f"keys must be among {', '.join(WEATHER_KEYS)}")
        cfg = WeatherConfig(enabled=True, **{k: float(v) for k, v in values.items()})
        try:
            cfg.validate(f"weathers.{name}")
        except ValueError as e:
            need(False, f"weathers.{name}", str(e).split(": ", 1)[-1])
        out[name] = {k: float(getattr(cfg, k)) for k in WEATHER_KEYS}
    return out


def _routes(raw: Any, purpose: str, weathers: dict, need: Any) -> tuple[SuiteRoute, ...]:
    from scenes.presets import PRESETS, resolve_spec, town_split

    need(isinstance(raw, list) and raw, "routes", "must be a non-empty list")
    routes, seen = [], set()
    for i, r in enumerate(raw):
        at = f"routes[{i}]"
        need(isinstance(r, dict) and set(r) == set(ROUTE_KEYS), at,
             f"must have exactly the keys {', '.join(ROUTE_KEYS)}")
        need(isinstance(r["id"], str) and r["id"] not in seen, f"{at}.id", f"must be a unique string, got {r['id']!r}")
        seen.add(r["id"])
        try:
            resolve_spec(r["town"])
        except (ValueError, OSError) as e:
            need(False, f"{at}.town", str(e))
        allowed = PURPOSES[purpose]
        need((purpose == "test" and r["town"] in PRESETS) or town_split(r["town"]) in allowed, f"{at}.town",
             f"{r['town']!r} is not a town a {purpose} suite may use (random towns of the {'/'.join(allowed)} split"
             + (" or a preset)" if purpose == "test" else ")"))
        need(r["weather"] in weathers, f"{at}.weather", f"unknown weather {r['weather']!r}")
        need(isinstance(r["route_seed"], int) and r["route_seed"] >= 0, f"{at}.route_seed", "must be an integer >= 0")
        need(isinstance(r["traffic_density"], (int, float)) and r["traffic_density"] >= 0, f"{at}.traffic_density",
             "must be >= 0")
        need(isinstance(r["start_xy"], list) and len(r["start_xy"]) == 2, f"{at}.start_xy", "must be [x, y]")
        routes.append(SuiteRoute(id=r["id"], town=r["town"], route_seed=r["route_seed"], weather=r["weather"],
                                 traffic_density=float(r["traffic_density"]), length_m=float(r["length_m"]),
                                 start_xy=(float(r["start_xy"][0]), float(r["start_xy"][1]))))
    return tuple(routes)


def verify_routes(suite: Suite) -> None:
    """Each route as this code draws it has the file's length and start (``ValueError`` naming the
    first that does not: the towns or routes changed, and the suite needs a new version)."""
    from drivesim.evaluation.suite_routes import draw

    for route in suite.routes:
        start = draw(route.town, route.route_seed, suite.route_length_m)
        length, (x, y) = start.route.length, start.position
        off = max(abs(length - route.length_m), math.hypot(x - route.start_xy[0], y - route.start_xy[1]))
        if off > FINGERPRINT_TOLERANCE_M:
            raise ValueError(f"suite {suite.label}: route {route.id} is {route.length_m:.1f} m from "
                             f"{list(route.start_xy)} in the file but {length:.1f} m from [{x:.1f}, {y:.1f}] by this "
                             "code: its towns or routes changed, so the suite needs a new version")
