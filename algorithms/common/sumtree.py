"""A flat-array proportional sum tree with a companion min tree, vectorised over batches with numpy.

Heap layout of Schaul et al. 2016 (arXiv:1511.05952, Appendix B.2.1): capacity rounded up to a power of two
``L``, root at node 1, leaf ``i`` at node ``L + i``, padding leaves at priority 0; a batch costs O(B log L) numpy
work. The layout and the pitfalls avoided (repeated indices, empty subtrees): see docs/design_notes.md.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["SumTree"]


class SumTree:
    """Sum and min over non-negative float64 priorities, with batched update and prefix-sum search.

    Args:
        capacity: number of usable leaves (slots ``0 .. capacity-1``); storage is rounded up to the next
            power of two.

    The min tree ignores zero priorities (an empty slot cannot be sampled, so it must not set the
    importance-sampling normaliser): :attr:`min` is the smallest *positive* priority, ``inf`` if none.
    """

    def __init__(self, capacity: int) -> None:
        capacity = int(capacity)
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        #: Number of leaves: the capacity rounded up to a power of two (>= 2 so the root has children).
        self.n_leaves = max(2, 1 << (capacity - 1).bit_length())
        self.depth = self.n_leaves.bit_length() - 1  # levels below the root: log2(n_leaves)
        self._sum = np.zeros(2 * self.n_leaves, dtype=np.float64)
        self._min = np.full(2 * self.n_leaves, np.inf, dtype=np.float64)
        # (L, 2) views: row n = children (2n, 2n + 1) of node n.
        self._sum_pairs = self._sum.reshape(-1, 2)
        self._min_pairs = self._min.reshape(-1, 2)

    # ------------------------------------------------------------------ queries
    @property
    def total(self) -> float:
        """Sum of all priorities (the root)."""
        return float(self._sum[1])

    @property
    def min(self) -> float:
        """Smallest positive priority; ``inf`` when every leaf is zero."""
        return float(self._min[1])

    @property
    def sum_nodes(self) -> np.ndarray:
        """Read-only view of the whole sum heap (index 1 = root, ``n_leaves + i`` = leaf ``i``)."""
        view = self._sum.view()
        view.flags.writeable = False
        return view

    @property
    def min_nodes(self) -> np.ndarray:
        """Read-only view of the whole min heap (zero leaves are stored as ``inf``)."""
        view = self._min.view()
        view.flags.writeable = False
        return view

    def get(self, indices: ArrayLike) -> np.ndarray:
        """Priorities of leaves ``indices`` (float64, same shape as ``indices``)."""
        idx = self._check_indices(indices)
        return self._sum[self.n_leaves + idx]

    def leaves(self) -> np.ndarray:
        """Copy of the priorities of slots ``0 .. capacity-1``."""
        return self._sum[self.n_leaves : self.n_leaves + self.capacity].copy()

    # ------------------------------------------------------------------ updates
    def update(self, indices: ArrayLike, priorities: ArrayLike) -> None:
        """Set leaves ``indices`` to ``priorities`` (broadcast) and refresh their ancestors.

        Repeated indices are allowed; the last occurrence in the batch wins (as a sequential loop would).
        """
        idx = self._check_indices(indices).ravel()
        pri = np.broadcast_to(np.asarray(priorities, dtype=np.float64), idx.shape)
        if idx.size == 0:
            return
        if not np.all(np.isfinite(pri)) or np.any(pri < 0.0):
            raise ValueError("priorities must be finite and >= 0")
        if idx.size > 1:
            # Keep the last write per leaf: unique over the reversed batch returns first-in-reverse positions.
            idx_rev = idx[::-1]
            idx, first = np.unique(idx_rev, return_index=True)
            pri = pri[::-1][first]
        nodes = idx + self.n_leaves
        self._sum[nodes] = pri
        self._min[nodes] = np.where(pri > 0.0, pri, np.inf)
        self._refresh_ancestors(nodes)

    def set_leaves(self, priorities: ArrayLike) -> None:
        """Replace all ``capacity`` leaves at once and rebuild the whole tree (used by checkpoint loading)."""
        pri = np.asarray(priorities, dtype=np.float64)
        if pri.shape != (self.capacity,):
            raise ValueError(f"expected {self.capacity} priorities, got shape {pri.shape}")
        if not np.all(np.isfinite(pri)) or np.any(pri < 0.0):
            raise ValueError("priorities must be finite and >= 0")
        lo = self.n_leaves
        self._sum[lo:] = 0.0
        self._min[lo:] = np.inf
        self._sum[lo : lo + self.capacity] = pri
        self._min[lo : lo + self.capacity] = np.where(pri > 0.0, pri, np.inf)
        n = lo // 2
        while n >= 1:  # one vectorised pass per level, bottom-up
            self._sum[n : 2 * n] = self._sum_pairs[n : 2 * n].sum(axis=1)
            self._min[n : 2 * n] = self._min_pairs[n : 2 * n].min(axis=1)
            n //= 2

    def _refresh_ancestors(self, nodes: np.ndarray) -> None:
        for _ in range(self.depth):
            nodes = nodes >> 1
            # Parents may repeat (siblings); each copy writes the same recomputed value, so that is harmless.
            # ``take`` on the (L, 2) view beats fancy indexing plus a reduction (docs/design_notes.md).
            children = self._sum_pairs.take(nodes, axis=0)
            self._sum[nodes] = children[:, 0] + children[:, 1]
            children = self._min_pairs.take(nodes, axis=0)
            self._min[nodes] = np.minimum(children[:, 0], children[:, 1])

    # ------------------------------------------------------------------ search
    def find_prefix_sum(self, values: ArrayLike) -> np.ndarray:
        """Leaf index ``i`` with ``cumsum[i-1] <= v < cumsum[i]`` for each ``v`` (int64, same shape).

        Values below 0 act as 0 and values at or above :attr:`total` as the total, which returns the last
        leaf with positive priority. The descent only ever enters subtrees with a positive sum, so a
        zero-priority (empty or padding) leaf is never returned. Raises ``ValueError`` if the tree is empty.
        """
        v = np.array(values, dtype=np.float64)  # a copy: it is decremented in place
        shape = v.shape
        v = v.ravel()
        if np.any(np.isnan(v)):
            raise ValueError("prefix-sum values must not be NaN")
        if not self._sum[1] > 0.0:
            raise ValueError("cannot search an empty sum tree (total priority is 0)")
        np.clip(v, 0.0, self._sum[1], out=v)
        idx = np.ones(v.shape, dtype=np.int64)
        for _ in range(self.depth):
            children = self._sum_pairs.take(idx, axis=0)
            left = children[:, 0]
            # Right when the left subtree is empty, or when v is past it and the right one is not empty.
            go_right = (left <= 0.0) | ((v >= left) & (children[:, 1] > 0.0))
            v -= left * go_right
            idx <<= 1
            idx += go_right
        return (idx - self.n_leaves).reshape(shape)

    # ------------------------------------------------------------------ helpers
    def _check_indices(self, indices: ArrayLike) -> np.ndarray:
        idx = np.asarray(indices)
        if idx.dtype.kind not in "iu":
            raise TypeError(f"indices must be integers, got dtype {idx.dtype}")
        idx = idx.astype(np.int64, copy=False)
        if idx.size and (idx.min() < 0 or idx.max() >= self.capacity):
            raise IndexError(f"indices must lie in [0, {self.capacity}), got [{idx.min()}, {idx.max()}]")
        return idx

    def __len__(self) -> int:
        return self.capacity

    def __repr__(self) -> str:
        return f"SumTree(capacity={self.capacity}, n_leaves={self.n_leaves}, total={self.total:.6g})"
