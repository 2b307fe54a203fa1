"""A command-branched actor (CIL, Codevilla et al. 2018): one action head per high-level command,
the head of the observation's command chosen per sample.

The command is read from the encoder output's state part (the ``state`` sensor's one-hot
``command_follow`` ... ``command_right`` columns, found by name in its layout), so the actor
needs no extra input; every branch sees the same features, and a sample's loss reaches its own
branch only.
"""
from __future__ import annotations

from typing import Sequence

import torch
import torch.nn as nn

from drivesim.roads.route_tracker import COMMANDS
from policies.rl.config import require
from policies.rl.networks import Actor, mlp

COMMAND_COLUMNS = tuple(f"command_{c}" for c in COMMANDS)
ACTOR_BRANCHES = ("none", "command")
FOLLOW = COMMANDS.index("follow")


def command_offset(state_layout: Sequence[str], state_dim: int, encoder_dim: int) -> int:
    """Where the command one-hot starts in the encoder's output (its state is at the end)."""
    layout = list(state_layout)
    require(len(layout) == state_dim, "policy.state_layout",
            f"names {len(layout)} entries but the state has {state_dim}")
    found = [layout.index(c) for c in COMMAND_COLUMNS if c in layout]
    require(len(found) == len(COMMAND_COLUMNS) and found == list(range(found[0], found[0] + len(COMMANDS))),
            "policy.actor_branches", "command branches need the state's command one-hot (route: command or target)")
    return encoder_dim - state_dim + found[0]


#: the state entries the follow branch does not see with ``policy.follow_target=false``
TARGET_COLUMNS = ("target_x", "target_y")


def hidden_from_follow(state_layout: Sequence[str], state_dim: int, encoder_dim: int) -> tuple[int, ...]:
    """Where the target point's columns are in the encoder's output (its state is at the end)."""
    layout = list(state_layout)
    missing = [c for c in TARGET_COLUMNS if c not in layout]
    require(not missing, "policy.follow_target", f"false needs the target point in the state (route: target); "
            f"the state layout {layout} has no {', '.join(missing)}")
    return tuple(encoder_dim - state_dim + layout.index(c) for c in TARGET_COLUMNS)


class BranchedActor(Actor):
    """An :class:`~policies.rl.networks.Actor` with one MLP head per command (``len(COMMANDS)``);
    the follow head sees the encoder output's ``follow_hidden`` columns as 0."""

    def __init__(self, in_dim: int, action_dim: int, hidden: list[int], activation: str,
                 log_std_min: float, log_std_max: float, command_at: int, follow_hidden: Sequence[int] = ()) -> None:
        nn.Module.__init__(self)
        self.heads = nn.ModuleList([mlp(in_dim, hidden, 2 * action_dim, activation) for _ in COMMANDS])
        self.log_std_min, self.log_std_max = log_std_min, log_std_max
        self.command_at = int(command_at)
        self.register_buffer("follow_hidden", torch.as_tensor(list(follow_hidden), dtype=torch.long), persistent=False)

    def command(self, h: torch.Tensor) -> torch.Tensor:
        """(B,) index of COMMANDS of each sample."""
        return h[:, self.command_at:self.command_at + len(self.heads)].argmax(dim=1)

    def output_layers(self) -> list[nn.Linear]:
        return [head[-1] for head in self.heads]

    def raw(self, h: torch.Tensor) -> torch.Tensor:
        """(B, 2A): each sample's own branch's output (the others get no gradient from it). Each
        head runs on its own samples only, so a batch costs one head's pass, not one per command."""
        command = self.command(h)
        out = h.new_zeros(len(h), self.heads[0][-1].out_features)
        for k, head in enumerate(self.heads):
            rows = (command == k).nonzero(as_tuple=True)[0]
            if len(rows):
                x = h[rows]
                if k == FOLLOW and len(self.follow_hidden):
                    x = x.index_fill(1, self.follow_hidden, 0.0)
                out = out.index_copy(0, rows, head(x))
        return out
