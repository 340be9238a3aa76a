"""The parameters of a few small networks in one contiguous buffer, their gradients in another.

Adam and gradient-norm clipping then cost a handful of tensor operations per step instead of a handful per layer,
which is most of a minibatch step for the paper's 7-64-32 networks on a CPU (measured: BENCHMARKS.md, "PPO").
The networks keep working as before: each parameter is a view of the buffer, so forward passes, ``state_dict``
and ``load_state_dict`` read and write the same numbers, and autograd accumulates each gradient in place into
the gradient buffer. The arithmetic is that of ``torch.optim.Adam`` and ``torch.nn.utils.clip_grad_norm_`` on
the separate parameters.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import nn


class FlatParameters:
    """The parameters of ``modules`` moved into one buffer (:attr:`flat`, a leaf with :attr:`flat` ``.grad``).

    ``segment(k)`` is module ``k``'s stretch of the buffer, in ``modules[k].parameters()`` order.
    """

    def __init__(self, modules: Sequence[nn.Module]) -> None:
        params = [p for module in modules for p in module.parameters()]
        if not params:
            raise ValueError("FlatParameters needs modules with parameters")
        total = sum(p.numel() for p in params)
        dtype = params[0].dtype
        self.flat = nn.Parameter(torch.empty(total, dtype=dtype))
        self.flat.grad = torch.zeros(total, dtype=dtype)
        self.segments: list[tuple[int, int]] = []
        offset = 0
        for module in modules:
            start = offset
            for p in module.parameters():
                if p.dtype != dtype:
                    raise ValueError(f"FlatParameters needs one dtype, got {dtype} and {p.dtype}")
                n = p.numel()
                with torch.no_grad():
                    self.flat[offset:offset + n].copy_(p.reshape(-1))
                p.data = self.flat.data[offset:offset + n].view_as(p)
                p.grad = self.flat.grad[offset:offset + n].view_as(p)
                offset += n
            self.segments.append((start, offset))

    def zero_grad(self) -> None:
        """Zero the gradient buffer in place (never ``None``: the parameters' gradients are views of it)."""
        self.flat.grad.zero_()

    def clip_grad_norm_(self, segment: int, max_norm: float) -> torch.Tensor:
        """``torch.nn.utils.clip_grad_norm_`` over module ``segment``'s parameters (2-norm); the norm before."""
        start, stop = self.segments[segment]
        grad = self.flat.grad[start:stop]
        norm = torch.linalg.vector_norm(grad)
        grad.mul_(torch.clamp(max_norm / (norm + 1e-6), max=1.0))
        return norm


def flatten_adam_state(state: dict[str, Any], sizes: Sequence[int]) -> dict[str, Any]:
    """An Adam ``state_dict`` over separate parameters of ``sizes`` elements (one group, the order of
    :class:`FlatParameters`) as the ``state_dict`` over the one flat parameter; a flat one is returned as is."""
    groups = state["param_groups"]
    if len(groups) != 1:
        raise ValueError(f"expected one Adam parameter group, got {len(groups)}")
    ids = groups[0]["params"]
    if len(ids) == 1:
        return state
    if len(ids) != len(sizes):
        raise ValueError(f"the Adam state has {len(ids)} parameters, the networks {len(sizes)}")
    per_param = [state["state"].get(i) for i in ids]
    group = {**groups[0], "params": [0]}
    if all(s is None for s in per_param):
        return {"state": {}, "param_groups": [group]}
    if any(s is None for s in per_param):
        raise ValueError("the Adam state covers some parameters and not others")
    steps = {float(s["step"]) for s in per_param}
    if len(steps) != 1:
        raise ValueError(f"the Adam state's parameters are at different steps {sorted(steps)}")
    if [s["exp_avg"].numel() for s in per_param] != [int(n) for n in sizes]:
        raise ValueError("the Adam state's shapes do not match the networks")
    flat = {key: torch.cat([s[key].reshape(-1) for s in per_param]) for key in ("exp_avg", "exp_avg_sq")}
    return {"state": {0: {"step": per_param[0]["step"], **flat}}, "param_groups": [group]}
