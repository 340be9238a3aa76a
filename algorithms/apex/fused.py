"""One Ape-X DQN gradient step in plain numpy, on the torch modules' own memory.

The learner's update (Algorithm 2, lines 5-9: n-step double-Q target, IS-weighted Huber loss, global-norm
clipping, Adam) as matrix products instead of torch autograd. Parameters, target network and Adam's moments stay
torch tensors (numpy views share their memory); ``tests/test_apex_fused.py`` compares one step with torch.
Why and the timings: see docs/design_notes.md, "One Ape-X gradient step in plain numpy".
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["FusedDQNStep"]


class FusedDQNStep:
    """The update of an ``nn.Sequential`` of ``Linear`` layers with ReLU between them (``mlp``'s shape)."""

    def __init__(self, online: Any, target: Any, optimizer: Any, *, double_q: bool,
                 huber_delta: float, grad_clip_norm: float) -> None:
        import torch

        self.online, self.target, self.optimizer = online, target, optimizer
        self.double_q, self.delta, self.clip = bool(double_q), float(huber_delta), float(grad_clip_norm)
        layers = [m for m in online if isinstance(m, torch.nn.Linear)]
        others = [m for m in online if not isinstance(m, (torch.nn.Linear, torch.nn.ReLU))]
        if others or len(layers) * 2 - 1 != len(online):
            raise ValueError("FusedDQNStep needs Linear layers with a ReLU between each pair")
        group = optimizer.param_groups[0]
        if len(optimizer.param_groups) != 1 or group.get("amsgrad") or group.get("weight_decay") or group.get(
                "maximize"):
            raise ValueError("FusedDQNStep implements plain Adam (one group, no amsgrad, decay or maximize)")
        self.bind()

    def bind(self) -> None:
        """Numpy views of the parameters, the target's and Adam's moments; call again after a state load.

        The parameters, their gradients and Adam's two moments each live in one flat float32 buffer (the torch
        parameters and state tensors are views of it), so clipping and Adam are a dozen array operations on the
        whole network rather than a dozen per layer."""
        import torch

        self.params = [p for p in self.online.parameters()]
        self.target_w = [p.detach().numpy() for p in self.target.parameters()]
        state = self.optimizer.state
        for p in self.params:
            if not state[p]:  # torch creates the state on its first step; the same zeros here
                state[p]["step"] = torch.tensor(0.0)
                state[p]["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                state[p]["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
        counts = {float(state[p]["step"]) for p in self.params}
        if len(counts) != 1:
            raise ValueError(f"FusedDQNStep needs one Adam step count for every parameter, got {sorted(counts)}")
        sizes = [p.numel() for p in self.params]
        edges = np.concatenate([[0], np.cumsum(sizes)])

        def flatten(tensors: list[Any]) -> tuple[np.ndarray, list[Any]]:
            flat = torch.empty(int(edges[-1]), dtype=torch.float32)
            views = []
            for k, tensor in enumerate(tensors):
                view = flat[edges[k]:edges[k + 1]].view_as(tensor)
                view.copy_(tensor.detach())
                views.append(view)
            return flat.numpy(), views

        self.flat_w, views = flatten(self.params)
        for p, view in zip(self.params, views, strict=True):
            p.data = view  # the module's parameters are now views of the flat buffer
        self.flat_m, m_views = flatten([state[p]["exp_avg"] for p in self.params])
        self.flat_v, v_views = flatten([state[p]["exp_avg_sq"] for p in self.params])
        for p, m, v in zip(self.params, m_views, v_views, strict=True):
            state[p]["exp_avg"], state[p]["exp_avg_sq"] = m, v
        self.w = [p.detach().numpy() for p in self.params]  # W0, b0, W1, b1, ...: weights (out, in)
        self.flat_g = np.zeros_like(self.flat_w)
        self.g = [self.flat_g[edges[k]:edges[k + 1]].reshape(p.shape) for k, p in enumerate(self.params)]
        self.steps = [state[p]["step"].numpy() for p in self.params]  # 0-d views: torch's step counters
        self.t = counts.pop()

    @staticmethod
    def _forward(w: list[np.ndarray], x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """Q-values and the post-ReLU activations of every hidden layer."""
        hidden = []
        h = x
        last = len(w) // 2 - 1
        for k in range(0, len(w), 2):
            h = h @ w[k].T + w[k + 1]
            if k // 2 < last:
                np.maximum(h, 0.0, out=h)
                hidden.append(h)
        return h, hidden

    def step(self, batch: dict[str, np.ndarray], is_weights: np.ndarray) -> tuple[float, np.ndarray]:
        """One update on ``batch`` (obs, next_obs, action, reward, discount) with IS weights; (loss, |td|)."""
        obs = np.asarray(batch["obs"], dtype=np.float32)
        next_obs = np.asarray(batch["next_obs"], dtype=np.float32)
        actions = np.asarray(batch["action"], dtype=np.int64)
        n = obs.shape[0]
        rows = np.arange(n)
        q_all, hidden = self._forward(self.w, obs)
        q_next_target, _ = self._forward(self.target_w, next_obs)
        if self.double_q:
            best = q_next_target[rows, self._forward(self.w, next_obs)[0].argmax(axis=1)]
        else:
            best = q_next_target.max(axis=1)
        g = np.asarray(batch["reward"], dtype=np.float32) + np.asarray(batch["discount"], dtype=np.float32) * best
        td = g - q_all[rows, actions]
        abs_td = np.abs(td)
        w_is = np.asarray(is_weights, dtype=np.float32)
        quadratic = np.minimum(abs_td, self.delta)
        loss = float(np.mean(w_is * (0.5 * quadratic * quadratic + self.delta * (abs_td - quadratic))))
        # d loss / d q(s, a) = -w clip(td, +-delta) / n, zero for the other actions
        upstream = np.zeros_like(q_all)
        upstream[rows, actions] = -(w_is * np.clip(td, -self.delta, self.delta)) / n
        grads = self._backward(obs, hidden, upstream)
        self._adam(grads)
        return loss, abs_td

    def _backward(self, obs: np.ndarray, hidden: list[np.ndarray], upstream: np.ndarray) -> np.ndarray:
        """The gradients, written into the flat gradient buffer (returned)."""
        d = upstream
        for k in range(len(self.w) - 2, -1, -2):
            below = hidden[k // 2 - 1] if k > 0 else obs
            np.matmul(d.T, below, out=self.g[k])
            d.sum(axis=0, out=self.g[k + 1])
            if k > 0:
                d = d @ self.w[k]
                d *= below > 0.0
        return self.flat_g

    def _adam(self, grad: np.ndarray) -> None:
        """``clip_grad_norm_`` (global L2 norm) then torch's Adam step, in place on the flat parameters."""
        total = math.sqrt(float(np.dot(grad, grad)))
        scale = min(self.clip / (total + 1e-6), 1.0)
        if scale != 1.0:
            grad *= np.float32(scale)
        group = self.optimizer.param_groups[0]
        lr, (beta1, beta2), eps = group["lr"], group["betas"], group["eps"]
        self.t += 1.0
        t = self.t
        for step in self.steps:
            step[...] = t
        m, v = self.flat_m, self.flat_v
        m += (1.0 - beta1) * (grad - m)
        v *= beta2
        v += (1.0 - beta2) * grad * grad
        denom = np.sqrt(v) / math.sqrt(1.0 - beta2**t) + eps
        self.flat_w -= (lr / (1.0 - beta1**t)) * m / denom
