"""Networks: MLP shape, Huber TD loss values and gradient, hard target copy, numpy twin of the forward pass."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from algorithms.common.networks import NumpyMLP, hard_update, huber_td_loss, mlp, numpy_weights, set_torch_threads


def test_mlp_is_paper_architecture():
    net = mlp(7)
    linears = [m for m in net if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [(7, 64), (64, 32), (32, 5)]
    assert sum(isinstance(m, torch.nn.ReLU) for m in net) == 2
    assert not isinstance(net[-1], torch.nn.ReLU)  # linear Q-value head
    assert isinstance(mlp(3, (8,), 2, activation="tanh")[1], torch.nn.Tanh)
    with pytest.raises(ValueError):
        mlp(3, activation="gelu")  # type: ignore[arg-type]


def test_huber_loss_values_and_gradient():
    td = torch.tensor([0.5, -2.0, 3.0, 1.0, 0.0], requires_grad=True)
    loss = huber_td_loss(td)
    per_item = np.array([0.125, 1.5, 2.5, 0.5, 0.0])  # ½ td² inside ±1, |td| − ½ outside
    assert loss.item() == pytest.approx(per_item.mean())
    loss.backward()
    np.testing.assert_allclose(td.grad.numpy(), np.array([0.5, -1.0, 1.0, 1.0, 0.0]) / 5)


def test_huber_loss_with_importance_weights():
    td = torch.tensor([0.5, -2.0, 3.0], requires_grad=True)
    w = torch.tensor([1.0, 0.5, 0.25])
    loss = huber_td_loss(td, w)
    assert loss.item() == pytest.approx((0.125 * 1.0 + 1.5 * 0.5 + 2.5 * 0.25) / 3)
    loss.backward()
    np.testing.assert_allclose(td.grad.numpy(), np.array([0.5, -0.5, 0.25]) / 3)
    with pytest.raises(ValueError):
        huber_td_loss(td, torch.ones(2))


def test_hard_update_makes_target_equal_online():
    torch.manual_seed(0)
    online, target = mlp(7), mlp(7)
    assert not all(torch.equal(a, b) for a, b in zip(online.parameters(), target.parameters(), strict=True))
    hard_update(target, online)
    for a, b in zip(online.parameters(), target.parameters(), strict=True):
        assert torch.equal(a, b) and a.data_ptr() != b.data_ptr()  # equal values, separate storage
    with torch.no_grad():
        online[0].weight.add_(1.0)
    assert not torch.equal(online[0].weight, target[0].weight)  # a copy, not an alias
    x = torch.randn(4, 7)
    hard_update(target, online)
    assert torch.equal(online(x), target(x))


@pytest.mark.parametrize("activation", ["relu", "tanh"])
def test_numpy_mlp_equals_torch_forward(activation):
    torch.manual_seed(1)
    net = mlp(7, activation=activation)
    twin = NumpyMLP.from_torch(net)
    assert (twin.in_dim, twin.out_dim, twin.activation) == (7, 5, activation)
    x = np.random.default_rng(2).standard_normal((256, 7)).astype(np.float32)
    with torch.no_grad():
        expected = net(torch.from_numpy(x)).numpy()
    got = twin(x)
    assert got.dtype == np.float32 and got.shape == (256, 5)
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(twin(x[0]), expected[0], rtol=1e-5, atol=1e-6)  # single observation
    np.testing.assert_array_equal(twin.greedy(x), expected.argmax(axis=1))


def test_numpy_mlp_weight_sync():
    torch.manual_seed(3)
    net = mlp(7)
    twin = NumpyMLP(numpy_weights(net))  # what a learner ships to an actor
    with torch.no_grad():
        for p in net.parameters():
            p.mul_(2.0)
    x = np.ones((1, 7), np.float32)
    with torch.no_grad():
        assert not np.allclose(twin(x), net(torch.from_numpy(x)).numpy())
        twin.load_torch(net)
        np.testing.assert_allclose(twin(x), net(torch.from_numpy(x)).numpy(), rtol=1e-5, atol=1e-6)
    for (w, b), (w2, b2) in zip(twin.get_weights(), numpy_weights(net), strict=True):
        np.testing.assert_array_equal(w, w2)
        np.testing.assert_array_equal(b, b2)
    with pytest.raises(ValueError):
        NumpyMLP([(np.ones((4, 3)), np.ones(4)), (np.ones((2, 5)), np.ones(2))])  # 4 -> 5 mismatch


def test_set_torch_threads():
    before = torch.get_num_threads()
    try:
        set_torch_threads(1)
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
