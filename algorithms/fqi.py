"""Fitted Q iteration with Extra-Trees (Ernst, Geurts & Wehenkel, JMLR 6, 2005), the authors' earlier method.

Read top to bottom:

1. :class:`Config`: every hyperparameter, each with the source of its default.
2. :class:`Dataset`: the growing set F of four-tuples (x, u, r, x') plus the ``terminated`` flag.
3. :class:`FittedQIteration`: collection and regression mapped onto the driver's iterations.

How FQI maps onto the driver (one ``run_iteration`` = ``run.steps_per_iteration`` experiences, one metrics
row):

* every iteration collects experiences on N vessels (segmented episodes, all training scenarios) into F:
  uniformly random actions in the first round (Ernst et al. collect with a random policy), ε-greedy with
  respect to the current Q̂ in later rounds;
* when a collection round is complete (``round_steps`` experiences, or the run's budget is reached), the
  iteration also runs ``n_regression_iterations`` regressions on all of F:
  Q̂_k = fit({(x, u) -> r + γ·(1 − terminated)·max_u' Q̂_{k−1}(x', u')}), starting from Q̂_0 ≡ 0 in the first
  round and from the current Q̂ in later rounds (a warm start: the horizon keeps growing by N per round);
* ``terminated`` tuples (collision, channel end) do not bootstrap; ``truncated`` ones (segment done, time
  limit) do, from ``info["final_obs"]``, the state actually reached;
* Δ_k = |Q̂_k − Q̂_{k−1}| on the (x, u) of F is logged for every regression (``history`` and the ``logging``
  module) and its max / mean for the round's last regression go into the metrics row.

The action is an input column of one regressor (Ernst et al.'s X × U input space) or, with
``action_encoding = "per_action"``, each action has its own regressor on x alone. Any object with
``fit(X, y)`` / ``predict(X)`` can replace Extra-Trees (``regressor_factory``; the tests use a lookup table), but
only forests can be checkpointed: they are stored as arrays (:mod:`algorithms.common.array_forest`, no pickled
objects) and restored as :class:`~algorithms.common.array_forest.ArrayForest` predictors with bit-identical
predictions; later regressions fit new Extra-Trees on top of them (warm start).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from algorithms.base import IterationResult, Learner
from algorithms.common.array_forest import ArrayForest
from algorithms.common.tabular import BatchStepping, greedy
from algorithms.run_config import RunConfig
from algorithms.settings import ConfigError, check_sizes
from channels.limits import MAX_ENSEMBLE_TREES, MAX_REPEATS, MAX_STEPS_PER_ITERATION, MAX_WORKER_PROCESSES
from navsim.env.spec import N_ACTIONS

log = logging.getLogger(__name__)

Regressor = Any  # fit(X, y) -> self, predict(X) -> (n,)
RegressorFactory = Callable[[int], Regressor]  # random seed -> a fresh, unfitted regressor


@dataclass
class Config:
    """Fitted Q iteration settings (γ is the run's ``gamma``)."""

    # Extra-Trees: M = 50 trees (Ernst et al. 2005, §4.3, their recommended setting)
    n_estimators: int = 50
    # K = the number of inputs, i.e. all of them, state and action (Ernst et al. 2005: K = input dimension)
    max_features: float = 1.0
    # n_min = 2: fully grown trees (Ernst et al. 2005)
    min_samples_split: int = 2
    # scikit-learn's default; Ernst et al. constrain only the split size
    min_samples_leaf: int = 1
    # "input": the action is an input column of one regressor (Ernst et al. 2005, X x U); "per_action": one
    # regressor per action on the state alone (e.g. mushroom-rl's action regressors)
    action_encoding: str = "input"
    # N per round. Q_N looks N actions ahead; 40 covers a nominal segmented episode (2 x 650 m at 4 m/s,
    # 325 s = 33 actions, paper III-B/IV-C); the bound 2 gamma^N B_r / (1 - gamma)^2 is vacuous at gamma = 0.99
    n_regression_iterations: int = 40
    # experiences per collection round; each round ends with the regressions (50k tuples: about 5 s per
    # Extra-Trees fit on two cores; measured with scikit-learn 1.9.1, n_jobs=2, 50 trees)
    round_steps: int = 50_000
    # behaviour of the first round: uniformly random (Ernst et al. 2005 collect with a random policy)
    first_round_epsilon: float = 1.0
    # behaviour of later rounds: epsilon-greedy w.r.t. the current Q (0.1: the paper's final epsilon, IV-C)
    later_rounds_epsilon: float = 0.1
    # regressions continue from the current Q in later rounds (False: restart from Q_0 = 0 every round)
    warm_start: bool = True
    # worker threads of Extra-Trees fitting and prediction (the development machine has two cores)
    n_jobs: int = 2


class Dataset:
    """The four-tuples F as growing column arrays; ``next_obs`` is the state reached (final_obs at an end)."""

    def __init__(self, obs_dim: int):
        self.size = 0
        self.obs = np.zeros((0, obs_dim), dtype=np.float32)
        self.action = np.zeros(0, dtype=np.int64)
        self.reward = np.zeros(0, dtype=np.float32)
        self.next_obs = np.zeros((0, obs_dim), dtype=np.float32)
        self.terminated = np.zeros(0, dtype=bool)

    def add(self, obs: np.ndarray, action: np.ndarray, reward: np.ndarray, next_obs: np.ndarray,
            terminated: np.ndarray) -> None:
        n = len(obs)
        if self.size + n > len(self.obs):  # grow geometrically
            capacity = max(2 * len(self.obs), self.size + n, 1024)
            for key in ("obs", "action", "reward", "next_obs", "terminated"):
                old = getattr(self, key)
                new = np.zeros((capacity, *old.shape[1:]), dtype=old.dtype)
                new[: self.size] = old[: self.size]
                setattr(self, key, new)
        sl = slice(self.size, self.size + n)
        self.obs[sl], self.action[sl], self.reward[sl] = obs, action, reward
        self.next_obs[sl], self.terminated[sl] = next_obs, terminated
        self.size += n

    def columns(self) -> dict[str, np.ndarray]:
        return {key: getattr(self, key)[: self.size].copy()
                for key in ("obs", "action", "reward", "next_obs", "terminated")}

    def load(self, columns: dict[str, np.ndarray]) -> None:
        self.size = 0
        self.add(np.asarray(columns["obs"], np.float32), np.asarray(columns["action"], np.int64),
                 np.asarray(columns["reward"], np.float32), np.asarray(columns["next_obs"], np.float32),
                 np.asarray(columns["terminated"], bool))


def _predict(model: Regressor, x: np.ndarray, n_jobs: int) -> np.ndarray:
    """``model.predict``; a forest's tree predictions are summed in tree order, so results are reproducible
    (scikit-learn's threaded sum adds them in completion order, which changes the last bits)."""
    trees = getattr(model, "estimators_", None)
    if trees is None:
        return np.asarray(model.predict(x), dtype=np.float64)
    x = np.ascontiguousarray(x, dtype=np.float32)  # the trees' own input type
    if isinstance(model, ArrayForest):  # a forest restored from a checkpoint: all trees descend together
        parts = model.tree_predictions(x)
    elif n_jobs == 1 or len(x) < 5000:
        parts = [tree.predict(x, check_input=False) for tree in trees]
    else:
        from joblib import Parallel, delayed

        parts = Parallel(n_jobs=n_jobs, prefer="threads")(delayed(t.predict)(x, check_input=False) for t in trees)
    total = np.zeros(len(x), dtype=np.float64)
    for part in parts:
        total += part
    return total / len(trees)


class FittedQIteration(BatchStepping, Learner):
    """FQI: collect F with a random (then ε-greedy) behaviour, regress r + γ max Q̂ N times per round."""

    name: ClassVar[str] = "fqi"
    description: ClassVar[str] = "fitted Q iteration with Extra-Trees (Ernst et al. 2005)"
    Config: ClassVar[type] = Config
    diagnostic_keys: ClassVar[tuple[str, ...]] = ("epsilon", "dataset_size", "fqi_round", "q_delta_max",
                                                  "q_delta_mean", "q_mean", "regression_s")
    #: 1e5 experiences = two collection rounds. Not the paper's 6e6: fully grown Extra-Trees grow with the
    #: data (about 10 M nodes, 0.7 GB, and 20 s per regression at 1e5 tuples on two cores; measured with
    #: scikit-learn 1.9.1),
    #: so 6e6 tuples would need about 40 GB per model. Measured: 6e4 experiences in two rounds of N = 20 took
    #: 5 CPU-minutes and 3.9 GB peak memory (a 0.55 GB checkpoint); the default run needs about 15 CPU-minutes.
    default_steps: ClassVar[int] = 100_000

    def __init__(self, spec: Any, config: Config, seed: int, run: RunConfig | None = None,
                 regressor_factory: RegressorFactory | None = None):
        super().__init__(spec, config, seed, run)
        if config.action_encoding not in ("input", "per_action"):
            raise ConfigError(f"setting 'action_encoding' must be input or per_action, got {config.action_encoding!r}")
        for key in ("n_estimators", "min_samples_split", "min_samples_leaf", "n_regression_iterations",
                    "round_steps", "n_jobs"):
            if getattr(config, key) < 1:
                raise ConfigError(f"setting {key!r} must be >= 1, got {getattr(config, key)}")
        check_sizes(config, {"n_estimators": MAX_ENSEMBLE_TREES, "n_regression_iterations": MAX_REPEATS,
                             "round_steps": MAX_STEPS_PER_ITERATION, "n_jobs": MAX_WORKER_PROCESSES,
                             "min_samples_split": MAX_STEPS_PER_ITERATION, "min_samples_leaf": MAX_STEPS_PER_ITERATION})
        if not 0.0 < config.max_features <= 1.0:
            raise ConfigError(f"setting 'max_features' must be in (0, 1], got {config.max_features}")
        for key in ("first_round_epsilon", "later_rounds_epsilon"):
            if not 0.0 <= getattr(config, key) <= 1.0:
                raise ConfigError(f"setting {key!r} must be in [0, 1], got {getattr(config, key)}")
        self.n_actions = int(spec.n_actions)
        if getattr(spec, "rudder_set", "paper") != "paper":  # its tie-break towards amidships assumes the middle index
            raise ConfigError(f"{self.name} uses the paper's {N_ACTIONS} rudder levels only (rudder_set = \"paper\"), "
                              f"got rudder set {spec.rudder_set!r}")
        self.regressor_factory = regressor_factory or self._extra_trees
        self.models: list[Regressor] | None = None  # one (input) or n_actions (per_action) fitted regressors
        self.data = Dataset(int(spec.obs_dim))
        self.rng = np.random.default_rng(self.seed)
        self.init_batch()
        self.round = 0  # completed collection rounds (each ended by its regressions)
        self.history: list[dict[str, float]] = []  # one entry per regression

    def _extra_trees(self, seed: int) -> Regressor:
        from sklearn.ensemble import ExtraTreesRegressor

        c = self.config
        return ExtraTreesRegressor(n_estimators=c.n_estimators, max_features=c.max_features,
                                   min_samples_split=c.min_samples_split, min_samples_leaf=c.min_samples_leaf,
                                   n_jobs=c.n_jobs, random_state=seed)

    # ------------------------------------------------------------------ Q values and acting
    def _q(self, models: list[Regressor] | None, obs: np.ndarray) -> np.ndarray:
        """(B, n_actions) Q̂(x, u) for every action; zeros before the first fit (Q̂_0 ≡ 0)."""
        b = len(obs)
        if models is None:
            return np.zeros((b, self.n_actions))
        if self.config.action_encoding == "per_action":
            return np.stack([_predict(m, obs, self.config.n_jobs) for m in models], axis=1)
        rows = np.concatenate([np.repeat(obs, self.n_actions, axis=0),
                               np.tile(np.arange(self.n_actions), b)[:, None]], axis=1)
        return _predict(models[0], rows, self.config.n_jobs).reshape(b, self.n_actions)

    def _q_taken(self, models: list[Regressor] | None, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Q̂(x, u) of the tuples' own actions."""
        if models is None:
            return np.zeros(len(obs))
        if self.config.action_encoding == "per_action":
            out = np.zeros(len(obs))
            for u, m in enumerate(models):
                mask = action == u
                if mask.any():
                    out[mask] = _predict(m, obs[mask], self.config.n_jobs)
            return out
        return _predict(models[0], np.concatenate([obs, action[:, None]], axis=1), self.config.n_jobs)

    def epsilon(self) -> float:
        """The behaviour's exploration rate in the current collection round."""
        return self.config.first_round_epsilon if self.round == 0 else self.config.later_rounds_epsilon

    def act(self, observations: np.ndarray, explore: bool = False) -> np.ndarray:
        obs = np.asarray(observations, dtype=np.float32)
        eps = self.epsilon() if explore else 0.0
        random = self.rng.random(len(obs)) < eps if eps > 0 else np.zeros(len(obs), dtype=bool)
        actions = np.zeros(len(obs), dtype=np.int64)
        if (~random).any():
            actions[~random] = greedy(self._q(self.models, obs[~random]))
        actions[random] = self.rng.integers(0, self.n_actions, int(random.sum()))
        return actions

    # ------------------------------------------------------------------ the regressions
    def _fit(self, obs: np.ndarray, action: np.ndarray, target: np.ndarray, seed: int) -> list[Regressor]:
        if self.config.action_encoding == "input":
            model = self.regressor_factory(seed)
            model.fit(np.concatenate([obs, action[:, None]], axis=1).astype(np.float32), target)
            return [model]
        models = []
        for u in range(self.n_actions):
            mask = action == u
            model = self.regressor_factory(seed + u)
            if mask.any():
                model.fit(obs[mask], target[mask])
            else:  # an action absent from F: it keeps the value of Q_0 = 0
                model = _Constant(0.0)
            models.append(model)
        return models

    def regress(self) -> dict[str, float]:
        """N regressions of r + γ (1 − terminated) max_u' Q̂(x', u') on all of F; returns the last one's stats."""
        d = self.data.columns()
        models = self.models if (self.config.warm_start and self.models is not None) else None
        not_terminal = ~d["terminated"]
        q_prev = self._q_taken(models, d["obs"], d["action"])
        q_next_max = self._q(models, d["next_obs"]).max(axis=1)
        stats: dict[str, float] = {}
        t0 = time.perf_counter()
        for k in range(1, self.config.n_regression_iterations + 1):
            t_k = time.perf_counter()
            target = d["reward"].astype(np.float64) + self.run.gamma * np.where(not_terminal, q_next_max, 0.0)
            seed = int(np.random.SeedSequence([self.seed, self.round, k]).generate_state(1)[0] & 0x7FFFFFFF)
            models = self._fit(d["obs"], d["action"], target, seed)
            q_now = self._q_taken(models, d["obs"], d["action"])
            delta = np.abs(q_now - q_prev)
            stats = {"fqi_round": float(self.round + 1), "q_delta_max": float(delta.max()),
                     "q_delta_mean": float(delta.mean()), "q_mean": float(q_now.mean())}
            self.history.append({**stats, "iteration": float(k), "dataset_size": float(self.data.size),
                                 "fit_s": time.perf_counter() - t_k})
            log.info("fqi round %d iteration %d/%d: |dQ| max %.4g mean %.4g, Q mean %.4g (%.1f s)", self.round + 1,
                     k, self.config.n_regression_iterations, stats["q_delta_max"], stats["q_delta_mean"],
                     stats["q_mean"], time.perf_counter() - t_k)
            q_prev = q_now
            if k < self.config.n_regression_iterations:
                q_next_max = self._q(models, d["next_obs"]).max(axis=1)
        self.models = models
        self.round += 1
        return {**stats, "regression_s": time.perf_counter() - t0}

    # ------------------------------------------------------------------ the driver's interface
    def run_iteration(self) -> IterationResult:
        epsilon = self.epsilon()
        got = self.collect(lambda s: self.data.add(s.obs, s.action, s.reward, s.reached_obs, s.terminated))
        diagnostics = {"epsilon": epsilon, "dataset_size": float(self.data.size), "fqi_round": float(self.round),
                       "q_delta_max": math.nan, "q_delta_mean": math.nan, "q_mean": math.nan,
                       "regression_s": math.nan}
        round_end = (self.round + 1) * self.config.round_steps
        if self.env_steps >= round_end or self.env_steps >= self.run.steps:
            diagnostics.update(self.regress())
        return IterationResult(self.env_steps, got.returns, got.lengths, diagnostics)

    def state_dict(self) -> dict[str, Any]:
        """The fitted Q̂ as arrays (:func:`model_state`: no pickled objects), F's columns, counters, RNG."""
        return {"models": None if self.models is None else [model_state(m) for m in self.models],
                "dataset": self.data.columns(), "env_steps": self.env_steps, "round": self.round,
                "history": list(self.history), "rng": self.rng.bit_generator.state,
                "environment": self.batch_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restored forests predict with :class:`ArrayForest`; later regressions fit new Extra-Trees."""
        if state["models"] is not None and type(state["models"]) is not list:
            raise ValueError("the checkpoint's 'models' must be a list of stored regressors")
        models = None if state["models"] is None else [model_from_state(m) for m in state["models"]]
        expected = 1 if self.config.action_encoding == "input" else self.n_actions
        if models is not None and len(models) != expected:
            raise ConfigError(f"the checkpoint holds {len(models)} regressor(s); action_encoding = "
                              f"{self.config.action_encoding!r} needs {expected}")
        self.models = models
        self.data.load(state["dataset"])
        self.env_steps = int(state["env_steps"])
        self.round = int(state["round"])
        self.history = list(state["history"])
        self.rng.bit_generator.state = state["rng"]
        self.restore_batch(state.get("environment"))


class _Constant:
    """A regressor that always predicts one value (an action that never occurs in F)."""

    def __init__(self, value: float):
        self.value = float(value)

    def predict(self, x: np.ndarray) -> np.ndarray:
        return np.full(len(x), self.value)


def model_state(model: Regressor) -> dict[str, Any]:
    """A fitted regressor as plain data and arrays: a forest's trees as arrays (:mod:`algorithms.common.array_forest`),
    a constant as its value. Any other regressor cannot be stored safely (ConfigError)."""
    if isinstance(model, _Constant):
        return {"kind": "constant", "value": model.value}
    if isinstance(model, ArrayForest):
        return {"kind": "forest", **model.state()}
    try:
        return {"kind": "forest", **ArrayForest.from_sklearn(model).state()}
    except TypeError:
        raise ConfigError(f"an fqi regressor of type {type(model).__module__}.{type(model).__qualname__} cannot be "
                          f"stored in a checkpoint safely: only Extra-Trees / random forests (stored as arrays) "
                          f"can; train with the default regressor to save checkpoints") from None


def model_from_state(state: dict[str, Any]) -> Regressor:
    """Reverse :func:`model_state`: an :class:`ArrayForest` (prediction only) or a :class:`_Constant`."""
    kind = state.get("kind") if isinstance(state, dict) else None
    if kind == "constant":
        value = state["value"]
        if type(value) not in (int, float):
            raise ValueError(f"a stored constant regressor's value must be a number, got {type(value).__name__}")
        return _Constant(value)
    if kind == "forest":
        return ArrayForest.from_state(state)
    raise ValueError(f"unknown stored regressor kind {kind!r}")
