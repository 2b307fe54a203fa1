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
    # 2 x (192 + 256*2 + 384*2 + 5*4) + 4 x (2 actions + reward, terminated, ended, stride)
    assert buf.bytes_per_transition == 2 * (192 + 512 + 768 + 20) + 24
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


def _filled(capacity: int, n: int) -> ReplayBuffer:
    buf = ReplayBuffer(SPEC, 2, capacity=capacity, memory_budget_gb=0.01)
    for i in range(n):
        buf.add(_obs(1, float(i)), torch.full((1, 2), float(i)), torch.tensor([float(i)]), _obs(1, i + 0.5),
                torch.tensor([i % 2]))
    return buf


@pytest.mark.parametrize("n", [3, 9])  # partly filled, and wrapped around the ring
def test_state_dict_round_trip_keeps_every_transition(n):
    src = _filled(6, n)
    dst = ReplayBuffer(SPEC, 2, capacity=6, memory_budget_gb=0.01)
    dst.load_state_dict(src.state_dict())
    assert len(dst) == len(src) == min(n, 6)
    assert sorted(dst.rewards[: len(dst)].flatten().tolist()) == sorted(src.rewards[: len(src)].flatten().tolist())
    k = int(torch.nonzero(dst.rewards.flatten() == float(n - 1))[0])
    assert torch.all(dst.next_obs["depth"][k] == float(n - 1) + 0.5) and dst.terminated[k].item() == (n - 1) % 2
    # the newest transition was written last: the next write goes after it
    dst.add(_obs(1, 99.0), torch.zeros(1, 2), torch.tensor([99.0]), _obs(1, 99.0), torch.zeros(1))
    assert 99.0 in dst.rewards.flatten().tolist() and float(n - 1) in dst.rewards.flatten().tolist()


def test_state_dict_into_a_smaller_buffer_keeps_the_newest_and_other_spec_is_refused():
    src = _filled(8, 11)
    small = ReplayBuffer(SPEC, 2, capacity=3, memory_budget_gb=0.01)
    small.load_state_dict(src.state_dict())
    assert sorted(small.rewards.flatten().tolist()) == [8.0, 9.0, 10.0]
    other = ReplayBuffer({**SPEC, "state": ((6,), torch.float32)}, 2, capacity=8, memory_budget_gb=0.01)
    with pytest.raises(ValueError, match="observation spec"):
        other.load_state_dict(src.state_dict())
