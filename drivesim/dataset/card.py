"""The dataset card: what a dataset holds and what it cost, written beside its shards."""
from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

from drivesim.dataset.shards import list_episodes, read_meta


def dataset_summary(root: str | Path) -> dict[str, Any]:
    """Frames, episodes, tasks, towns, bytes and collection throughput of the shards under ``root``."""
    paths = list_episodes(root)
    metas = [read_meta(p) for p in paths]
    frames = sum(m["steps"] for m in metas)
    seconds = sum(m["collection_seconds"] for m in metas)
    size = sum(p.stat().st_size for p in paths)
    noisy = sum(m["noisy_fraction"] * m["steps"] for m in metas)
    by_expert = sum(m.get("expert_driven_fraction", 1.0) * m["steps"] for m in metas)
    return {"episodes": len(metas), "frames": frames, "bytes_on_disk": size,
            "bytes_per_frame": size / frames if frames else 0.0,
            "tasks": dict(Counter(m["task"] for m in metas)), "towns": dict(Counter(m["town"] for m in metas)),
            "noisy_frame_fraction": noisy / frames if frames else 0.0,
            "drivers": dict(Counter(m.get("driver", "expert") for m in metas)),
            "expert_driven_frame_fraction": by_expert / frames if frames else 0.0,
            "mean_route_completion": sum(m["route_completion"] for m in metas) / len(metas) if metas else 0.0,
            "episodes_with_collision": sum(m["collisions"] > 0 for m in metas),
            "frames_per_s_per_worker": frames / seconds if seconds else 0.0,
            "state_layout": metas[0]["state_layout"] if metas else [],
            "commands": dict(sum((Counter(m.get("command_counts", {})) for m in metas), Counter())),
            "weathers": dict(Counter(weather_kind(m.get("weather", "unrecorded")) for m in metas)),
            "traffic_densities": dict(Counter(_density(m) for m in metas)),
            "takeovers": _takeovers(metas)}


def _takeovers(metas: list[dict[str, Any]]) -> dict[str, float] | None:
    """Expert takeovers of a ``takeover``-mixed DAgger collection, per km of route driven and by
    cause (None: no episode was mixed so)."""
    taken = [m for m in metas if m.get("mixing") == "takeover"]
    if not taken:
        return None
    km = sum(m["route_length_m"] * m["route_completion"] for m in taken) / 1000.0
    total = sum(m["takeovers"] for m in taken)
    causes = {k.removeprefix("takeovers_"): sum(m[k] for m in taken) for k in taken[0] if k.startswith("takeovers_")}
    return {"total": total, "per_km": total / km if km else 0.0, **causes}


def _density(meta: dict[str, Any]) -> str:
    density = meta.get("traffic_density", "unrecorded")
    return "env default" if density is None else str(density)


def weather_kind(weather: Any) -> str:
    """An episode's weather in a word or two, for the card (night before fog before rain)."""
    if weather == "unrecorded":
        return "unrecorded"
    if weather is None:
        return "fixed daylight"
    kinds = [name for name, on in (("night", not 6.0 <= weather["time_of_day_h"] <= 18.0),
                                   ("fog", weather["fog_visibility_m"] > 0), ("rain", weather["rain"] > 0)) if on]
    return "+".join(kinds) or "clear day"


def _shares(counts: dict[str, int]) -> str:
    total = sum(counts.values())
    return ", ".join(f"{k} {v} ({v / total:.0%})" for k, v in counts.items()) if total else "not recorded"


def write_card(root: str | Path, wall_seconds: float, new_episodes: list[Path]) -> dict[str, Any]:
    """``card.json`` and ``card.md`` under ``root``; ``wall_seconds`` is the last collection run's
    wall time, which wrote ``new_episodes`` (its frames/s covers those)."""
    root = Path(root)
    card = dataset_summary(root)
    episodes_this_run = len(new_episodes)
    new_frames = sum(read_meta(p)["steps"] for p in new_episodes)
    card["last_run"] = {"episodes": episodes_this_run, "wall_seconds": wall_seconds,
                        "frames_per_s": new_frames / wall_seconds if wall_seconds and episodes_this_run else 0.0}
    (root / "card.json").write_text(json.dumps(card, indent=2))
    lines = [f"# Dataset card: {root.name}", "",
             "| | |", "|---|---|",
             f"| episodes | {card['episodes']} |", f"| frames | {card['frames']} |",
             f"| bytes on disk | {card['bytes_on_disk'] / 2**20:.1f} MiB ({card['bytes_per_frame'] / 1024:.1f} KiB/frame) |",
             f"| tasks | {', '.join(f'{k} ({v})' for k, v in card['tasks'].items())} |",
             f"| towns | {', '.join(f'{k} ({v})' for k, v in card['towns'].items())} |",
             f"| frames in a noise burst | {card['noisy_frame_fraction']:.1%} |",
             f"| driven by | {', '.join(f'{k} ({v})' for k, v in card['drivers'].items())}; "
             f"the expert's action executed on {card['expert_driven_frame_fraction']:.1%} of the frames |",
             f"| mean route completion | {card['mean_route_completion']:.1%} |",
             f"| episodes with a collision | {card['episodes_with_collision']} |",
             f"| collection, per worker | {card['frames_per_s_per_worker']:.1f} frames/s |",
             f"| last run | {episodes_this_run} episodes in {wall_seconds:.0f} s, "
             f"{card['last_run']['frames_per_s']:.1f} frames/s overall |",
             f"| state layout | {', '.join(card['state_layout'])} |",
             f"| frames per command | {_shares(card['commands'])} |",
             f"| episodes per weather | {_shares(card['weathers'])} |",
             f"| episodes per traffic density | {_shares(card.get('traffic_densities', {}))} |",
             *([f"| expert takeovers | {card['takeovers']['total']} ({card['takeovers']['per_km']:.1f}/km; "
                + ", ".join(f"{k} {v}" for k, v in card["takeovers"].items() if k not in ("total", "per_km")) + ") |"]
               if card.get("takeovers") else []),
             *(["| **privileged** | the state holds the route waypoints: data for a privileged baseline |"]
               if any(n.startswith("waypoint") for n in card["state_layout"]) else []), "",
             "Config: `dataset.yaml`. Shard layout: `drivesim/dataset/shards.py`."]
    (root / "card.md").write_text("\n".join(lines) + "\n")
    return card
