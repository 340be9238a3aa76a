"""What the one-batch learners (tabular Q-learning, FQI) share: the greedy tie-break, one training batch started in
``setup`` (or restored from a checkpoint), and the ε-greedy step loop of ``run_iteration``."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from algorithms.base import MakeEnv, environment_state, episode_seed, start_environment
from algorithms.common.collect import Transition, step_batch


def greedy(q: np.ndarray) -> np.ndarray:
    """Argmax over the last axis; ties (an unvisited state, Q̂ ≡ 0 before the first fit) go to the action nearest
    midships (rudder 0)."""
    n_actions = q.shape[-1]
    preference = np.argsort(np.abs(np.arange(n_actions) - (n_actions - 1) / 2), kind="stable")
    return preference[np.argmax(q[..., preference], axis=-1)].astype(np.int64)


@dataclass
class Collected:
    """One iteration's collection: the ended episodes' returns and lengths, and what ``learn`` gave per step."""

    returns: list[float]
    lengths: list[float]
    results: list[Any]


class BatchStepping:
    """Mixin (before :class:`~algorithms.base.Learner`) for a learner sailing one batch of ``run.n_vessels``.

    Holds ``env``, ``obs`` and ``env_steps`` (experiences collected); the learner provides ``act``, ``seed`` and
    ``run``, calls :meth:`init_batch` in ``__init__`` and puts :meth:`batch_state` into its checkpoint.
    """

    seed: int
    run: Any
    act: Callable[..., np.ndarray]

    def init_batch(self) -> None:
        self.env_steps = 0
        self.env: Any = None
        self._saved_environment: dict[str, Any] | None = None  # a checkpoint's batch, restored by setup
        self.obs: np.ndarray | None = None

    def setup(self, make_env: MakeEnv) -> None:
        self.env, self.obs = start_environment(make_env, self.run.n_vessels, episode_seed(self.seed, self.env_steps),
                                               self._saved_environment)
        self._saved_environment = None

    def batch_state(self) -> dict[str, Any] | None:
        """The running batch for a checkpoint (``environment_state``); restored by :meth:`restore_batch`."""
        return environment_state(self.env, self.obs)

    def restore_batch(self, saved: dict[str, Any] | None) -> None:
        self._saved_environment = saved

    def collect(self, learn: Callable[[Transition], Any]) -> Collected:
        """ceil(run.steps_per_iteration / N) ε-greedy batched steps; ``learn`` sees each step before it advances."""
        n_vessels = len(self.obs)
        out = Collected([], [], [])
        for _ in range(math.ceil(self.run.steps_per_iteration / n_vessels)):
            # CRUCIAL: a truncated episode bootstraps from the state reached (final_obs), not the next start
            step = step_batch(self.env, self.obs, self.act(self.obs, explore=True))
            out.results.append(learn(step))
            out.returns.extend(step.episode_returns)
            out.lengths.extend(step.episode_lengths)
            self.obs = step.next_obs
            self.env_steps += n_vessels
        return out
