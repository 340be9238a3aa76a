"""Tabular Q-learning: convergence to value iteration's Q* on a tiny chain MDP, update semantics, checkpoints.

The chain MDP (also used by test_fqi.py) has the batch environment's interface:

States 0..G on column 0 of a 7-wide observation (the other columns stay 0). Action 1 moves right, action 0
moves left (state 0 stays put and earns ``trap_reward``: a small local optimum). Reaching G earns 1 and
*terminates*. After ``time_limit`` actions an episode is *truncated* (a learner must bootstrap there, or it
underestimates the states far from G). Episodes start in a uniformly random state in 0..G-1, and ending
vessels auto-reset (SAME_STEP, with ``info["final_obs"]`` the state reached), as in ``BatchChannelEnv``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

N_CHAIN = 5  # states 0..4, the last one terminal
GOAL = N_CHAIN - 1
TRAP_REWARD = 0.05
GAMMA = 0.9


@dataclass(frozen=True)
class ChainSpec:
    obs_dim: int = 7
    n_actions: int = 2


def chain_obs(states: np.ndarray) -> np.ndarray:
    obs = np.zeros((len(states), 7), dtype=np.float32)
    obs[:, 0] = states
    return obs


class ChainEnv:
    def __init__(self, n_vessels: int = 8, seed: int = 0, time_limit: int = 3):
        self.n, self.time_limit = n_vessels, time_limit
        self.rng = np.random.default_rng(seed)
        self.state = np.zeros(n_vessels, dtype=np.int64)
        self.t = np.zeros(n_vessels, dtype=np.int64)
        self.ret = np.zeros(n_vessels)

    @property
    def num_envs(self) -> int:
        return self.n

    def reset(self, seed: int | None = None) -> np.ndarray:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.state = self.rng.integers(0, GOAL, self.n)
        self.t[:] = 0
        self.ret[:] = 0
        return chain_obs(self.state)

    def step(self, actions):
        a = np.asarray(actions)
        assert a.shape == (self.n,) and a.min() >= 0 and a.max() < 2
        nxt, reward, terminated = transition(self.state, a)
        self.t += 1
        self.ret += reward
        truncated = ~terminated & (self.t >= self.time_limit)
        final = terminated | truncated
        final_obs = chain_obs(nxt)
        episode = {"return": self.ret.copy(), "length": self.t.astype(float)}
        self.state = np.where(final, self.rng.integers(0, GOAL, self.n), nxt)
        self.t[final] = 0
        self.ret[final] = 0.0
        info = {"_final": final, "final_obs": final_obs, "episode": episode}
        return chain_obs(self.state), reward.astype(np.float32), terminated, truncated, info


def transition(state: np.ndarray, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    nxt = np.where(action == 1, state + 1, np.maximum(state - 1, 0))
    reward = np.where(nxt == GOAL, 1.0, np.where((state == 0) & (action == 0), TRAP_REWARD, 0.0))
    return nxt, reward, nxt == GOAL


def value_iteration(n_iterations: int, gamma: float = GAMMA) -> np.ndarray:
    """Q_N (N-step value iteration from Q_0 = 0) over the non-terminal states 0..G-1: shape (G, 2)."""
    states = np.repeat(np.arange(GOAL), 2)
    actions = np.tile(np.arange(2), GOAL)
    nxt, reward, terminated = transition(states, actions)
    reward = reward.astype(np.float32).astype(np.float64)  # environments hand out float32 rewards
    q = np.zeros((GOAL + 1, 2))  # row G (terminal) stays 0
    for _ in range(n_iterations):
        target = reward + gamma * np.where(terminated, 0.0, q[nxt].max(axis=1))
        q = q.copy()
        q[states, actions] = target
    return q[:GOAL]


def make_chain_env(time_limit: int = 3):
    def make_env(n_vessels: int | None = None, seed: int | None = None, **_):
        return ChainEnv(n_vessels or 8, seed or 0, time_limit)

    return make_env


# ---------------------------------------------------------------------------------------------- the tests
import dataclasses  # noqa: E402

import pytest  # noqa: E402

from algorithms.qlearning import EDGE_FIELDS, Config, TabularQLearning  # noqa: E402
from algorithms.run_config import RunConfig  # noqa: E402
from algorithms.settings import ConfigError  # noqa: E402

CHAIN_EDGES = {name: () for name in EDGE_FIELDS} | {"edges_dist_to_path": (0.5, 1.5, 2.5, 3.5)}


def chain_learner(steps: int, seed: int = 0, **settings) -> TabularQLearning:
    config = dataclasses.replace(Config(), **(CHAIN_EDGES | settings))
    run = RunConfig(steps=steps, n_vessels=8, gamma=GAMMA, seed=seed)
    learner = TabularQLearning(ChainSpec(), config, seed, run)
    learner.setup(make_chain_env())
    while learner.env_steps < steps:
        learner.run_iteration()
    return learner


def chain_q(learner) -> np.ndarray:
    return learner.q_values(chain_obs(np.arange(GOAL)))


def test_value_iteration_reference_is_q_star():
    q_star = value_iteration(500)
    np.testing.assert_allclose(value_iteration(501), q_star, atol=1e-12)
    assert q_star[GOAL - 1, 1] == pytest.approx(1.0)
    assert (q_star.argmax(axis=1) == 1).all()  # right everywhere, although state 0 has its small trap reward


def test_constant_rate_converges_to_q_star():
    learner = chain_learner(20_000, lr_schedule="constant", lr=0.1, epsilon_start=0.3, epsilon_end=0.3)
    np.testing.assert_allclose(chain_q(learner), value_iteration(500), atol=1e-3)
    assert (learner.act(chain_obs(np.arange(GOAL))) == 1).all()


def test_visit_count_rate_converges_to_q_star():
    learner = chain_learner(20_000, lr_schedule="visit", lr_omega=0.6, epsilon_start=0.3, epsilon_end=0.3)
    np.testing.assert_allclose(chain_q(learner), value_iteration(500), atol=1e-2)


def test_truncation_bootstraps():
    """With a 3-action limit no episode from state 0 reaches the goal: only bootstrapping at truncated ends
    propagates the goal's value back; treating them as terminal would leave Q(0, right) far below Q*."""
    learner = chain_learner(20_000, lr_schedule="constant", lr=0.1, epsilon_start=0.3, epsilon_end=0.3)
    assert chain_q(learner)[0, 1] == pytest.approx(GAMMA ** (GOAL - 1), abs=1e-3)


def test_sparse_table_matches_dense():
    kwargs = dict(lr_schedule="constant", lr=0.2, epsilon_start=0.5, epsilon_end=0.5)
    dense = chain_learner(3_000, table="dense", **kwargs)
    sparse = chain_learner(3_000, table="sparse", **kwargs)
    assert not dense.table.sparse and sparse.table.sparse
    np.testing.assert_array_equal(chain_q(dense), chain_q(sparse))
    assert sparse.table.n_rows == GOAL  # the terminal state is never a start state, so never stored
    assert dense.table.states_visited == sparse.table.states_visited == GOAL


def test_auto_table_is_sparse_when_large():
    big = TabularQLearning(ChainSpec(), dataclasses.replace(Config(), **CHAIN_EDGES, dense_max_cells=4), 0)
    assert big.table.sparse
    default = TabularQLearning(ChainSpec(), Config(), 0)
    assert not default.table.sparse and default.discretise.n_states == 9 * 9 * 7 * 5 * 5 * 4 * 5


def _one_state_learner(**settings) -> TabularQLearning:
    config = dataclasses.replace(Config(), **(CHAIN_EDGES | settings))
    return TabularQLearning(ChainSpec(), config, 0, RunConfig(gamma=GAMMA))


def test_repeated_pairs_in_one_batch_visit_rate_is_the_sample_average():
    learner = _one_state_learner(lr_schedule="visit", lr_omega=1.0)
    obs = chain_obs(np.zeros(4, dtype=np.int64))
    terminated = np.ones(4, dtype=bool)  # targets = rewards
    learner.update(obs[:2], np.array([1, 1]), np.array([1.0, 2.0], np.float32), obs[:2], terminated[:2])
    learner.update(obs, np.array([1, 1, 1, 0]), np.array([3.0, 4.0, 5.0, 7.0], np.float32), obs, terminated)
    q = chain_q(learner)[0]
    assert q[1] == pytest.approx(np.mean([1, 2, 3, 4, 5]))  # five samples averaged, order-free
    assert q[0] == pytest.approx(7.0)  # a first visit takes the target (alpha = 1)
    assert learner.table.n[0].tolist() == [1, 5]


def test_repeated_pairs_with_equal_targets_equal_sequential_updates():
    learner = _one_state_learner(lr_schedule="constant", lr=0.1)
    obs = chain_obs(np.zeros(3, dtype=np.int64))
    learner.update(obs, np.ones(3, dtype=np.int64), np.full(3, 2.0, np.float32), obs, np.ones(3, dtype=bool))
    sequential = 0.0
    for _ in range(3):
        sequential += 0.1 * (2.0 - sequential)
    assert chain_q(learner)[0, 1] == pytest.approx(sequential, abs=1e-12)


def test_state_dict_round_trip():
    learner = chain_learner(2_000, lr_schedule="constant", lr=0.3, epsilon_start=0.5, epsilon_end=0.5)
    state = learner.state_dict()
    clone = _one_state_learner(lr_schedule="constant", lr=0.3, epsilon_start=0.5, epsilon_end=0.5)
    clone.load_state_dict(state)
    np.testing.assert_array_equal(chain_q(clone), chain_q(learner))
    assert clone.env_steps == learner.env_steps
    np.testing.assert_array_equal(clone.act(chain_obs(np.arange(GOAL)), explore=True),
                                  learner.act(chain_obs(np.arange(GOAL)), explore=True))  # same RNG state too
    wrong = _one_state_learner(edges_dist_to_path=(0.5,))
    with pytest.raises(ConfigError, match="does not match"):
        wrong.load_state_dict(state)


def test_greedy_ties_go_to_midships():
    learner = TabularQLearning(ChainSpec(n_actions=5), Config(), 0)
    assert (learner.act(np.zeros((3, 7), np.float32)) == 2).all()  # an empty table: rudder 0


@pytest.mark.parametrize("settings, message", [
    ({"edges_cog_error": (0.1, 0.1)}, "strictly increasing"),
    ({"table": "hash"}, "auto, dense or sparse"),
    ({"lr_schedule": "exp"}, "visit or constant"),
    ({"lr": 0.0}, "'lr'"),
    ({"epsilon_end": 1.5}, "epsilon_end"),
])
def test_bad_config(settings, message):
    with pytest.raises(ConfigError, match=message):
        TabularQLearning(ChainSpec(), dataclasses.replace(Config(), **settings), 0)
