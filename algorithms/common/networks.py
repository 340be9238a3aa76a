"""Q-network building blocks: an MLP factory, the Huber TD loss, target copies and a numpy twin for actors.

torch is imported inside the functions that need it, so importing this module for :class:`NumpyMLP` costs an
actor process nothing (why numpy for actors: docs/design_notes.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal, cast

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    import torch
    from torch import nn

__all__ = [
    "PAPER_HIDDEN",
    "HUBER_DELTA",
    "DEFAULT_TORCH_THREADS",
    "Activation",
    "mlp",
    "huber_td_loss",
    "hard_update",
    "numpy_weights",
    "NumpyMLP",
    "set_torch_threads",
]

PAPER_HIDDEN = (64, 32)  # paper IV-C: two hidden layers of 64 and 32 perceptrons (7-64-32-5)
HUBER_DELTA = 1.0  # paper III-E / DQN (Mnih et al. 2015): squared inside ±1, absolute outside
DEFAULT_TORCH_THREADS = 1  # 2 threads are slower than 1 for this MLP (docs/design_notes.md)

Activation = Literal["relu", "tanh"]
_TORCH_ACTIVATIONS = {"relu": "ReLU", "tanh": "Tanh"}  # name -> torch.nn class name


def mlp(
    in_dim: int,
    hidden: Sequence[int] = PAPER_HIDDEN,
    out_dim: int = 5,
    activation: Activation = "relu",
) -> nn.Sequential:
    """``Linear → act → ... → Linear`` as ``nn.Sequential``; defaults give the paper's 7-64-32-5 ReLU net.

    ``out_dim`` defaults to the 5 rudder actions (paper III-C); activation ReLU is paper IV-C. Weights use
    torch's default ``nn.Linear`` initialisation (as CleanRL's ``dqn.py``).
    """
    from torch import nn

    if activation not in _TORCH_ACTIVATIONS:
        raise ValueError(f"activation must be one of {sorted(_TORCH_ACTIVATIONS)}, got {activation!r}")
    act_cls = getattr(nn, _TORCH_ACTIVATIONS[activation])
    sizes = [int(in_dim), *(int(h) for h in hidden), int(out_dim)]
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(act_cls())
    return nn.Sequential(*layers)


def huber_td_loss(td: torch.Tensor, weights: torch.Tensor | None = None, delta: float = HUBER_DELTA) -> torch.Tensor:
    """Mean (IS-weighted) Huber loss of TD errors ``td = G − Q`` (paper Eqs. 12-13, DQN's error clipping).

    Per item: ``½ td²`` for ``|td| <= delta``, ``delta·(|td| − ½ delta)`` outside, so the gradient w.r.t.
    ``td`` is ``td`` inside and ``±delta`` outside, as the paper's "absolute TD error outside [-1, 1]" (the
    ``−½`` only makes the loss continuous; it does not change the gradient). With ``weights`` (the IS
    weights of prioritized replay) the result is ``mean(w · huber(td))`` (RLlib's DQN loss).
    """
    import torch

    abs_td = td.abs()
    quadratic = torch.clamp(abs_td, max=delta)
    per_item = 0.5 * quadratic**2 + delta * (abs_td - quadratic)
    if weights is not None:
        if weights.shape != td.shape:
            raise ValueError(f"weights shape {tuple(weights.shape)} != td shape {tuple(td.shape)}")
        per_item = weights * per_item
    return per_item.mean()


def hard_update(target: nn.Module, online: nn.Module) -> None:
    """Copy every parameter and buffer of ``online`` into ``target`` (θ⁻ ← θ, paper Algorithm 2 line 8)."""
    target.load_state_dict(online.state_dict())


def numpy_weights(net: nn.Sequential) -> list[tuple[np.ndarray, np.ndarray]]:
    """``[(W (out, in), b (out,)), ...]`` float32 copies of the Linear layers of a :func:`mlp` network.

    This is what a learner ships to actors (picklable, no torch needed on the receiving side).
    """
    from torch import nn

    layers = []
    for module in net:
        if isinstance(module, nn.Linear):
            if module.bias is None:
                raise ValueError("NumpyMLP needs Linear layers with a bias")
            layers.append(
                (
                    module.weight.detach().cpu().numpy().astype(np.float32, copy=True),
                    module.bias.detach().cpu().numpy().astype(np.float32, copy=True),
                )
            )
    return layers


def _torch_activation_name(net: nn.Sequential) -> Activation:
    from torch import nn

    names = {type(m).__name__ for m in net if not isinstance(m, nn.Linear)}
    by_class = {cls: name for name, cls in _TORCH_ACTIVATIONS.items()}
    if len(names) > 1 or not names <= by_class.keys():
        raise ValueError(f"NumpyMLP supports one activation of {sorted(by_class)}, found {sorted(names)}")
    return cast(Activation, by_class[names.pop()]) if names else "relu"


class NumpyMLP:
    """A numpy forward pass of an :func:`mlp` network (float32), for actors acting without torch.

    Args:
        layers: ``[(W (out, in), b (out,)), ...]`` as produced by :func:`numpy_weights`.
        activation: the hidden-layer activation (the output layer is linear).
    """

    def __init__(self, layers: Sequence[tuple[ArrayLike, ArrayLike]], activation: Activation = "relu") -> None:
        if activation not in _TORCH_ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(_TORCH_ACTIVATIONS)}, got {activation!r}")
        self.activation: Activation = activation
        self._layers: list[tuple[np.ndarray, np.ndarray]] = []
        self.set_weights(layers)

    @classmethod
    def from_torch(cls, net: nn.Sequential) -> NumpyMLP:
        """A numpy copy of ``net`` (an ``nn.Sequential`` of Linear layers and one activation type)."""
        return cls(numpy_weights(net), activation=_torch_activation_name(net))

    def set_weights(self, layers: Sequence[tuple[ArrayLike, ArrayLike]]) -> None:
        """Replace the weights (e.g. an actor's periodic parameter sync, paper Algorithm 1 line 17)."""
        new = []
        prev_out = None
        for w, b in layers:
            w_arr = np.asarray(w, dtype=np.float32)
            b_arr = np.asarray(b, dtype=np.float32)
            if w_arr.ndim != 2 or b_arr.shape != (w_arr.shape[0],):
                raise ValueError(f"layer shapes W {w_arr.shape}, b {b_arr.shape} are not (out, in), (out,)")
            if prev_out is not None and w_arr.shape[1] != prev_out:
                raise ValueError(f"layer input {w_arr.shape[1]} does not match previous output {prev_out}")
            prev_out = w_arr.shape[0]
            new.append((np.ascontiguousarray(w_arr.T), b_arr.copy()))  # stored (in, out): x @ W^T
        if not new:
            raise ValueError("NumpyMLP needs at least one layer")
        self._layers = new

    def get_weights(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Copies of the weights in :func:`numpy_weights` layout."""
        return [(w.T.copy(), b.copy()) for w, b in self._layers]

    def load_torch(self, net: nn.Sequential) -> None:
        """Refresh the weights in place from a torch network of the same shape."""
        self.set_weights(numpy_weights(net))

    @property
    def in_dim(self) -> int:
        return int(self._layers[0][0].shape[0])

    @property
    def out_dim(self) -> int:
        return int(self._layers[-1][0].shape[1])

    def __call__(self, x: ArrayLike) -> np.ndarray:
        """Outputs (e.g. Q-values) for inputs ``x`` of shape (B, in_dim) or (in_dim,); float32."""
        h = np.asarray(x, dtype=np.float32)
        last = len(self._layers) - 1
        for i, (w, b) in enumerate(self._layers):
            h = h @ w
            h += b
            if i < last:
                if self.activation == "relu":
                    np.maximum(h, 0.0, out=h)
                else:
                    np.tanh(h, out=h)
        return h

    def greedy(self, x: ArrayLike) -> np.ndarray:
        """Argmax action (int64) per input row; ties go to the lowest index, as ``torch.argmax``."""
        return np.argmax(self(x), axis=-1).astype(np.int64)


def set_torch_threads(n: int = DEFAULT_TORCH_THREADS) -> None:
    """Limit torch's intra-op threads in this process (1 is fastest for the paper's small MLP)."""
    import torch

    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    torch.set_num_threads(int(n))
