"""Tabular Q-learning on a discretised observation (paper II-A, Eq. 3), trained on the batched environment.

Read top to bottom:

1. :class:`Config`: every hyperparameter, each with the source of its default.
2. :class:`Discretiser`: per-variable bin edges -> one integer state index per observation row.
3. :class:`QTable`: a dense ``(states, actions)`` array when it is small enough, otherwise a sparse table
   (sorted keys + rows, vectorised with ``np.searchsorted``); both give the same answers.
4. :class:`TabularQLearning`: ε-greedy collection on N vessels at once and one vectorised update per
   batched step.

Update semantics (one batched step of N vessels):

* targets are synchronous: every target ``r + γ·max_a' Q(s', a')`` reads the table *before* the step;
* ``terminated`` transitions (collision, channel end) do not bootstrap; ``truncated`` ones (segment done,
  time limit) bootstrap from ``info["final_obs"]``, the state the vessel actually reached;
* the k occurrences of one (s, a) in a batch act as k sequential updates towards their *mean* target: the
  cell moves by ``α_eff = 1 − Π_i (1 − α_i)`` with α_i the learning rate of the i-th occurrence. This is
  exactly k sequential updates when the k targets are equal, and exactly the running sample average for
  ``α = 1/(1+n)`` (ω = 1); with distinct targets and a constant α it weights them equally instead of
  favouring the last one (the order inside a batch is arbitrary anyway).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from algorithms.base import IterationResult, Learner
from algorithms.common.schedules import (
    PAPER_EPSILON_DECAY_STEPS,
    PAPER_EPSILON_END,
    PAPER_EPSILON_START,
    linear_schedule,
)
from algorithms.common.tabular import BatchStepping, greedy
from algorithms.run_config import RunConfig
from algorithms.settings import ConfigError
from algorithms.shared_settings import PAPER_BUDGET_EXPERIENCES
from navsim.env.spec import N_ACTIONS

EDGE_FIELDS = ("edges_dist_to_path", "edges_cog_error", "edges_rate_of_turn", "edges_lat_wind_vel",
               "edges_lat_curr_vel", "edges_dist_to_waypoint", "edges_next_seg_diff_angle")


@dataclass
class Config:
    """Tabular Q-learning settings.

    Bin edges are in the units of the observation, i.e. after the Table 2 dividing factors (the context
    variable is in radians); a variable with no edges is ignored (one bin). Values outside the outer edges
    fall into the outer bins. The defaults give 9·9·7·5·5·4·5 = 283,500 states x 5 actions = 1.4 M cells.
    """

    # Table 1: +-100 m from the path (scaled +-1); edges at 5, 15, 30 and 60 m each side: finest near the path
    edges_dist_to_path: tuple[float, ...] = (-0.6, -0.3, -0.15, -0.05, 0.05, 0.15, 0.3, 0.6)
    # Table 2 factor 0.15 pi = 27 deg is the largest course error seen in practice: edges at 0.8, 2.7, 8, 16 deg
    edges_cog_error: tuple[float, ...] = (-0.6, -0.3, -0.1, -0.03, 0.03, 0.1, 0.3, 0.6)
    # Table 2 factor 0.0015 pi rad/s = 0.27 deg/s: edges at 0.013, 0.04 and 0.11 deg/s each way
    edges_rate_of_turn: tuple[float, ...] = (-0.4, -0.15, -0.05, 0.05, 0.15, 0.4)
    # Table 1 +-8 m/s, factor 4 (scaled +-2): the 20 kn scenario wind shows as about 0 to 2.6
    edges_lat_wind_vel: tuple[float, ...] = (-1.5, -0.5, 0.5, 1.5)
    # Table 1 +-1 m/s, factor 0.2 (scaled +-5): edges at 0.03 and 0.1 m/s each way
    edges_lat_curr_vel: tuple[float, ...] = (-0.5, -0.15, 0.15, 0.5)
    # Table 1 0 to 1000 m, factor 1000; L_segment = 650 m (paper IV-C): edges at 100, 250 and 450 m
    edges_dist_to_waypoint: tuple[float, ...] = (0.1, 0.25, 0.45)
    # context (III-B), radians, unscaled: straight ahead, gentle and sharp bends to either side (3 and 11 deg)
    edges_next_seg_diff_angle: tuple[float, ...] = (-0.2, -0.05, 0.05, 0.2)
    # dense table up to this many cells (1e7 float64 = 80 MB), sparse beyond (our choice)
    dense_max_cells: int = 10_000_000
    # "auto" (dense up to dense_max_cells), "dense" or "sparse"
    table: str = "auto"
    # initial value of every cell (0: rewards are in [0, 1] per step, -10 on collision; Eq. 6-10)
    q_init: float = 0.0
    # "visit": alpha = 1 / (1 + n(s, a))^omega (Even-Dar & Mansour 2003, polynomial rates); "constant": lr
    lr_schedule: str = "visit"
    # the constant learning rate (our choice: 0.1)
    lr: float = 0.1
    # omega of the visit-count schedule, in (0.5, 1] for convergence (Even-Dar & Mansour 2003); 0.8 is theirs
    lr_omega: float = 0.8
    # epsilon: linear 1.0 -> 0.1 over 2e6 collected experiences (paper IV-C, Fig. 12)
    epsilon_start: float = PAPER_EPSILON_START
    epsilon_end: float = PAPER_EPSILON_END
    epsilon_decay_steps: int = PAPER_EPSILON_DECAY_STEPS


class Discretiser:
    """Per-variable bin edges -> one flat state index (int64) per observation row."""

    def __init__(self, edges: list[tuple[float, ...]]):
        self.edges = [np.asarray(e, dtype=np.float64) for e in edges]
        self.shape = tuple(len(e) + 1 for e in self.edges)
        self.n_states = math.prod(self.shape)
        strides = np.ones(len(self.shape), dtype=np.int64)
        for i in range(len(self.shape) - 2, -1, -1):
            strides[i] = strides[i + 1] * self.shape[i + 1]
        self.strides = strides

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        index = np.zeros(len(obs), dtype=np.int64)
        for i, edges in enumerate(self.edges):
            if len(edges):
                index += np.searchsorted(edges, obs[:, i], side="right") * self.strides[i]
        return index


class QTable:
    """Q values and visit counts n(s, a); rows are states. Dense: row = state; sparse: rows made on first visit."""

    def __init__(self, n_states: int, n_actions: int, q_init: float, sparse: bool):
        self.n_states, self.n_actions, self.q_init, self.sparse = n_states, n_actions, float(q_init), sparse
        capacity = 1024 if sparse else n_states
        self.q = np.full((capacity, n_actions), self.q_init, dtype=np.float64)
        self.n = np.zeros((capacity, n_actions), dtype=np.int64)
        self.n_rows = 0 if sparse else n_states
        self.keys = np.zeros(0, dtype=np.int64)  # sparse: stored states, sorted
        self.key_rows = np.zeros(0, dtype=np.int64)  # sparse: the row of each key
        self.states_visited = 0

    def lookup(self, states: np.ndarray) -> np.ndarray:
        """Row of each state, -1 where a sparse table has none."""
        if not self.sparse:
            return states
        pos = np.searchsorted(self.keys, states)
        found = pos < len(self.keys)
        found[found] = self.keys[pos[found]] == states[found]
        return np.where(found, self.key_rows[np.minimum(pos, len(self.keys) - 1)] if len(self.keys) else -1, -1)

    def rows(self, states: np.ndarray) -> np.ndarray:
        """Row of each state, creating rows for new states (sparse)."""
        rows = self.lookup(states)
        if not self.sparse or (rows >= 0).all():
            return rows
        new = np.unique(states[rows < 0])
        while self.n_rows + len(new) > len(self.q):
            self.q = np.concatenate([self.q, np.full_like(self.q, self.q_init)])
            self.n = np.concatenate([self.n, np.zeros_like(self.n)])
        new_rows = np.arange(self.n_rows, self.n_rows + len(new), dtype=np.int64)
        self.n_rows += len(new)
        at = np.searchsorted(self.keys, new)
        self.keys = np.insert(self.keys, at, new)
        self.key_rows = np.insert(self.key_rows, at, new_rows)
        return self.lookup(states)

    def values(self, states: np.ndarray) -> np.ndarray:
        """(B, actions) Q values; q_init for states a sparse table has never stored."""
        rows = self.lookup(states)
        return np.where((rows >= 0)[:, None], self.q[np.maximum(rows, 0)], self.q_init)

    def count_new_visits(self, rows: np.ndarray) -> None:
        """Before an update of ``rows``: count those never visited (kept incrementally: a dense scan is slow)."""
        rows = np.unique(rows)
        self.states_visited += int((self.n[rows].sum(axis=1) == 0).sum())

    def state_dict(self) -> dict[str, Any]:
        return {"q": self.q[: self.n_rows].copy(), "n": self.n[: self.n_rows].copy(), "keys": self.keys.copy(),
                "key_rows": self.key_rows.copy(), "sparse": self.sparse, "n_states": self.n_states}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if bool(state["sparse"]) != self.sparse or int(state["n_states"]) != self.n_states:
            raise ConfigError(f"the checkpoint's table ({state['n_states']} states, sparse={state['sparse']}) does "
                              f"not match this configuration ({self.n_states} states, sparse={self.sparse})")
        q, n = np.asarray(state["q"], dtype=np.float64), np.asarray(state["n"], dtype=np.int64)
        if q.shape[1:] != (self.n_actions,):
            raise ConfigError(f"the checkpoint's table has {q.shape[1:]} actions, expected {self.n_actions}")
        self.n_rows = len(q)
        capacity = max(1024, 2 ** math.ceil(math.log2(max(self.n_rows, 1)))) if self.sparse else self.n_states
        self.q = np.full((capacity, self.n_actions), self.q_init)
        self.n = np.zeros((capacity, self.n_actions), dtype=np.int64)
        self.q[: self.n_rows], self.n[: self.n_rows] = q, n
        self.keys = np.asarray(state["keys"], dtype=np.int64)
        self.key_rows = np.asarray(state["key_rows"], dtype=np.int64)
        self.states_visited = int((n.sum(axis=1) > 0).sum())


class TabularQLearning(BatchStepping, Learner):
    """Watkins Q-learning (Eq. 3) with ε-greedy collection on the batched environment."""

    name: ClassVar[str] = "q-learning"
    description: ClassVar[str] = "tabular Q-learning on a discretised state"
    Config: ClassVar[type] = Config
    diagnostic_keys: ClassVar[tuple[str, ...]] = ("epsilon", "td_abs_mean", "alpha_mean", "states_visited",
                                                  "table_rows")
    #: the paper's budget (IV-D, 6e6 experiences): a table update costs microseconds per experience, so the
    #: simulator sets the pace and the full budget takes minutes on two cores.
    default_steps: ClassVar[int] = PAPER_BUDGET_EXPERIENCES

    def __init__(self, spec: Any, config: Config, seed: int, run: RunConfig | None = None):
        super().__init__(spec, config, seed, run)
        self.n_actions = int(spec.n_actions)
        if getattr(spec, "rudder_set", "paper") != "paper":  # its tie-break towards amidships assumes the middle index
            raise ConfigError(f"{self.name} uses the paper's {N_ACTIONS} rudder levels only (rudder_set = \"paper\"), "
                              f"got rudder set {spec.rudder_set!r}")
        edges = [tuple(getattr(config, f)) for f in EDGE_FIELDS]
        if len(edges) != int(spec.obs_dim):
            raise ConfigError(f"q-learning has bin edges for {len(edges)} inputs, the environment has {spec.obs_dim}")
        for name, e in zip(EDGE_FIELDS, edges, strict=True):
            if any(not math.isfinite(x) for x in e) or any(b <= a for a, b in zip(e, e[1:], strict=False)):
                raise ConfigError(f"setting {name!r}: bin edges must be finite and strictly increasing, got {e}")
        if config.table not in ("auto", "dense", "sparse"):
            raise ConfigError(f"setting 'table' must be auto, dense or sparse, got {config.table!r}")
        if config.lr_schedule not in ("visit", "constant"):
            raise ConfigError(f"setting 'lr_schedule' must be visit or constant, got {config.lr_schedule!r}")
        if not 0.0 < config.lr <= 1.0:
            raise ConfigError(f"setting 'lr' must be in (0, 1], got {config.lr}")
        if not 0.0 < config.lr_omega <= 1.0:
            raise ConfigError(f"setting 'lr_omega' must be in (0, 1], got {config.lr_omega}")
        for key in ("epsilon_start", "epsilon_end"):
            if not 0.0 <= getattr(config, key) <= 1.0:
                raise ConfigError(f"setting {key!r} must be in [0, 1], got {getattr(config, key)}")
        self.discretise = Discretiser(edges)
        cells = self.discretise.n_states * self.n_actions
        sparse = config.table == "sparse" or (config.table == "auto" and cells > config.dense_max_cells)
        self.table = QTable(self.discretise.n_states, self.n_actions, config.q_init, sparse)
        self.rng = np.random.default_rng(self.seed)
        self.init_batch()

    # ------------------------------------------------------------------ acting
    def epsilon(self) -> float:
        c = self.config
        return float(linear_schedule(c.epsilon_start, c.epsilon_end, c.epsilon_decay_steps, self.env_steps))

    def q_values(self, observations: np.ndarray) -> np.ndarray:
        return self.table.values(self.discretise(observations))

    def act(self, observations: np.ndarray, explore: bool = False) -> np.ndarray:
        actions = greedy(self.q_values(observations))
        if explore:
            random = self.rng.random(len(actions)) < self.epsilon()
            actions[random] = self.rng.integers(0, self.n_actions, int(random.sum()))
        return actions

    # ------------------------------------------------------------------ learning
    def _alpha(self, visits: np.ndarray) -> np.ndarray:
        """Learning rate of an update that is the (visits+1)-th of its cell."""
        if self.config.lr_schedule == "constant":
            return np.full(visits.shape, self.config.lr)
        return (1.0 + visits) ** -self.config.lr_omega

    def update(self, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray, next_obs: np.ndarray,
               terminated: np.ndarray) -> tuple[float, float]:
        """One synchronous batched Q-learning update (module docstring); returns (mean |TD|, mean α_eff)."""
        q_next = self.q_values(next_obs).max(axis=1)
        targets = rewards.astype(np.float64) + self.run.gamma * np.where(terminated, 0.0, q_next)
        rows = self.table.rows(self.discretise(obs))
        self.table.count_new_visits(rows)
        q, n = self.table.q.reshape(-1), self.table.n.reshape(-1)  # views of the (rows, actions) arrays
        cells = rows * self.n_actions + actions
        td = targets - q[cells]
        # group repeated (s, a): mean target, and the i-th occurrence of a cell uses the rate of visit n + i
        unique, inverse, counts = np.unique(cells, return_inverse=True, return_counts=True)
        mean_target = np.bincount(inverse, weights=targets) / counts
        order = np.argsort(inverse, kind="stable")
        rank = np.empty(len(cells), dtype=np.int64)
        rank[order] = np.arange(len(cells)) - (np.cumsum(counts) - counts)[inverse[order]]
        alpha = self._alpha(n[unique][inverse] + rank)
        with np.errstate(divide="ignore"):  # alpha = 1 (a first visit) makes log(1 - alpha) = -inf: keep 0
            alpha_eff = 1.0 - np.exp(np.bincount(inverse, weights=np.log1p(-alpha)))
        q[unique] += alpha_eff * (mean_target - q[unique])
        n[unique] += counts
        return float(np.abs(td).mean()), float(alpha_eff.mean())

    # ------------------------------------------------------------------ the driver's interface
    def run_iteration(self) -> IterationResult:
        got = self.collect(lambda s: self.update(s.obs, s.action, s.reward, s.reached_obs, s.terminated))
        n_steps = len(got.results)
        td_sum = alpha_sum = 0.0
        for td, alpha in got.results:
            td_sum += td
            alpha_sum += alpha
        diagnostics = {"epsilon": self.epsilon(), "td_abs_mean": td_sum / n_steps, "alpha_mean": alpha_sum / n_steps,
                       "states_visited": float(self.table.states_visited), "table_rows": float(self.table.n_rows)}
        return IterationResult(self.env_steps, got.returns, got.lengths, diagnostics)

    def state_dict(self) -> dict[str, Any]:
        return {"table": self.table.state_dict(), "env_steps": self.env_steps, "rng": self.rng.bit_generator.state,
                "environment": self.batch_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.table.load_state_dict(state["table"])
        self.env_steps = int(state["env_steps"])
        self.rng.bit_generator.state = state["rng"]
        self.restore_batch(state.get("environment"))
