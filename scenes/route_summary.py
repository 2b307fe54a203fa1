"""Each start's route in a few numbers: its length, and the junctions it crosses with the
high-level command there (CARLA's left / straight / right) and where along the route each lies,
as a fraction of its length (the route completion at which a policy reaches it)."""
from __future__ import annotations

from typing import Sequence

from scenes.presets import resolve_spec
from scenes.town import build_town


def route_rows(towns: Sequence[str]) -> list[dict]:
    """One row per (town, start): length (m), the junctions as ``turn@fraction`` and the fraction
    of the first junction of each turn (None where the route has none)."""
    rows = []
    for name in towns:
        town = build_town(resolve_spec(name))
        for k, start in enumerate(town.starts, start=1):
            length = start.route.length
            junctions = [(s_in / length, turn) for s_in, _, turn in start.route.junctions()]
            row = {"town": name, "start": k, "length_m": round(length, 1),
                   "junctions": " ".join(f"{turn}@{frac:.2f}" for frac, turn in junctions)}
            for turn in ("left", "straight", "right"):
                row[f"first_{turn}"] = next((round(f, 3) for f, t in junctions if t == turn), None)
            rows.append(row)
    return rows
