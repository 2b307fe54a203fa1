"""SCP (eq. 1-5) and RTA (eq. 6-11)."""
from __future__ import annotations

import math

import pytest
import torch

from policies.fusion import ResidualTripletAttention, SparseChannelPooling


def test_scp_keeps_exactly_k_channels() -> None:
    scp = SparseChannelPooling(32, 8)
    f = torch.randn(5, 32)
    out = scp(f)
    assert out.shape == f.shape
    nonzero = out != 0
    assert (nonzero.sum(-1) == 8).all()
    kept = scp.degree(f).topk(8, dim=-1).indices
    mask = torch.zeros_like(f, dtype=torch.bool).scatter(-1, kept, True)
    assert torch.equal(nonzero, mask)  # the kept channels are the top-k of I_D
    assert (out[~mask] == 0).all()


def test_scp_degree_is_row_sum_of_outer_product() -> None:
    scp = SparseChannelPooling(6, 3)
    f = torch.randn(2, 6)
    importance = scp.alpha(f).unsqueeze(2) * scp.beta(f).unsqueeze(1)  # I = f_a f_b^T, (B, C, C)
    assert torch.allclose(scp.degree(f), importance.sum(-1), atol=1e-6)


def test_scp_gate_values() -> None:
    scp = SparseChannelPooling(6, 2)
    f = torch.randn(3, 6)
    deg = scp.degree(f)
    idx = deg.topk(2, dim=-1).indices
    want = f.gather(-1, idx) * 2 * torch.sigmoid(deg.gather(-1, idx) / math.sqrt(6))
    assert torch.allclose(scp(f).gather(-1, idx), want)


def test_scp_alpha_beta_get_gradients() -> None:
    scp = SparseChannelPooling(16, 4)
    f = torch.randn(8, 16, requires_grad=True)
    scp(f).pow(2).sum().backward()
    for p in (scp.alpha.weight, scp.alpha.bias, scp.beta.weight, scp.beta.bias):
        assert p.grad is not None and p.grad.abs().sum() > 0
    assert f.grad.abs().sum() > 0


def test_scp_rejects_bad_k() -> None:
    with pytest.raises(ValueError, match="scp.k"):
        SparseChannelPooling(8, 9)


def _softmax(row: list[float]) -> list[float]:
    e = [math.exp(v) for v in row]
    return [v / sum(e) for v in e]


def _hand_rta(f: list[list[float]], sign: float) -> list[float]:
    """Eq. 9-11 with plain Python floats: value v, query (v+1)%3, key (v+2)%3."""
    c = len(f[0])
    out: list[float] = []
    for v in range(3):
        q, k, val = f[(v + 1) % 3], f[(v + 2) % 3], f[v]
        for i in range(c):
            w = _softmax([q[i] * k[j] / math.sqrt(c) for j in range(c)])
            a_i = sum(w[j] * val[j] for j in range(c))
            out.append(a_i + sign * val[i])
    return out


@pytest.mark.parametrize("residual, sign", [("subtract", -1.0), ("add", 1.0)])
def test_rta_matches_hand_computation(residual, sign) -> None:
    rta = ResidualTripletAttention([3, 3, 3], 3, residual)
    with torch.no_grad():  # identity projections, so f_varsigma etc. are the inputs themselves
        for p in rta.proj:
            p.weight.copy_(torch.eye(3))
            p.bias.zero_()
    f = [[0.5, -1.0, 2.0], [1.5, 0.25, -0.5], [-2.0, 1.0, 0.75]]
    out = rta([torch.tensor([row]) for row in f])
    assert out.shape == (1, 9)
    assert torch.allclose(out[0], torch.tensor(_hand_rta(f, sign)), atol=1e-6)


def test_rta_eq9_roles_for_gamma() -> None:
    """The third block (value gamma) uses query varsigma and key tau, as eq. 9 writes it."""
    rta = ResidualTripletAttention([4, 5, 6], 4)
    xs = [torch.randn(2, c) for c in (4, 5, 6)]
    fs, ft, fg = (p(x) for p, x in zip(rta.proj, xs))
    attn = torch.softmax(fs.unsqueeze(2) * ft.unsqueeze(1) / 2.0, dim=-1)
    a_gamma = (attn @ fg.unsqueeze(2)).squeeze(2)
    assert torch.allclose(rta(xs)[:, 8:], a_gamma - fg, atol=1e-6)


def test_rta_with_other_modality_counts() -> None:
    one = ResidualTripletAttention([8], 8)
    assert one([torch.randn(2, 8)]).shape == (2, 8)
    two = ResidualTripletAttention([8, 4], 6)
    assert two([torch.randn(2, 8), torch.randn(2, 4)]).shape == (2, 12)
    with pytest.raises(ValueError, match="rta"):
        two([torch.randn(2, 8)])


def test_channel_attention_equals_the_explicit_map_forward_and_backward() -> None:
    """The fused form gives eq. 9's softmax(q k^T / sqrt(C)) v and the same gradients."""
    from policies.fusion.rta import channel_attention

    g = torch.Generator().manual_seed(0)
    qkv = [torch.randn(5, 40, generator=g, dtype=torch.float64, requires_grad=True) for _ in range(3)]
    scale = 40 ** -0.5
    explicit = (torch.softmax(qkv[0].unsqueeze(2) * qkv[1].unsqueeze(1) * scale, -1) @ qkv[2].unsqueeze(2)).squeeze(2)
    grads_explicit = torch.autograd.grad(explicit.sin().sum(), qkv)
    fused = channel_attention(*qkv, scale)
    grads_fused = torch.autograd.grad(fused.sin().sum(), qkv)
    assert torch.allclose(fused, explicit, atol=1e-12)
    for a, b in zip(grads_fused, grads_explicit):
        assert torch.allclose(a, b, atol=1e-12)
