"""n-step returns: the replay sums rewards along each env's episode, stops at its end and at the
newest transition (also after the ring wrapped), and SAC bootstraps with γ^m."""
from __future__ import annotations

import pytest
import torch

from policies.rl.replay import ReplayBuffer

GAMMA = 0.9


def _fill(buf: ReplayBuffer, steps: int, num_envs: int, end_every: dict[int, int]) -> list[list[dict]]:
    """Each env's stream of transitions; obs 'id' = the step x num_envs + env (unique)."""
    streams: list[list[dict]] = [[] for _ in range(num_envs)]
    g = torch.Generator().manual_seed(0)
    for t in range(steps):
        ids = torch.tensor([[float(t * num_envs + e)] for e in range(num_envs)])
        rewards = torch.randn(num_envs, generator=g)
        ended = torch.tensor([(t + 1) % end_every[e] == 0 for e in range(num_envs)])
        terminated = ended & torch.tensor([e == 0 for e in range(num_envs)])  # env 1 is truncated
        buf.add({"id": ids}, torch.zeros(num_envs, 1), rewards, {"id": ids + 0.5}, terminated, ended=ended)
        for e in range(num_envs):
            streams[e].append({"id": float(ids[e]), "r": float(rewards[e]), "ended": bool(ended[e]),
                               "terminated": bool(terminated[e])})
    return streams


def _expected(stream: list[dict], t: int, n: int) -> tuple[float, float, float, float]:
    """(reward sum, discount, next id, terminated) from step t of one env's stream."""
    total, disc, k = 0.0, 1.0, t
    while True:
        total += disc * stream[k]["r"]
        disc *= GAMMA
        if stream[k]["ended"] or k - t + 1 == n or k + 1 == len(stream):
            return total, disc, stream[k]["id"] + 0.5, float(stream[k]["terminated"])
        k += 1


@pytest.mark.parametrize("capacity", [1000, 37])  # 37: the ring wrapped, the oldest are gone
def test_n_step_sums_follow_each_env_and_stop_at_episode_ends_and_the_newest(capacity):
    buf = ReplayBuffer({"id": ((1,), torch.float32)}, 1, capacity=capacity, memory_budget_gb=0.01)
    streams = _fill(buf, 40, 2, end_every={0: 7, 1: 5})
    by_id = {s["id"]: (e, t) for e, st in enumerate(streams) for t, s in enumerate(st)}
    torch.manual_seed(1)
    batch = buf.sample(2000, n_step=3, gamma=GAMMA)
    assert len(set(batch["obs"]["id"].flatten().tolist())) == min(80, capacity)  # every stored one was drawn
    for i in range(2000):
        e, t = by_id[float(batch["obs"]["id"][i])]
        total, disc, nxt, term = _expected(streams[e], t, 3)
        assert float(batch["rewards"][i]) == pytest.approx(total, abs=1e-5)
        assert float(batch["discount"][i]) == pytest.approx(disc, abs=1e-6)
        assert float(batch["next_obs"]["id"][i]) == nxt and float(batch["terminated"][i]) == term


def test_one_step_sampling_is_unchanged_and_has_no_discount():
    buf = ReplayBuffer({"id": ((1,), torch.float32)}, 1, capacity=100, memory_budget_gb=0.01)
    _fill(buf, 10, 1, end_every={0: 4})
    batch = buf.sample(50)
    assert "discount" not in batch
    torch.testing.assert_close(batch["next_obs"]["id"], batch["obs"]["id"] + 0.5)


def test_recorded_episodes_added_with_stride_one_sum_along_the_recording():
    buf = ReplayBuffer({"id": ((1,), torch.float32)}, 1, capacity=100, memory_budget_gb=0.01)
    ids = torch.arange(6.0).unsqueeze(-1)
    ended = torch.tensor([0, 0, 1, 0, 0, 1.0])  # two recorded episodes of three steps
    buf.add({"id": ids}, torch.zeros(6, 1), torch.ones(6), {"id": ids + 0.5}, torch.zeros(6), ended=ended, stride=1)
    batch = buf.sample(200, n_step=5, gamma=GAMMA)
    for i in range(200):
        k = int(batch["obs"]["id"][i])
        m = 3 - k % 3  # steps left in its episode
        assert float(batch["rewards"][i]) == pytest.approx(sum(GAMMA ** j for j in range(m)))
        assert float(batch["next_obs"]["id"][i]) == k + m - 1 + 0.5


def test_sac_bootstraps_an_n_step_batch_with_its_discount():
    from policies.rl.networks import SACActorCritic
    from policies.rl.sac import SAC

    alg = SAC(SACActorCritic({"state": ((3,), torch.float32)}, 1, fusion=None), "cpu", gamma=GAMMA)
    h, r, term = torch.randn(4, 3), torch.randn(4, 1), torch.tensor([[0.0], [1.0], [0.0], [0.0]])
    disc = torch.tensor([[GAMMA], [GAMMA ** 2], [GAMMA ** 3], [GAMMA ** 3]])
    torch.manual_seed(0)
    one = alg.td_target_from_features(r, term, h)
    torch.manual_seed(0)
    n = alg.td_target_from_features(r, term, h, disc)
    v = (one - r) / GAMMA  # the bootstrapped value, the same draw of a'
    torch.testing.assert_close(n, r + disc * (1 - term) * v)
    assert float(n[1]) == pytest.approx(float(r[1]))  # terminated: no bootstrap


def test_the_runner_marks_episode_ends_truncations_included_and_trains_with_n_step():
    from policies.rl import GymnasiumVecEnv, OffPolicyRunner
    from tests.rl.conftest import pendulum_cfg

    env = GymnasiumVecEnv("Pendulum-v1", num_envs=2, seed=3)  # episodes end by truncation at 200 steps
    runner = OffPolicyRunner(env, pendulum_cfg(learning_starts=300, random_steps=100, algorithm={"n_step": 3}),
                             None, "cpu")
    runner.learn(201)
    buf = runner.replay
    assert runner.alg.num_updates > 0 and int(buf.terminated[:402].sum()) == 0
    assert buf.ended[:402].flatten().nonzero().flatten().tolist() == [398, 399]  # step 200 of both envs
    assert set(buf.stride[:402].tolist()) == {2}
