"""Exploration schedules: the paper's linear ε (IV-C, Fig. 12) and Ape-X per-actor ε."""

from __future__ import annotations

import numpy as np
import pytest

from algorithms.common.schedules import (
    PAPER_EPSILON_DECAY_STEPS,
    PAPER_EPSILON_END,
    PAPER_EPSILON_START,
    linear_schedule,
    paper_epsilon,
    per_actor_epsilons,
)


def test_paper_epsilon_values():
    assert (PAPER_EPSILON_START, PAPER_EPSILON_END, PAPER_EPSILON_DECAY_STEPS) == (1.0, 0.1, 2_000_000)
    assert paper_epsilon(0) == 1.0
    assert paper_epsilon(1_000_000) == pytest.approx(0.55)
    assert paper_epsilon(2_000_000) == pytest.approx(0.1)
    assert paper_epsilon(6_000_000) == pytest.approx(0.1)
    assert isinstance(paper_epsilon(10), float)
    np.testing.assert_allclose(paper_epsilon(np.array([0, 1e6, 2e6, 3e6])), [1.0, 0.55, 0.1, 0.1])


def test_linear_schedule_edges():
    assert linear_schedule(0.0, 1.0, 10, -5) == 0.0
    assert linear_schedule(0.0, 1.0, 10, 2.5) == 0.25
    assert linear_schedule(2.0, 1.0, 0, 0) == 1.0  # zero duration: already at the end


def test_per_actor_epsilons():
    eps = per_actor_epsilons(8)
    assert eps[0] == pytest.approx(0.4)
    assert eps[-1] == pytest.approx(0.4**8)
    assert eps[-1] == pytest.approx(6.5536e-4)
    assert np.all(np.diff(eps) < 0)
    np.testing.assert_allclose(np.diff(np.log(eps)), 7.0 / (8 - 1) * np.log(0.4))  # log-spaced: alpha/(N-1) steps
    np.testing.assert_array_equal(per_actor_epsilons(1), [0.4])  # N = 1: no division by zero
    np.testing.assert_allclose(per_actor_epsilons(2, base=0.5, alpha=1.0), [0.5, 0.25])
    with pytest.raises(ValueError):
        per_actor_epsilons(0)
