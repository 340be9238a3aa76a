"""The numpy Ape-X update (algorithms/apex/fused.py) against autograd + torch.optim.Adam + clip_grad_norm_."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from algorithms.apex.fused import FusedDQNStep
from algorithms.common.networks import huber_td_loss, mlp


def _batch(rng: np.random.Generator, n: int = 128) -> dict[str, np.ndarray]:
    return {"obs": rng.normal(size=(n, 7)).astype(np.float32), "next_obs": rng.normal(size=(n, 7)).astype(np.float32),
            "action": rng.integers(0, 5, n), "reward": (3 * rng.normal(size=n)).astype(np.float32),
            "discount": np.where(rng.random(n) < 0.1, 0.0, 0.99**3).astype(np.float32)}


def _torch_step(online, target, optimizer, batch, weights, double_q: bool, clip: float):
    obs, next_obs = torch.tensor(batch["obs"]), torch.tensor(batch["next_obs"])
    actions = torch.tensor(batch["action"])
    q = online(obs).gather(1, actions[:, None]).squeeze(1)
    with torch.no_grad():
        qt = target(next_obs)
        best = (qt.gather(1, online(next_obs).argmax(dim=1, keepdim=True)).squeeze(1) if double_q
                else qt.max(dim=1).values)
        g = torch.tensor(batch["reward"]) + torch.tensor(batch["discount"]) * best
    td = g - q
    loss = huber_td_loss(td, torch.tensor(weights), delta=1.0)
    optimizer.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(online.parameters(), clip)
    optimizer.step()
    return float(loss.item()), td.detach().abs().numpy()


@pytest.mark.parametrize(("double_q", "clip"), [(True, 40.0), (False, 40.0), (True, 0.05)])
def test_fused_update_matches_torch_over_several_steps(double_q, clip):
    torch.manual_seed(3)
    rng = np.random.default_rng(0)
    net = mlp(7, (64, 32), 5)
    ref_online, ref_target = copy.deepcopy(net), copy.deepcopy(net)
    fused_online, fused_target = copy.deepcopy(net), copy.deepcopy(net)
    ref_opt = torch.optim.Adam(ref_online.parameters(), lr=1e-3, eps=1e-8)
    fused_opt = torch.optim.Adam(fused_online.parameters(), lr=1e-3, eps=1e-8)
    fused = FusedDQNStep(fused_online, fused_target, fused_opt, double_q=double_q, huber_delta=1.0,
                         grad_clip_norm=clip)
    for _ in range(5):
        batch, weights = _batch(rng), rng.uniform(0.2, 1.0, 128).astype(np.float32)
        loss_ref, td_ref = _torch_step(ref_online, ref_target, ref_opt, batch, weights, double_q, clip)
        loss, td = fused.step(batch, weights)
        assert loss == pytest.approx(loss_ref, rel=1e-5)
        np.testing.assert_allclose(td, td_ref, rtol=1e-5, atol=1e-5)
        for a, b in zip(fused_online.parameters(), ref_online.parameters(), strict=True):
            np.testing.assert_allclose(a.detach().numpy(), b.detach().numpy(), rtol=1e-4, atol=1e-6)
    # torch's own optimizer state, in torch's format: a torch step can take over from the fused ones
    for p, q in zip(fused_online.parameters(), ref_online.parameters(), strict=True):
        np.testing.assert_allclose(fused_opt.state[p]["exp_avg_sq"].numpy(), ref_opt.state[q]["exp_avg_sq"].numpy(),
                                   rtol=1e-4, atol=1e-12)
        assert float(fused_opt.state[p]["step"]) == float(ref_opt.state[q]["step"]) == 5.0
    ref_opt.load_state_dict(fused_opt.state_dict())


def test_fused_update_rebinds_after_a_state_load():
    torch.manual_seed(0)
    online = mlp(7, (64, 32), 5)
    target = copy.deepcopy(online)
    opt = torch.optim.Adam(online.parameters(), lr=1e-3)
    fused = FusedDQNStep(online, target, opt, double_q=True, huber_delta=1.0, grad_clip_norm=40.0)
    rng = np.random.default_rng(1)
    fused.step(_batch(rng), np.ones(128, np.float32))
    saved = copy.deepcopy(opt.state_dict())
    opt.load_state_dict(saved)
    fused.bind()
    fused.step(_batch(rng), np.ones(128, np.float32))
    assert all(float(s["step"]) == 2.0 for s in opt.state.values())


def test_fused_update_refuses_what_it_does_not_implement():
    online = torch.nn.Sequential(torch.nn.Linear(7, 8), torch.nn.Tanh(), torch.nn.Linear(8, 5))
    with pytest.raises(ValueError, match="ReLU"):
        FusedDQNStep(online, copy.deepcopy(online), torch.optim.Adam(online.parameters()), double_q=True,
                     huber_delta=1.0, grad_clip_norm=40.0)
    net = mlp(7, (8,), 5)
    with pytest.raises(ValueError, match="plain Adam"):
        FusedDQNStep(net, copy.deepcopy(net), torch.optim.Adam(net.parameters(), amsgrad=True), double_q=True,
                     huber_delta=1.0, grad_clip_norm=40.0)
