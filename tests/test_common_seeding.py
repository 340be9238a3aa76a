"""Seeding: one seed reproduces numpy, Python random and torch draws; workers get seed + 1000·id."""

from __future__ import annotations

import random
import subprocess
import sys

import numpy as np
import torch

from algorithms.common.seeding import WORKER_SEED_STRIDE, seed_everything, worker_seed


def _draws(seed: int, worker_id: int = 0) -> tuple[np.ndarray, float, torch.Tensor]:
    rng = seed_everything(seed, worker_id)
    return rng.random(3), random.random(), torch.rand(3)


def test_same_seed_same_draws_and_workers_differ():
    a, b, c = _draws(7), _draws(7), _draws(7, worker_id=1)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1] and torch.equal(a[2], b[2])
    assert not np.array_equal(a[0], c[0]) and a[1] != c[1]


def test_worker_seed():
    assert WORKER_SEED_STRIDE == 1000
    assert [worker_seed(5, i) for i in range(3)] == [5, 1005, 2005]
    np.testing.assert_array_equal(seed_everything(5, 2).random(2), np.random.default_rng(2005).random(2))


def test_common_package_does_not_import_torch():
    code = (
        "import sys; import algorithms.common as c; c.seed_everything(0, torch=False); "
        "c.NumpyMLP([([[1.0]], [0.0])])([1.0]); assert 'torch' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
