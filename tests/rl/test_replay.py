"""Replay storage: compact dtypes, ring behaviour, memory-budget and free-memory refusal."""
from __future__ import annotations

import re

import pytest
import torch

from policies.rl.replay import GiB, ReplayBuffer, available_memory_bytes

SPEC = {"rgb": ((8, 8, 3), torch.uint8), "depth": ((16, 16), torch.float32), "lidar": ((128, 3), torch.float32),
        "state": ((5,), torch.float32)}


def _obs(b: int, fill: float) -> dict[str, torch.Tensor]:
    return {"rgb": torch.full((b, 8, 8, 3), int(fill) % 256, dtype=torch.uint8),
            "depth": torch.full((b, 16, 16), fill), "lidar": torch.full((b, 128, 3), fill),
            "state": torch.full((b, 5), fill + 0.123456)}


def test_compact_storage_and_round_trip():
    buf = ReplayBuffer(SPEC, 2, capacity=10, memory_budget_gb=0.01)
    assert buf.obs["rgb"].dtype == torch.uint8
    assert buf.obs["depth"].dtype == torch.float16 and buf.obs["lidar"].dtype == torch.float16
    assert buf.obs["state"].dtype == torch.float32  # small group keeps full precision
    # 2 x (192 + 256*2 + 384*2 + 5*4) + 4 x (2 + 2)
    assert buf.bytes_per_transition == 2 * (192 + 512 + 768 + 20) + 16
    buf.add(_obs(3, 7.0), torch.ones(3, 2), torch.arange(3.0), _obs(3, 8.0), torch.tensor([0, 1, 0]))
    batch = buf.sample(50)
    assert batch["obs"]["depth"].dtype == torch.float32 and batch["obs"]["rgb"].dtype == torch.uint8
    assert torch.all(batch["obs"]["depth"] == 7.0) and torch.all(batch["next_obs"]["lidar"] == 8.0)
    torch.testing.assert_close(batch["obs"]["state"], torch.full((50, 5), 7.123456))
    assert set(batch["rewards"].flatten().tolist()) <= {0.0, 1.0, 2.0}
    # terminated flag travels with its reward
    assert torch.all((batch["rewards"] == 1.0).float() == batch["terminated"])


def test_ring_overwrites_oldest():
    buf = ReplayBuffer(SPEC, 2, capacity=4, memory_budget_gb=0.01)
    for i in range(6):
        buf.add(_obs(1, float(i)), torch.zeros(1, 2), torch.tensor([float(i)]), _obs(1, float(i)), torch.zeros(1))
    assert len(buf) == 4
    assert sorted(buf.rewards.flatten().tolist()) == [2.0, 3.0, 4.0, 5.0]


def test_capacity_beyond_budget_is_refused_with_numbers():
    per = ReplayBuffer(SPEC, 2, capacity=1, memory_budget_gb=0.01).bytes_per_transition
    fits = int(0.01 * GiB) // per
    with pytest.raises(ValueError, match=r"replay\.capacity") as e:
        ReplayBuffer(SPEC, 2, capacity=fits + 1, memory_budget_gb=0.01)
    msg = str(e.value)
    assert f"{fits + 1} transitions x {per} B" in msg and f"fits {fits}" in msg
    assert ReplayBuffer(SPEC, 2, capacity="auto", memory_budget_gb=0.01).capacity == fits


def test_capacity_beyond_free_memory_is_refused_with_numbers():
    free = available_memory_bytes(torch.device("cpu"))
    big = SPEC | {"rgb": ((320, 320, 3), torch.uint8)}
    per = ReplayBuffer(big, 2, capacity=1, memory_budget_gb=1).bytes_per_transition
    want = free // per + 1000
    with pytest.raises(ValueError, match="does not fit in the") as e:
        ReplayBuffer(big, 2, capacity=want, memory_budget_gb=10_000.0)
    assert re.search(r"[\d.]+ GiB free on cpu", str(e.value))


@pytest.mark.parametrize("key,value", [("capacity", 0), ("capacity", "lots"), ("memory_budget_gb", -1.0),
                                       ("compact_float", "int8")])
def test_bad_values_name_the_key(key, value):
    with pytest.raises(ValueError, match=f"replay.{key}"):
        ReplayBuffer(SPEC, 2, **{key: value})
