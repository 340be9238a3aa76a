"""Replay memories with column-oriented, preallocated numpy storage and FIFO ring overwrite.

* :class:`PrioritizedReplay`: proportional prioritized replay (Schaul et al. 2016, arXiv:1511.05952) with
  Ape-X semantics (Horgan et al. 2018, arXiv:1803.00933): actors supply the initial priorities of their
  batches; stratified sampling; importance-sampling (IS) weights normalised by the largest possible weight;
  the learner writes back priorities for exactly the indices it sampled. The oldest item is overwritten
  first once the memory is full (the paper's "periodically remove old experiences", Algorithm 2 line 10).
* :class:`UniformReplay`: the same API with uniform sampling, unit weights and no priorities.

Columns (our design; the terminated/truncated split is Gymnasium's step API): ``obs`` (N, 7) float32,
``action`` (N,) int64, ``reward`` (N,) float32, ``next_obs`` (N, 7) float32, ``terminated`` (N,) bool,
``truncated`` (N,) bool, plus any extra columns given as ``{name: (shape, dtype)}``. Keep ``terminated``
(no bootstrap) and ``truncated`` (segment end: bootstrap) apart; neither buffer merges them.

Neither class is thread-safe: one owner (the learner process or thread) adds, samples and updates.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike

from algorithms.common.sumtree import SumTree

__all__ = [
    "DEFAULT_CAPACITY",
    "DEFAULT_OBS_DIM",
    "DEFAULT_PRIORITY_ALPHA",
    "DEFAULT_PRIORITY_EPS",
    "DEFAULT_IS_BETA",
    "DEFAULT_INITIAL_MAX_PRIORITY",
    "ColumnSpec",
    "default_columns",
    "PrioritizedReplay",
    "UniformReplay",
]

DEFAULT_CAPACITY = 480_000  # paper IV-C: N_buf = 4.8e5 steps (2^19 = 524,288 tree leaves)
DEFAULT_OBS_DIM = 7  # paper IV-C: 6 state variables + 1 context variable
DEFAULT_PRIORITY_ALPHA = 0.6  # priority exponent: Ape-X paper appendix / RLlib `prioritized_replay_alpha`
DEFAULT_IS_BETA = 0.4  # IS exponent, fixed (no annealing): Ape-X / RLlib `prioritized_replay_beta`
DEFAULT_PRIORITY_EPS = 1e-6  # added to |delta|: RLlib `prioritized_replay_eps`, rl_coach
DEFAULT_INITIAL_MAX_PRIORITY = 1.0  # running max before any priority is seen: baselines / RLlib `_max_priority`

#: A column's per-item shape and dtype, e.g. ``((7,), np.float32)`` or ``((), np.int64)``.
ColumnSpec = tuple[tuple[int, ...], DTypeLike]


def default_columns(obs_dim: int = DEFAULT_OBS_DIM) -> dict[str, ColumnSpec]:
    """The step-record columns of the module docstring for observations of ``obs_dim`` float32 values."""
    return {
        "obs": ((obs_dim,), np.float32),
        "action": ((), np.int64),
        "reward": ((), np.float32),
        "next_obs": ((obs_dim,), np.float32),
        "terminated": ((), np.bool_),
        "truncated": ((), np.bool_),
    }


class _RingStorage:
    """Preallocated column arrays written as a FIFO ring; shared by both replay classes."""

    def __init__(
        self,
        capacity: int,
        obs_dim: int,
        extra_columns: Mapping[str, ColumnSpec] | None,
    ) -> None:
        capacity = int(capacity)
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        spec = default_columns(obs_dim)
        for name, (shape, dtype) in (extra_columns or {}).items():
            if name in spec:
                raise ValueError(f"extra column {name!r} clashes with a default column")
            spec[name] = (tuple(int(d) for d in shape), dtype)
        self.column_spec: dict[str, tuple[tuple[int, ...], np.dtype]] = {
            name: (tuple(shape), np.dtype(dtype)) for name, (shape, dtype) in spec.items()
        }
        self._columns = {
            name: np.zeros((capacity, *shape), dtype=dtype) for name, (shape, dtype) in self.column_spec.items()
        }
        self._pos = 0  # next slot to write (the oldest item once full)
        self._size = 0

    @property
    def size(self) -> int:
        """Number of stored items (saturates at ``capacity``)."""
        return self._size

    def __len__(self) -> int:
        return self._size

    @property
    def columns(self) -> dict[str, np.ndarray]:
        """Read-only views of the full (capacity-long) column arrays; rows ``>= size`` are unused."""
        out = {}
        for name, arr in self._columns.items():
            view = arr.view()
            view.flags.writeable = False
            out[name] = view
        return out

    def get(self, indices: ArrayLike) -> dict[str, np.ndarray]:
        """Copies of the stored items at ``indices`` (each must be < ``size``), one array per column."""
        idx = self._check_indices(indices)
        return {name: arr.take(idx, axis=0) for name, arr in self._columns.items()}

    def _write(self, batch: Mapping[str, ArrayLike]) -> np.ndarray:
        """Write a batch at the ring position; return the slot of each kept row (all rows if n <= capacity)."""
        missing = self._columns.keys() - batch.keys()
        unknown = batch.keys() - self._columns.keys()
        if missing or unknown:
            raise ValueError(
                f"batch columns do not match the replay: missing {sorted(missing)}, unknown {sorted(unknown)}"
            )
        arrays = {name: np.asarray(batch[name]) for name in self._columns}
        lengths = {name: (a.shape[0] if a.ndim else -1) for name, a in arrays.items()}
        n = next(iter(lengths.values()))
        if n < 0 or any(length != n for length in lengths.values()):
            raise ValueError(f"every column needs the same leading length; got {lengths}")
        for name, a in arrays.items():
            shape = self.column_spec[name][0]
            if a.shape[1:] != shape:
                raise ValueError(f"column {name!r}: item shape {a.shape[1:]}, expected {shape}")
        skip = max(0, n - self.capacity)  # only the newest `capacity` rows can survive a larger batch
        kept = n - skip
        slots = (self._pos + np.arange(kept, dtype=np.int64)) % self.capacity
        contiguous = self._pos + kept <= self.capacity
        for name, a in arrays.items():
            if contiguous:
                self._columns[name][self._pos : self._pos + kept] = a[skip:]
            else:
                self._columns[name][slots] = a[skip:]
        self._pos = int((self._pos + kept) % self.capacity)
        self._size = min(self.capacity, self._size + kept)
        return slots

    def _check_indices(self, indices: ArrayLike) -> np.ndarray:
        idx = np.asarray(indices)
        if idx.dtype.kind not in "iu":
            raise TypeError(f"indices must be integers, got dtype {idx.dtype}")
        idx = idx.astype(np.int64, copy=False)
        if idx.size and (idx.min() < 0 or idx.max() >= self._size):
            raise IndexError(f"indices must lie in [0, {self._size}), got [{idx.min()}, {idx.max()}]")
        return idx

    def _storage_state(self) -> dict[str, np.ndarray]:
        state = {f"columns.{name}": arr.copy() for name, arr in self._columns.items()}
        state["capacity"] = np.asarray(self.capacity, dtype=np.int64)
        state["pos"] = np.asarray(self._pos, dtype=np.int64)
        state["size"] = np.asarray(self._size, dtype=np.int64)
        return state

    def _load_storage_state(self, state: Mapping[str, Any]) -> None:
        if int(state["capacity"]) != self.capacity:
            raise ValueError(f"checkpoint capacity {int(state['capacity'])} != replay capacity {self.capacity}")
        names = {k.removeprefix("columns.") for k in state if k.startswith("columns.")}
        if names != self._columns.keys():
            raise ValueError(f"checkpoint columns {sorted(names)} != replay columns {sorted(self._columns)}")
        loaded = {}
        for name, arr in self._columns.items():
            src = np.asarray(state[f"columns.{name}"])
            if src.shape != arr.shape or src.dtype != arr.dtype:
                raise ValueError(f"column {name!r}: checkpoint {src.shape} {src.dtype}, replay {arr.shape} {arr.dtype}")
            loaded[name] = src
        pos, size = int(state["pos"]), int(state["size"])
        if not (0 <= pos < self.capacity and 0 <= size <= self.capacity):
            raise ValueError(f"checkpoint ring position {pos} / size {size} out of range for {self.capacity}")
        for name, src in loaded.items():
            self._columns[name][...] = src
        self._pos, self._size = pos, size


class PrioritizedReplay(_RingStorage):
    """Proportional prioritized replay, P(i) = p_i^α / Σ_k p_k^α, on a :class:`SumTree`.

    Args:
        capacity: maximum number of items; the oldest is overwritten first (FIFO).
        obs_dim: width of ``obs`` and ``next_obs``.
        alpha: priority exponent α (0 = uniform). Tree leaves hold ``(|δ| + eps)^α``.
        eps: added to ``|δ|`` so that no stored item has zero probability.
        extra_columns: additional ``{name: (shape, dtype)}`` columns stored alongside the defaults.

    Priorities passed to :meth:`add` and :meth:`update_priorities` are *raw* (e.g. absolute TD errors
    computed by an actor, Ape-X, or by the learner); both store ``(|p| + eps)^α``. The running maximum of
    the raw ``|p| + eps`` seen so far (by either call; never decreases, as in baselines/RLlib) is the
    priority of items added without priorities (plain PER).

    A learner that writes priorities back after newer data overwrote a sampled slot sets that new item's
    priority: the buffer keeps no per-slot version (RLlib and baselines behave the same way).
    """

    def __init__(
        self,
        capacity: int = DEFAULT_CAPACITY,
        obs_dim: int = DEFAULT_OBS_DIM,
        alpha: float = DEFAULT_PRIORITY_ALPHA,
        eps: float = DEFAULT_PRIORITY_EPS,
        extra_columns: Mapping[str, ColumnSpec] | None = None,
    ) -> None:
        super().__init__(capacity, obs_dim, extra_columns)
        if alpha < 0.0:
            raise ValueError(f"alpha must be >= 0, got {alpha}")
        if eps <= 0.0:
            raise ValueError(f"eps must be > 0, got {eps}")
        self.alpha = float(alpha)
        self.eps = float(eps)
        self.tree = SumTree(self.capacity)
        self.max_priority = DEFAULT_INITIAL_MAX_PRIORITY  # raw units (|δ| + eps)

    # ------------------------------------------------------------------ writing
    def add(self, batch: Mapping[str, ArrayLike], priorities: ArrayLike | None = None) -> np.ndarray:
        """Append a batch (``{column: array with leading length n}``); return the slots written (int64).

        ``priorities``: raw per-item priorities (n,), e.g. the actor's |TD error| (Ape-X, paper Eq. 11);
        ``None`` gives every item the running max priority. If n > capacity only the newest rows are kept.
        """
        n = _leading_length(batch)
        raw = None
        if priorities is not None:
            raw = np.abs(np.asarray(priorities, dtype=np.float64)).ravel()
            if raw.shape != (n,):
                raise ValueError(f"got {raw.size} priorities for a batch of {n}")
            if not np.all(np.isfinite(raw)):
                raise ValueError("priorities must be finite")
        slots = self._write(batch)
        if raw is None:
            self.tree.update(slots, self.max_priority**self.alpha)
        else:
            kept = raw[raw.size - slots.size :] + self.eps
            if kept.size:
                self.max_priority = max(self.max_priority, float(kept.max()))
            self.tree.update(slots, kept**self.alpha)
        return slots

    def update_priorities(self, indices: ArrayLike, td_errors: ArrayLike) -> None:
        """Store ``(|δ| + eps)^α`` for ``indices`` (e.g. those returned by :meth:`sample`).

        Repeated indices are allowed; the last one wins. Indices must be < ``size``.
        """
        idx = self._check_indices(indices).ravel()
        raw = np.abs(np.asarray(td_errors, dtype=np.float64)).ravel()
        if raw.shape != idx.shape:
            raise ValueError(f"got {raw.size} TD errors for {idx.size} indices")
        if not np.all(np.isfinite(raw)):
            raise ValueError("TD errors must be finite")
        if idx.size == 0:
            return
        raw = raw + self.eps
        self.max_priority = max(self.max_priority, float(raw.max()))
        self.tree.update(idx, raw**self.alpha)

    # ------------------------------------------------------------------ sampling
    def sample(
        self,
        batch_size: int,
        beta: float = DEFAULT_IS_BETA,
        rng: np.random.Generator | None = None,
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """Draw ``batch_size`` items with probability P(i), stratified (Schaul et al. 2016, App. B.2.1).

        [0, total) is cut into ``batch_size`` equal segments and one value is drawn uniformly in each.

        Returns:
            ``(batch, indices, weights)``: column copies, int64 slots (duplicates possible), and float32 IS
            weights ``w_i = (N·P(i))^−β / max_j (N·P(j))^−β = (p_i / p_min)^−β`` with ``N = size`` and
            ``p_min`` the smallest stored priority (the global normaliser, as RLlib's min tree), so
            ``w <= 1`` and ``beta = 0`` gives ones.
        """
        if self._size == 0:
            raise ValueError("cannot sample from an empty replay")
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        rng = np.random.default_rng() if rng is None else rng
        total = self.tree.total
        values = (np.arange(batch_size, dtype=np.float64) + rng.random(batch_size)) * (total / batch_size)
        indices = self.tree.find_prefix_sum(values)
        weights = self.importance_weights(indices, beta)
        return self.get(indices), indices, weights

    def importance_weights(self, indices: ArrayLike, beta: float = DEFAULT_IS_BETA) -> np.ndarray:
        """IS weights ``(p_i / p_min)^−β`` (float32) for stored ``indices``; see :meth:`sample`."""
        if beta < 0.0:
            raise ValueError(f"beta must be >= 0, got {beta}")
        p = self.tree.get(self._check_indices(indices))
        return np.power(p / self.tree.min, -beta).astype(np.float32)

    def probabilities(self, indices: ArrayLike) -> np.ndarray:
        """Sampling probabilities P(i) = p_i^α / Σ_k p_k^α (float64) of stored ``indices``."""
        return self.tree.get(self._check_indices(indices)) / self.tree.total

    @property
    def mean_priority(self) -> float:
        """Mean stored tree priority ``(|δ| + eps)^α`` over the ``size`` items (0 when empty); O(1)."""
        return self.tree.total / self._size if self._size else 0.0

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything needed to continue: columns, ring position, size, tree leaves, running max, α, eps.

        All values are numpy arrays (copies), so ``np.savez(path, **replay.state_dict())`` works.
        """
        state = self._storage_state()
        state["priorities"] = self.tree.leaves()
        state["max_priority"] = np.asarray(self.max_priority, dtype=np.float64)
        state["alpha"] = np.asarray(self.alpha, dtype=np.float64)
        state["eps"] = np.asarray(self.eps, dtype=np.float64)
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a :meth:`state_dict` (e.g. an ``np.load`` result); capacity, columns, α and eps must match."""
        for key, mine in (("alpha", self.alpha), ("eps", self.eps)):
            if float(state[key]) != mine:
                raise ValueError(f"checkpoint {key} = {float(state[key])} differs from this replay's {mine}")
        self._load_storage_state(state)
        self.tree.set_leaves(np.asarray(state["priorities"], dtype=np.float64))
        self.max_priority = float(state["max_priority"])

    def __repr__(self) -> str:
        return (
            f"PrioritizedReplay(size={self._size}, capacity={self.capacity}, alpha={self.alpha}, "
            f"eps={self.eps}, max_priority={self.max_priority:.4g})"
        )


class UniformReplay(_RingStorage):
    """Uniform FIFO replay with :class:`PrioritizedReplay`'s API: priorities are ignored, weights are ones."""

    def __init__(
        self,
        capacity: int = DEFAULT_CAPACITY,
        obs_dim: int = DEFAULT_OBS_DIM,
        extra_columns: Mapping[str, ColumnSpec] | None = None,
    ) -> None:
        super().__init__(capacity, obs_dim, extra_columns)

    def add(self, batch: Mapping[str, ArrayLike], priorities: ArrayLike | None = None) -> np.ndarray:
        """Append a batch; ``priorities`` is accepted for API compatibility and ignored. Returns the slots."""
        return self._write(batch)

    def update_priorities(self, indices: ArrayLike, td_errors: ArrayLike) -> None:
        """No-op (validates that the indices are stored)."""
        self._check_indices(indices)

    def sample(
        self,
        batch_size: int,
        beta: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """Draw ``batch_size`` items uniformly with replacement; ``beta`` is ignored; weights are ones."""
        if self._size == 0:
            raise ValueError("cannot sample from an empty replay")
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        rng = np.random.default_rng() if rng is None else rng
        indices = rng.integers(0, self._size, size=batch_size, dtype=np.int64)
        return self.get(indices), indices, np.ones(batch_size, dtype=np.float32)

    def state_dict(self) -> dict[str, np.ndarray]:
        """Columns, ring position and size as numpy arrays (copies)."""
        return self._storage_state()

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a :meth:`state_dict`; capacity and columns must match."""
        self._load_storage_state(state)

    def __repr__(self) -> str:
        return f"UniformReplay(size={self._size}, capacity={self.capacity})"


def _leading_length(batch: Mapping[str, ArrayLike]) -> int:
    if not batch:
        raise ValueError("empty batch")
    first = np.asarray(next(iter(batch.values())))
    if first.ndim == 0:
        raise ValueError("batch columns must be arrays with a leading batch dimension")
    return int(first.shape[0])
