"""FlatParameters: the same arithmetic as Adam and clip_grad_norm_ on separate parameters, in one buffer."""

from __future__ import annotations

import copy

import pytest
import torch

from algorithms.common.flat_params import FlatParameters, flatten_adam_state
from algorithms.common.networks import mlp


def _nets(seed: int = 0) -> tuple[torch.nn.Sequential, torch.nn.Sequential]:
    torch.manual_seed(seed)
    return mlp(7, (64, 32), 5), mlp(7, (64, 32), 1)


def _loss(actor, critic, x):
    return 10.0 * actor(x).square().mean() + 30.0 * critic(x).square().mean()


def test_flat_steps_match_separate_parameters():
    ref_a, ref_c = _nets()
    flat_a, flat_c = copy.deepcopy(ref_a), copy.deepcopy(ref_c)
    ref_opt = torch.optim.Adam([*ref_a.parameters(), *ref_c.parameters()], lr=1e-2, eps=1e-5)
    flat = FlatParameters([flat_a, flat_c])
    flat_opt = torch.optim.Adam([flat.flat], lr=1e-2, eps=1e-5)
    x = torch.randn(128, 7) * 5.0
    for step in range(5):
        ref_opt.zero_grad()
        _loss(ref_a, ref_c, x).backward()
        ref_norms = [torch.nn.utils.clip_grad_norm_(net.parameters(), 0.5) for net in (ref_a, ref_c)]
        ref_opt.step()
        flat.zero_grad()
        _loss(flat_a, flat_c, x).backward()
        norms = [flat.clip_grad_norm_(k, 0.5) for k in (0, 1)]
        flat_opt.step()
        for got, want in zip(norms, ref_norms, strict=True):
            assert float(got) == pytest.approx(float(want), rel=1e-5)
            assert step > 0 or float(want) > 0.5  # the clip did act
    for net, ref in ((flat_a, ref_a), (flat_c, ref_c)):
        for p, q in zip(net.parameters(), ref.parameters(), strict=True):
            torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)
    # the modules' parameters are views of the buffer: a state_dict load writes into it
    flat_a.load_state_dict(ref_a.state_dict())
    start, stop = flat.segments[0]
    torch.testing.assert_close(flat.flat.data[start:stop], torch.cat([p.reshape(-1) for p in ref_a.parameters()]))


def test_flatten_adam_state_resumes_an_old_per_layer_optimizer():
    ref_a, ref_c = _nets(1)
    params = [*ref_a.parameters(), *ref_c.parameters()]
    ref_opt = torch.optim.Adam(params, lr=1e-2)
    x = torch.randn(64, 7)
    ref_opt.zero_grad()
    _loss(ref_a, ref_c, x).backward()
    ref_opt.step()
    saved = copy.deepcopy(ref_opt.state_dict())
    flat_a, flat_c = copy.deepcopy(ref_a), copy.deepcopy(ref_c)
    flat = FlatParameters([flat_a, flat_c])
    flat_opt = torch.optim.Adam([flat.flat], lr=1e-2)
    flat_opt.load_state_dict(flatten_adam_state(saved, [p.numel() for p in params]))
    ref_opt.zero_grad()
    _loss(ref_a, ref_c, x).backward()
    ref_opt.step()
    flat.zero_grad()
    _loss(flat_a, flat_c, x).backward()
    flat_opt.step()
    for p, q in zip([*flat_a.parameters(), *flat_c.parameters()], params, strict=True):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="parameters, the networks"):
        flatten_adam_state(saved, [1, 2])
