"""Micro-benchmark of :class:`~algorithms.common.replay.PrioritizedReplay` at navsim scale (not a test).

Run ``python -m algorithms.common.bench_replay``; reference figures in docs/design_notes.md.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from algorithms.common.replay import DEFAULT_OBS_DIM, PrioritizedReplay

__all__ = ["bench"]


def _timed(fn: Callable[[], object], n_iter: int) -> float:
    """Mean µs per call of ``fn`` over ``n_iter`` calls (after a few warm-up calls)."""
    for _ in range(10):
        fn()
    start = time.perf_counter()
    for _ in range(n_iter):
        fn()
    return (time.perf_counter() - start) / n_iter * 1e6


def bench(capacity: int = 2**19, batch_size: int = 128, n_iter: int = 2000, seed: int = 0) -> dict[str, float]:
    """Print and return µs per ``sample(batch_size)``, per ``update_priorities(batch_size)``, per pair of
    them and per actor flush ``add(50, priorities)``, on a full replay of ``capacity`` items."""
    rng = np.random.default_rng(seed)
    replay = PrioritizedReplay(capacity=capacity)
    chunk = 65_536
    for start in range(0, capacity, chunk):
        n = min(chunk, capacity - start)
        obs = rng.standard_normal((n, DEFAULT_OBS_DIM), dtype=np.float32)
        replay.add(
            {
                "obs": obs,
                "action": rng.integers(0, 5, n),
                "reward": rng.standard_normal(n, dtype=np.float32),
                "next_obs": obs,
                "terminated": np.zeros(n, bool),
                "truncated": np.zeros(n, bool),
            },
            priorities=rng.exponential(1.0, n),
        )
    td = rng.exponential(1.0, batch_size)
    flush = replay.get(np.arange(50))
    flush_prio = rng.exponential(1.0, 50)
    state: dict[str, np.ndarray] = {}

    def sample() -> None:
        state["idx"] = replay.sample(batch_size, rng=rng)[1]

    def update() -> None:
        replay.update_priorities(state["idx"], td)

    def sample_update() -> None:
        sample()
        update()

    sample()
    results = {
        "sample_us": _timed(sample, n_iter),
        "update_us": _timed(update, n_iter),
        "sample_update_us": _timed(sample_update, n_iter),
        "add50_us": _timed(lambda: replay.add(flush, flush_prio), n_iter),
    }
    print(
        f"PrioritizedReplay capacity={capacity} (tree leaves {replay.tree.n_leaves}), batch {batch_size}: "
        f"sample {results['sample_us']:.0f} µs, update_priorities {results['update_us']:.0f} µs, "
        f"sample+update {results['sample_update_us']:.0f} µs, add(50) {results['add50_us']:.0f} µs"
    )
    return results


if __name__ == "__main__":
    bench()
