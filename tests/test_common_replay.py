"""Prioritized and uniform replay: sampling law, IS weights, priority write-back, FIFO wrap, checkpoints."""

from __future__ import annotations

import io

import numpy as np
import pytest

from algorithms.common.replay import (
    DEFAULT_CAPACITY,
    DEFAULT_INITIAL_MAX_PRIORITY,
    DEFAULT_IS_BETA,
    DEFAULT_PRIORITY_ALPHA,
    DEFAULT_PRIORITY_EPS,
    PrioritizedReplay,
    UniformReplay,
)

CHI2_999_4DOF = 18.467  # 99.9 % quantile of chi-square with 4 degrees of freedom


def make_batch(n: int, start: int = 0, obs_dim: int = 7) -> dict[str, np.ndarray]:
    """A batch whose item k carries the id ``start + k`` in obs[:, 0] and reward."""
    ids = np.arange(start, start + n)
    obs = np.zeros((n, obs_dim), np.float32)
    obs[:, 0] = ids
    return {
        "obs": obs,
        "action": ids % 5,
        "reward": ids.astype(np.float32),
        "next_obs": obs + 1,
        "terminated": ids % 2 == 0,
        "truncated": ids % 3 == 0,
    }


def test_defaults_and_column_dtypes():
    replay = PrioritizedReplay(capacity=8)
    defaults = (DEFAULT_CAPACITY, DEFAULT_PRIORITY_ALPHA, DEFAULT_IS_BETA, DEFAULT_PRIORITY_EPS)
    assert defaults == (480_000, 0.6, 0.4, 1e-6)
    assert PrioritizedReplay().tree.n_leaves == 2**19
    cols = replay.columns
    assert cols["obs"].shape == (8, 7) and cols["obs"].dtype == np.float32
    assert cols["action"].dtype == np.int64 and cols["reward"].dtype == np.float32
    assert cols["terminated"].dtype == np.bool_ and cols["truncated"].dtype == np.bool_
    replay.add(make_batch(3))
    batch = replay.get([0, 2])
    np.testing.assert_array_equal(batch["reward"], [0.0, 2.0])
    np.testing.assert_array_equal(batch["terminated"], [True, True])
    np.testing.assert_array_equal(batch["truncated"], [True, False])


def test_extra_columns_and_batch_validation():
    replay = PrioritizedReplay(capacity=4, extra_columns={"context": ((), np.int8), "q": ((5,), np.float32)})
    batch = make_batch(2) | {"context": np.array([1, 2]), "q": np.ones((2, 5))}
    replay.add(batch, priorities=[1.0, 2.0])
    assert replay.columns["q"].dtype == np.float32 and replay.get([1])["context"][0] == 2
    with pytest.raises(ValueError, match="missing"):
        replay.add(make_batch(2))
    with pytest.raises(ValueError, match="item shape"):
        replay.add(batch | {"q": np.ones((2, 4))})
    with pytest.raises(ValueError, match="leading length"):
        replay.add(batch | {"context": np.array([1, 2, 3])})
    with pytest.raises(ValueError, match="priorities"):
        replay.add(batch, priorities=[1.0])
    with pytest.raises(ValueError, match="clashes"):
        PrioritizedReplay(capacity=4, extra_columns={"obs": ((7,), np.float32)})
    assert replay.size == 2  # failed adds wrote nothing


def test_stored_priorities_and_running_max():
    alpha, eps = 0.6, 1e-6
    replay = PrioritizedReplay(capacity=16, alpha=alpha, eps=eps)
    replay.add(make_batch(2))  # no priorities: running max, initially 1
    np.testing.assert_allclose(replay.tree.get([0, 1]), DEFAULT_INITIAL_MAX_PRIORITY**alpha)
    replay.add(make_batch(3, 2), priorities=np.array([0.5, -3.0, 0.0]))  # actor |TD| (sign ignored)
    np.testing.assert_allclose(replay.tree.get([2, 3, 4]), (np.array([0.5, 3.0, 0.0]) + eps) ** alpha)
    assert replay.max_priority == pytest.approx(3.0 + eps)
    replay.add(make_batch(1, 5))
    assert replay.tree.get([5])[0] == pytest.approx((3.0 + eps) ** alpha)
    replay.update_priorities([0], [7.0])
    replay.add(make_batch(1, 6))
    assert replay.tree.get([6])[0] == pytest.approx((7.0 + eps) ** alpha)
    assert replay.mean_priority == pytest.approx(replay.tree.get(np.arange(7)).mean())


def test_sampling_frequencies_proportional_to_priority_power():
    alpha = DEFAULT_PRIORITY_ALPHA
    raw = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    replay = PrioritizedReplay(capacity=8, alpha=alpha)  # 3 empty slots must never be drawn
    replay.add(make_batch(5), priorities=raw)
    rng = np.random.default_rng(10)
    idx = np.concatenate([replay.sample(128, rng=rng)[1] for _ in range(1563)])  # ~200k draws
    counts = np.bincount(idx, minlength=8)
    assert counts[5:].sum() == 0
    p = (raw + replay.eps) ** alpha
    expected = idx.size * p / p.sum()
    chi2 = float(np.sum((counts[:5] - expected) ** 2 / expected))
    assert chi2 < CHI2_999_4DOF, chi2  # stratification only lowers the variance


def test_stratified_sampling_covers_every_segment():
    replay = PrioritizedReplay(capacity=128, alpha=1.0)
    replay.add(make_batch(128), priorities=np.ones(128))
    _, idx, _ = replay.sample(128, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(idx, np.arange(128))  # equal priorities: one draw per segment


def test_is_weights_match_naive_formula():
    rng = np.random.default_rng(11)
    n, alpha = 50, 0.6
    replay = PrioritizedReplay(capacity=64, alpha=alpha)
    raw = rng.exponential(1.0, n)
    replay.add(make_batch(n), priorities=raw)
    p = (raw + replay.eps) ** alpha
    prob = p / p.sum()
    for beta in (0.0, 0.4, 1.0):
        batch, idx, w = replay.sample(32, beta=beta, rng=rng)
        naive = (n * prob[idx]) ** -beta / np.max((n * prob) ** -beta)
        assert w.dtype == np.float32
        np.testing.assert_allclose(w, naive, rtol=1e-5)
        np.testing.assert_array_equal(batch["reward"], idx.astype(np.float32))
        if beta == 0.0:
            np.testing.assert_array_equal(w, np.ones(32, np.float32))
        assert np.all(w <= 1.0)
    np.testing.assert_allclose(replay.probabilities(np.arange(n)), prob)


def test_update_priorities_replaces_exactly_the_sampled_indices():
    rng = np.random.default_rng(12)
    replay = PrioritizedReplay(capacity=256)
    replay.add(make_batch(200), priorities=rng.exponential(1.0, 200))
    before = replay.tree.leaves()
    _, idx, _ = replay.sample(64, rng=rng)
    td = rng.standard_normal(idx.size)
    replay.update_priorities(idx, td)
    after = replay.tree.leaves()
    touched = np.zeros(256, bool)
    touched[idx] = True
    np.testing.assert_array_equal(after[~touched], before[~touched])
    last = {int(i): float(t) for i, t in zip(idx, td, strict=True)}  # duplicates: the last write wins
    for i, t in last.items():
        assert after[i] == pytest.approx((abs(t) + replay.eps) ** replay.alpha, rel=1e-12)
    with pytest.raises(IndexError):
        replay.update_priorities([200], [1.0])  # not stored yet
    with pytest.raises(ValueError):
        replay.update_priorities(idx, td[:-1])


def test_update_priorities_changes_sampling_as_predicted():
    replay = PrioritizedReplay(capacity=4, alpha=1.0)
    replay.add(make_batch(4), priorities=np.ones(4))
    replay.update_priorities([3], [9.0])  # p = [1, 1, 1, 9] (+eps): slot 3 drawn 3/4 of the time
    idx = np.concatenate([replay.sample(100, rng=np.random.default_rng(s))[1] for s in range(40)])
    assert np.mean(idx == 3) == pytest.approx(0.75, abs=0.01)


def test_fifo_wrap_overwrites_oldest_with_new_priority():
    replay = PrioritizedReplay(capacity=5, alpha=1.0)
    replay.add(make_batch(4), priorities=np.full(4, 1.0))
    assert replay.size == 4
    slots = replay.add(make_batch(3, 4), priorities=np.array([10.0, 20.0, 30.0]))
    np.testing.assert_array_equal(slots, [4, 0, 1])
    assert replay.size == 5
    np.testing.assert_array_equal(replay.get(np.arange(5))["reward"], [5, 6, 2, 3, 4])  # items 0, 1 gone
    np.testing.assert_allclose(replay.tree.get([4, 0, 1, 2]), np.array([10, 20, 30, 1]) + replay.eps)
    assert replay.tree.total == pytest.approx(10 + 20 + 30 + 1 + 1 + 5 * replay.eps)
    slots = replay.add(make_batch(12, 7), priorities=np.arange(12.0))  # larger than capacity: newest 5 kept
    assert replay.size == 5 and sorted(replay.get(np.arange(5))["reward"]) == [14, 15, 16, 17, 18]
    np.testing.assert_allclose(np.sort(replay.tree.leaves()), np.arange(7.0, 12.0) + replay.eps)


def _state_roundtrip(state: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    buf = io.BytesIO()
    np.savez(buf, **state)
    buf.seek(0)
    with np.load(buf) as npz:
        return {k: npz[k] for k in npz.files}


def test_prioritized_state_dict_round_trip_continues_identically():
    rng = np.random.default_rng(13)
    a = PrioritizedReplay(capacity=10, extra_columns={"context": ((), np.int8)})
    batch = make_batch(13) | {"context": np.arange(13) % 3}
    a.add(batch, priorities=rng.exponential(1.0, 13))
    a.update_priorities([1, 2], [50.0, 0.1])
    b = PrioritizedReplay(capacity=10, extra_columns={"context": ((), np.int8)})
    b.load_state_dict(_state_roundtrip(a.state_dict()))
    assert (b.size, b.max_priority) == (a.size, a.max_priority)
    np.testing.assert_array_equal(b.tree.sum_nodes, a.tree.sum_nodes)
    for replay in (a, b):  # same next slot, same running max, same draws
        replay.add({k: v[:2] for k, v in batch.items()})
    ra, rb = (r.sample(8, rng=np.random.default_rng(0)) for r in (a, b))
    np.testing.assert_array_equal(ra[1], rb[1])
    np.testing.assert_array_equal(ra[2], rb[2])
    for name in ra[0]:
        np.testing.assert_array_equal(ra[0][name], rb[0][name])
    with pytest.raises(ValueError, match="capacity"):
        PrioritizedReplay(capacity=11, extra_columns={"context": ((), np.int8)}).load_state_dict(a.state_dict())
    with pytest.raises(ValueError, match="alpha"):
        PrioritizedReplay(capacity=10, alpha=0.5, extra_columns={"context": ((), np.int8)}).load_state_dict(
            a.state_dict()
        )
    with pytest.raises(ValueError, match="columns"):
        PrioritizedReplay(capacity=10).load_state_dict(a.state_dict())


def test_uniform_replay_same_api():
    replay = UniformReplay(capacity=6)
    replay.add(make_batch(4), priorities=np.ones(4))
    batch, idx, w = replay.sample(1000, beta=0.4, rng=np.random.default_rng(14))
    assert set(idx) == {0, 1, 2, 3} and w.dtype == np.float32 and np.all(w == 1.0)
    np.testing.assert_array_equal(batch["reward"], idx.astype(np.float32))
    replay.update_priorities(idx, np.zeros(idx.size))
    replay.add(make_batch(4, 4))
    assert replay.size == 6
    np.testing.assert_array_equal(replay.get(np.arange(6))["reward"], [6, 7, 2, 3, 4, 5])
    other = UniformReplay(capacity=6)
    other.load_state_dict(_state_roundtrip(replay.state_dict()))
    np.testing.assert_array_equal(other.columns["obs"], replay.columns["obs"])
    assert other.add(make_batch(1, 8))[0] == replay.add(make_batch(1, 8))[0] == 2  # 8 written, ring at 8 % 6


def test_empty_replay_cannot_sample():
    for replay in (PrioritizedReplay(capacity=4), UniformReplay(capacity=4)):
        with pytest.raises(ValueError, match="empty"):
            replay.sample(4, rng=np.random.default_rng(0))
