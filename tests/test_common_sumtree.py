"""Sum tree: consistency under batched updates with repeats, prefix-search brackets, clamping, proportionality."""

from __future__ import annotations

import numpy as np
import pytest

from algorithms.common.sumtree import SumTree

CHI2_999_4DOF = 18.467  # 99.9 % quantile of chi-square with 4 degrees of freedom


def _assert_consistent(tree: SumTree, naive: np.ndarray) -> None:
    s, m, n_leaves = tree.sum_nodes, tree.min_nodes, tree.n_leaves
    # Every internal node equals the sum (min) of its children; recomputed from children, so exactly.
    np.testing.assert_array_equal(s[1:n_leaves], s[2::2] + s[3::2])
    np.testing.assert_array_equal(m[1:n_leaves], np.minimum(m[2::2], m[3::2]))
    np.testing.assert_array_equal(tree.leaves(), naive)
    assert tree.total == pytest.approx(naive.sum(), rel=1e-9)
    positive = naive[naive > 0]
    assert tree.min == (positive.min() if positive.size else np.inf)


def test_capacity_rounds_up_to_power_of_two():
    assert SumTree(7).n_leaves == 8
    assert SumTree(8).n_leaves == 8
    assert SumTree(480_000).n_leaves == 2**19
    assert SumTree(1).n_leaves == 2
    with pytest.raises(ValueError):
        SumTree(0)


def test_batched_updates_with_repeated_indices_match_naive_array():
    rng = np.random.default_rng(1)
    capacity = 1000  # 1024 leaves: 24 padding leaves
    tree, naive = SumTree(capacity), np.zeros(capacity)
    for step in range(200):
        n = int(rng.integers(1, 300))
        idx = rng.integers(0, 40 if step % 3 == 0 else capacity, n)  # small range: many repeats
        pri = rng.exponential(1.0, n) * (rng.random(n) > 0.1)  # some zeros
        tree.update(idx, pri)
        for i, p in zip(idx, pri, strict=True):  # sequential semantics: the last write wins
            naive[i] = p
        if step % 20 == 0:
            _assert_consistent(tree, naive)
    _assert_consistent(tree, naive)
    np.testing.assert_array_equal(tree.get(np.arange(capacity)), naive)


def test_update_last_write_wins_and_scalar_broadcast():
    tree = SumTree(4)
    tree.update([2, 2, 2], [5.0, 1.0, 3.0])
    assert tree.get([2])[0] == 3.0 and tree.total == 3.0
    tree.update([0, 1], 2.0)
    np.testing.assert_array_equal(tree.leaves(), [2.0, 2.0, 3.0, 0.0])
    with pytest.raises(ValueError):
        tree.update([0], [-1.0])
    with pytest.raises(IndexError):
        tree.update([4], [1.0])


def test_prefix_search_brackets_cumsum():
    rng = np.random.default_rng(2)
    capacity = 777
    pri = rng.exponential(1.0, capacity) * (rng.random(capacity) > 0.2)
    tree = SumTree(capacity)
    tree.update(np.arange(capacity), pri)
    values = rng.random(20_000) * tree.total
    idx = tree.find_prefix_sum(values)
    cumsum = np.cumsum(pri)
    lower = np.where(idx > 0, cumsum[idx - 1], 0.0)
    tol = 1e-9 * tree.total
    assert np.all(lower <= values + tol)
    assert np.all(values < cumsum[idx] + tol)
    assert np.all(pri[idx] > 0)


def test_prefix_search_exact_on_integer_priorities():
    tree = SumTree(7)
    tree.update(np.arange(7), [0, 1, 2, 3, 4, 0, 10])
    values = np.array([0.0, 0.5, 1.0, 2.99, 3.0, 5.999, 6.0, 9.99, 10.0, 19.999])
    np.testing.assert_array_equal(tree.find_prefix_sum(values), [1, 1, 2, 2, 3, 3, 4, 4, 6, 6])


def test_zero_priority_leaves_are_never_returned():
    rng = np.random.default_rng(3)
    tree = SumTree(100)  # 28 padding leaves
    pri = np.zeros(100)
    live = rng.choice(100, 10, replace=False)
    pri[live] = rng.exponential(1.0, 10)
    tree.update(np.arange(100), pri)
    edges = np.cumsum(pri)  # draws exactly on every boundary as well as uniform ones
    values = np.concatenate([rng.random(50_000) * tree.total, edges, np.nextafter(edges, 0.0)])
    returned = np.unique(tree.find_prefix_sum(values))
    assert set(returned) <= set(live)


def test_draws_at_or_above_total_are_clamped_to_last_nonempty_slot():
    tree = SumTree(7)  # leaf 7 is padding
    tree.update(np.arange(7), [0, 1, 2, 3, 4, 10, 0])
    total = tree.total
    values = [total, np.nextafter(total, np.inf), 1.5 * total, np.inf]
    np.testing.assert_array_equal(tree.find_prefix_sum(values), [5, 5, 5, 5])
    assert tree.find_prefix_sum([-1.0])[0] == 1  # below zero: the first non-empty slot
    # Tiny priorities among huge ones: rounding in the descent must not land on an empty slot.
    tree.update(np.arange(7), [1e-300, 0, 1e300, 0, 1e-300, 0, 0])
    got = tree.find_prefix_sum(np.linspace(0, tree.total, 101))
    assert set(got) <= {0, 2, 4}


def test_empty_tree_search_raises():
    with pytest.raises(ValueError):
        SumTree(4).find_prefix_sum([0.0])
    tree = SumTree(4)
    tree.update([0], [1.0])
    with pytest.raises(ValueError):
        tree.find_prefix_sum([np.nan])


def test_sampling_frequencies_are_proportional_chi_square():
    pri = np.array([0, 1, 2, 3, 4, 0, 10], dtype=np.float64)
    tree = SumTree(len(pri))
    tree.update(np.arange(len(pri)), pri)
    rng = np.random.default_rng(4)
    n_draws = 200_000
    idx = tree.find_prefix_sum(rng.random(n_draws) * tree.total)
    counts = np.bincount(idx, minlength=tree.n_leaves)
    assert counts[pri.size :].sum() == 0  # padding leaf
    counts = counts[: pri.size]
    nonzero = pri > 0
    assert counts[~nonzero].sum() == 0
    expected = n_draws * pri[nonzero] / pri.sum()
    chi2 = float(np.sum((counts[nonzero] - expected) ** 2 / expected))
    assert chi2 < CHI2_999_4DOF, chi2


def test_set_leaves_rebuilds_same_tree_as_updates():
    rng = np.random.default_rng(5)
    pri = rng.exponential(1.0, 300) * (rng.random(300) > 0.3)
    a, b = SumTree(300), SumTree(300)
    a.update(np.arange(300), pri)
    b.set_leaves(pri)
    np.testing.assert_array_equal(a.sum_nodes, b.sum_nodes)
    np.testing.assert_array_equal(a.min_nodes, b.min_nodes)
    _assert_consistent(b, pri)
