"""Fitted Q iteration: N regressions with a lookup table are N-step value iteration; Extra-Trees find the
optimal policy of the same chain MDP (tests/test_qlearning.py); collection rounds, checkpoints, diagnostics."""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest
from test_qlearning import GAMMA, GOAL, ChainSpec, chain_obs, make_chain_env, value_iteration

from algorithms.fqi import Config, FittedQIteration
from algorithms.run_config import RunConfig
from algorithms.settings import ConfigError


class LookupTable:
    """An exact "regressor": the mean target of each distinct input row; unseen rows predict 0."""

    def __init__(self, seed: int = 0):
        self.table: dict[bytes, float] = {}

    def fit(self, x: np.ndarray, y: np.ndarray) -> LookupTable:
        rows, inverse = np.unique(np.asarray(x, np.float32), axis=0, return_inverse=True)
        means = np.bincount(inverse.ravel(), weights=y) / np.bincount(inverse.ravel())
        self.table = {row.tobytes(): float(m) for row, m in zip(rows, means, strict=True)}
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        return np.array([self.table.get(row.tobytes(), 0.0) for row in np.asarray(x, np.float32)])


def chain_fqi(steps: int, regressor_factory=None, seed: int = 0, **settings) -> FittedQIteration:
    config = dataclasses.replace(Config(), **settings)
    run = RunConfig(steps=steps, n_vessels=8, gamma=GAMMA, seed=seed, steps_per_iteration=200)
    learner = FittedQIteration(ChainSpec(), config, seed, run, regressor_factory=regressor_factory)
    learner.setup(make_chain_env())
    results = []
    while learner.env_steps < steps:
        results.append(learner.run_iteration())
    learner.results = results
    return learner


def chain_q(learner: FittedQIteration) -> np.ndarray:
    return learner._q(learner.models, chain_obs(np.arange(GOAL)))


@pytest.mark.parametrize("encoding", ["input", "per_action"])
@pytest.mark.parametrize("n_iterations", [1, 2, 7])
def test_lookup_table_reproduces_n_step_value_iteration(encoding, n_iterations):
    learner = chain_fqi(1_000, LookupTable, n_regression_iterations=n_iterations, action_encoding=encoding)
    assert learner.round == 1 and learner.data.size == 1_000
    np.testing.assert_allclose(chain_q(learner), value_iteration(n_iterations), rtol=0, atol=1e-12)


def test_delta_is_the_change_between_iterations():
    learner = chain_fqi(1_000, LookupTable, n_regression_iterations=4)
    history = learner.history
    assert [h["iteration"] for h in history] == [1, 2, 3, 4]
    # tuples reach every (s, a); Delta_k = max |Q_k - Q_{k-1}| over them
    expected = [np.abs(value_iteration(k) - value_iteration(k - 1)).max() for k in range(1, 5)]
    np.testing.assert_allclose([h["q_delta_max"] for h in history], expected, atol=1e-12)
    last = learner.results[-1].diagnostics
    assert last["q_delta_max"] == pytest.approx(expected[-1]) and last["fqi_round"] == 1
    assert all(math.isnan(r.diagnostics["q_delta_max"]) for r in learner.results[:-1])  # collection-only rows


def test_rounds_warm_start_and_extend_the_horizon():
    learner = chain_fqi(1_000, LookupTable, n_regression_iterations=2, round_steps=400,
                        later_rounds_epsilon=1.0)
    assert learner.round == 3  # rounds end at 400, 800 and at the budget (1,000)
    np.testing.assert_allclose(chain_q(learner), value_iteration(6), atol=1e-12)
    cold = chain_fqi(1_000, LookupTable, n_regression_iterations=2, round_steps=400, later_rounds_epsilon=1.0,
                     warm_start=False)
    np.testing.assert_allclose(chain_q(cold), value_iteration(2), atol=1e-12)
    assert [r.diagnostics["epsilon"] for r in learner.results[:2]] == [1.0, 1.0]


def test_extra_trees_greedy_policy_is_optimal():
    learner = chain_fqi(2_000, n_regression_iterations=30, n_estimators=10)
    optimal = value_iteration(500).argmax(axis=1)
    np.testing.assert_array_equal(learner.act(chain_obs(np.arange(GOAL))), optimal)
    assert np.abs(chain_q(learner) - value_iteration(30)).max() < 0.05


def test_act_before_fit_is_midships_and_explore_is_random():
    learner = FittedQIteration(ChainSpec(n_actions=5), Config(), 0)
    assert learner.models is None
    assert (learner.act(np.zeros((4, 7), np.float32)) == 2).all()
    explored = learner.act(np.zeros((400, 7), np.float32), explore=True)  # first round: uniformly random
    assert set(explored.tolist()) == {0, 1, 2, 3, 4}


def test_state_dict_holds_models_and_dataset():
    learner = chain_fqi(1_000, n_regression_iterations=3, n_estimators=5, round_steps=600)
    state = learner.state_dict()
    assert len(state["models"]) == 1 and state["models"][0]["kind"] == "forest"  # arrays, no pickled objects
    assert len(state["dataset"]["obs"]) == 1_000
    clone = FittedQIteration(ChainSpec(), dataclasses.replace(Config(), n_estimators=5, round_steps=600), 0,
                             RunConfig(gamma=GAMMA))
    clone.load_state_dict(pickle.loads(pickle.dumps(state)))
    probe = chain_obs(np.arange(GOAL))
    np.testing.assert_array_equal(clone.act(probe), learner.act(probe))
    np.testing.assert_array_equal(chain_q(clone), chain_q(learner))
    assert clone.round == learner.round == 2 and clone.data.size == 1_000
    per_action = FittedQIteration(ChainSpec(), dataclasses.replace(Config(), action_encoding="per_action"), 0)
    with pytest.raises(ConfigError, match="regressor"):
        per_action.load_state_dict(state)


def test_same_seed_same_fit():
    a = chain_fqi(600, n_regression_iterations=3, n_estimators=5, seed=3)
    b = chain_fqi(600, n_regression_iterations=3, n_estimators=5, seed=3)
    np.testing.assert_array_equal(chain_q(a), chain_q(b))
    assert a.history[-1]["q_delta_mean"] == b.history[-1]["q_delta_mean"]


@pytest.mark.parametrize("settings, message", [
    ({"action_encoding": "onehot"}, "input or per_action"),
    ({"n_regression_iterations": 0}, "n_regression_iterations"),
    ({"max_features": 0.0}, "max_features"),
    ({"later_rounds_epsilon": -0.1}, "later_rounds_epsilon"),
])
def test_bad_config(settings, message):
    with pytest.raises(ConfigError, match=message):
        FittedQIteration(ChainSpec(), dataclasses.replace(Config(), **settings), 0)
