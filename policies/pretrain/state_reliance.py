"""How much a BC model's action rests on each entry of its state vector: permutation importance.

A policy that is handed its own car's steering angle or acceleration can imitate the expert by
repeating what it did a moment ago, since an expert's actions change slowly: the copycat
shortcut (Wen et al. 2020) behind "keeps accelerating into the bend" and "stays stopped". Offline
the shortcut fits the labels; in closed loop it feeds the policy's own errors back to it. Each
ego entry (and the route signal as one block) is shuffled across frames, which keeps its
marginal distribution but breaks its link to the frame, and the change of the predicted action
is measured: a pedal that moves more for the acceleration entry than for everything the sensors
see is a model that reads its own pedal back.
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
import torch

from drivesim.sensors.config import EGO_ENTRIES
from policies.pretrain.driving import DrivingDataset
from policies.pretrain.driving_model import DrivingModel
from policies.pretrain.driving_train import predictions

MAX_FRAMES = 4096  # frames drawn (seeded) for the shuffled passes: one prediction pass per block
ROUTE_BLOCK = "route signal"


def state_blocks(layout: Sequence[str]) -> dict[str, list[int]]:
    """block name -> state columns: each ego entry alone, then every other entry as one block
    (the target point, command and junction distance: what the route plan tells the driver)."""
    blocks = {name: [i] for i, name in enumerate(layout) if name in EGO_ENTRIES}
    rest = [i for i, name in enumerate(layout) if name not in EGO_ENTRIES]
    if rest:
        blocks[ROUTE_BLOCK] = rest
    return blocks


class _Frames:
    """Drawn frames of a dataset with one state block replaced, as :func:`predictions` reads them."""

    random_shift_pad = 0

    def __init__(self, obs: dict[str, torch.Tensor], action: torch.Tensor):
        self.obs, self.action = obs, action

    def __len__(self) -> int:
        return len(self.action)

    def batch(self, index: torch.Tensor) -> tuple[dict[str, torch.Tensor], torch.Tensor, dict[str, torch.Tensor]]:
        return {g: v[index] for g, v in self.obs.items()}, self.action[index], {}


def state_reliance(model: DrivingModel, ds: DrivingDataset, layout: Sequence[str],
                   seed: int = 0) -> dict[str, dict[str, Any]]:
    """block -> {frames, steer_change, pedal_change (mean |action shuffled - action as recorded|),
    steer_mae, pedal_mae (against the expert, shuffled)}, with an ``as recorded`` row first, on at
    most :data:`MAX_FRAMES` frames of ``ds``. ``layout`` names the columns of ``ds``'s state; {}
    without a state or a layout (older data that does not name its columns)."""
    if "state" not in ds.obs or not layout:
        return {}
    if len(layout) != ds.obs["state"].shape[1]:
        raise ValueError(f"state layout names {len(layout)} entries, the data's state has "
                         f"{ds.obs['state'].shape[1]}")
    rng = np.random.default_rng(seed)
    n = len(ds)
    index = torch.as_tensor(np.sort(rng.choice(n, size=min(n, MAX_FRAMES), replace=False)))
    obs, expert = ds.frames(index), ds.action[index]
    base, _ = predictions(model, _Frames(obs, expert))
    expert_np = expert.numpy()
    out = {"as recorded": _row(base, base, expert_np)}
    state = obs["state"]
    for block, cols in state_blocks(layout).items():
        shuffled = state.clone()
        order = torch.as_tensor(rng.permutation(len(state)))
        shuffled[:, cols] = state[order][:, cols]
        action, _ = predictions(model, _Frames({**obs, "state": shuffled}, expert))
        out[block] = _row(action, base, expert_np)
    return out


def _row(action: np.ndarray, base: np.ndarray, expert: np.ndarray) -> dict[str, Any]:
    return {"frames": len(action),
            "steer_change": float(np.abs(action[:, 0] - base[:, 0]).mean()),
            "pedal_change": float(np.abs(action[:, 1] - base[:, 1]).mean()),
            "steer_mae": float(np.abs(action[:, 0] - expert[:, 0]).mean()),
            "pedal_mae": float(np.abs(action[:, 1] - expert[:, 1]).mean())}


COLUMNS = (("frames", "frames", "{}"), ("steer_change", "steering change", "{:.3f}"),
           ("pedal_change", "pedal change", "{:.3f}"), ("steer_mae", "steer MAE", "{:.3f}"),
           ("pedal_mae", "pedal MAE", "{:.3f}"))


def markdown(results: Mapping[str, dict[str, dict[str, Any]]]) -> str:
    """One table per dataset: a row per shuffled block."""
    lines = []
    for data, table in results.items():
        if not table:
            continue
        lines += [f"## {data}: each state entry shuffled across frames", "",
                  "| shuffled | " + " | ".join(h for _, h, _ in COLUMNS) + " |", "|---|" + "---|" * len(COLUMNS)]
        for block, row in table.items():
            lines.append(f"| {block} | " + " | ".join(fmt.format(row[k]) for k, _, fmt in COLUMNS) + " |")
        lines.append("")
    return "\n".join(lines)
