"""``algorithm.compile_encoder``: the compiled encoder passes move the weights as the eager ones do,
share the policy's parameters, and a config that asks for them where inductor cannot build its
kernels is refused with the key named."""
from __future__ import annotations

import pytest
import torch

from policies.rl import compiled
from policies.rl.config import AlgorithmConfig
from tests.rl.helpers import fusion_sac, fusion_sac_batch, one_sgd_update


@pytest.mark.slow
@pytest.mark.skipif(compiled.compiler_problem() is not None, reason="no C++ compiler or Python headers")
def test_the_compiled_update_moves_the_weights_as_the_eager_one():
    batch = fusion_sac_batch()
    eager = one_sgd_update(fusion_sac(random_shift_pad=2), batch)
    alg = fusion_sac(random_shift_pad=2, compile_encoder=True)
    assert alg._encode is not alg.policy.encoder and alg._encode_target is not alg.policy.encoder_target
    compiled_params = one_sgd_update(alg, batch)
    start = [p.detach() for p in fusion_sac().policy.parameters()]
    moved = [(a - b).abs().max().item() for a, b in zip(eager, start)]
    assert sorted(moved)[len(moved) // 2] > 1e-5
    for a, b in zip(compiled_params, eager):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-5)
    # the compiled passes train the policy's own modules: a second update goes on from the first
    losses = alg.update(batch)
    assert losses and all(torch.isfinite(torch.tensor(v)) for v in losses.values())


def test_compile_encoder_without_a_compiler_is_refused_with_its_key(monkeypatch):
    monkeypatch.setattr(compiled, "compiler_problem", lambda: "torch.compile needs a C++ compiler (g++)")
    with pytest.raises(ValueError, match=r"algorithm\.compile_encoder.*C\+\+ compiler"):
        AlgorithmConfig(compile_encoder=True).validate()
    AlgorithmConfig(compile_encoder=False).validate()  # not asked for: not checked
