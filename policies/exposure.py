"""What a policy saw while it learnt: the towns and weathers of its training and selection data.

A BC file records it when it is written (``trained_on``, from its episodes' shards); a SAC
checkpoint adds its own training env to what its BC start and prior data saw. A benchmark suite
reads it to tell held-out routes from seen ones. ``None`` where a file predates the record or
a source cannot be read: then nothing can be said, and the suite says so.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

UNRECORDED = "unrecorded"  # an episode written before shards recorded their weather


def episodes_exposure(train: Iterable[Path], selection: Iterable[Path] = ()) -> dict[str, Any]:
    """``{"towns", "weathers", "selection_towns"}`` of episode shards: towns sorted, weathers the
    distinct ``[hour, fog m, rain]`` (``"daylight"``: weather off; :data:`UNRECORDED`)."""
    from drivesim.dataset.shards import read_meta

    towns, weathers = set(), set()
    for path in train:
        meta = read_meta(path)
        towns.add(meta["town"])
        weathers.add(_weather_key(meta.get("weather", UNRECORDED)))
    chosen = {read_meta(path)["town"] for path in selection}
    return {"towns": sorted(towns), "weathers": sorted(weathers, key=str), "selection_towns": sorted(chosen)}


def _weather_key(weather: Any) -> Any:
    if weather == UNRECORDED:
        return UNRECORDED
    if weather is None:
        return "daylight"
    return (float(weather["time_of_day_h"]), float(weather["fog_visibility_m"]), float(weather["rain"]))


def merge(*parts: dict[str, Any] | None) -> dict[str, Any] | None:
    """The union of exposures; None if any part is unknown."""
    if any(p is None for p in parts):
        return None
    out: dict[str, set] = {"towns": set(), "weathers": set(), "selection_towns": set()}
    for p in parts:
        for key in out:
            out[key] |= {tuple(w) if isinstance(w, list) else w for w in p.get(key, [])}
    return {k: sorted(v, key=str) for k, v in out.items()}


def training_exposure(spec: str) -> dict[str, Any] | None:
    """The exposure of a policy spec: ``{}``-like for the baselines, None when unknown."""
    if spec in ("expert", "random"):
        return {"towns": [], "weathers": [], "selection_towns": []}
    from policies.evaluation import checkpoint_files, is_bc_file
    from policies.rl.bc_file import read_bc_file

    path = Path(spec)
    if path.is_file() and is_bc_file(path):
        return read_bc_file(path).get("trained_on")
    from policies.safe_files import load_torch_data

    payload = load_torch_data(checkpoint_files(spec)[0], map_location="cpu")
    env_cfg, cfg = payload.get("env_cfg", {}), payload.get("config", {})
    town = env_cfg.get("town", "Town01")
    towns = list(town) if isinstance(town, (list, tuple)) else [town]  # a pool trains on each of its towns
    own = {"towns": towns, "weathers": [_env_weather(env_cfg)], "selection_towns": []}
    parts = [own]
    pretrained = (cfg.get("policy") or {}).get("pretrained")
    if pretrained:
        parts.append(read_bc_file(pretrained).get("trained_on") if Path(pretrained).is_file() else None)
    for data in (cfg.get("prior_data") or {}).get("paths") or []:
        shards = sorted(Path(data).rglob("*.h5")) if Path(data).is_dir() else []
        parts.append(episodes_exposure(shards) if shards else None)
    return merge(*parts)


def _env_weather(env_cfg: dict[str, Any]) -> Any:
    """The weather a training env drove in: "randomized" (Navigate's default, or ``randomize``),
    "daylight" (weather off) or the fixed ``[hour, fog, rain]``."""
    given = dict((env_cfg.get("world") or {}).get("weather") or {})
    navigate = str(env_cfg.get("env_id", "")).startswith("DriveSim-Navigate")
    if given.get("randomize") or (navigate and set(given) <= {"enabled"} and given.get("enabled", True)):
        return "randomized"
    if not given.get("enabled", navigate):
        return "daylight"
    return _weather_key({"time_of_day_h": 12.0, "fog_visibility_m": 0.0, "rain": 0.0, **given})


def _same_light(hour_a: float, hour_b: float) -> bool:
    """Two hours light a scene alike: within half an hour, or both with the sun below the horizon
    (daylight 0 renders every such hour the same, so 20 h is 23 h's night)."""
    from drivesim.world.weather import WeatherState

    dark = [WeatherState(h, float("inf"), 0.0).daylight == 0.0 for h in (hour_a, hour_b)]
    return abs(hour_a - hour_b) <= 0.5 or all(dark)


def town_seen(exposure: dict[str, Any], town: str) -> bool:
    """Whether a policy of ``exposure`` trained or was selected on ``town``."""
    return town in exposure["towns"] or town in exposure["selection_towns"]


def seen_by(exposure: dict[str, Any] | None, town: str, weather: dict[str, float]) -> list[str]:
    """Why a route in ``town`` and ``weather`` is not held out for a policy of ``exposure``:
    ``["town", "weather"]`` or a part of them, ``["unknown"]`` when nothing is recorded."""
    if exposure is None:
        return ["unknown"]
    why = ["town"] if town_seen(exposure, town) else []
    key = _weather_key(weather)
    for w in exposure["weathers"]:
        if w in (UNRECORDED, "randomized"):
            from drivesim.world.weather import WeatherState, randomize_can_draw

            if w == UNRECORDED or randomize_can_draw(WeatherState.from_dict(weather)):
                why.append("weather")
                break
        elif w != "daylight" and _same_light(w[0], key[0]) and all(
                abs(a - b) <= tol for a, b, tol in zip(w[1:], key[1:], (2.0, 0.05))):
            why.append("weather")
            break
        elif w == "daylight" and key == (12.0, 0.0, 0.0):
            why.append("weather")
            break
    return why
