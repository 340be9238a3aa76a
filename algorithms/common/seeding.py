"""One seed for everything: numpy Generator, Python ``random`` and (optionally) torch; per-worker seeds."""

from __future__ import annotations

import random

import numpy as np

__all__ = ["WORKER_SEED_STRIDE", "worker_seed", "seed_everything"]

# Project convention (issue brief): worker i uses seed + 1000·i, leaving seed + 1 .. seed + 999 free for
# per-episode or evaluation offsets within one worker.
WORKER_SEED_STRIDE = 1000


def worker_seed(seed: int, worker_id: int) -> int:
    """Seed of worker ``worker_id`` derived from the run seed: ``seed + 1000·worker_id``."""
    if worker_id < 0:
        raise ValueError(f"worker_id must be >= 0, got {worker_id}")
    return int(seed) + WORKER_SEED_STRIDE * int(worker_id)


def seed_everything(seed: int, worker_id: int = 0, torch: bool = True) -> np.random.Generator:
    """Seed Python ``random``, torch (if ``torch`` and installed) and return a fresh numpy Generator.

    The effective seed is :func:`worker_seed` ``(seed, worker_id)``. Pass ``torch=False`` in processes that
    only use numpy (e.g. actors acting with :class:`~algorithms.common.networks.NumpyMLP`), which then never
    import torch. Thread the returned Generator through the code instead of using ``np.random`` globals.
    """
    s = worker_seed(seed, worker_id)
    random.seed(s)
    if torch:
        try:
            import torch as _torch
        except ImportError:
            pass
        else:
            _torch.manual_seed(s)
    return np.random.default_rng(s)
