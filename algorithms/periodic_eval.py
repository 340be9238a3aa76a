"""The periodic evaluation of a run's greedy policy (paper IV-D): full channel, dt = 0.1 s, the fractions reached.

Used inline by :mod:`algorithms.trainer` and in the evaluation process of :mod:`algorithms.background_eval`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from algorithms.base import Learner
from algorithms.run_config import RunConfig

#: metrics.csv column of the selection evaluation: the greedy policy's mean full-channel fraction over the run's
#: *training* scenarios (a run on generated channels: its validation channels). best.pt is chosen on it, never on
#: the test scenario of the eval column (E10 is unseen in training, paper IV-D).
SELECT_COLUMN = "select_fraction"

_EVAL_ENVS: dict[tuple, Any] = {}  # one full-channel evaluation batch per (channel, scenario, dt), reused


def evaluate_fraction(learner: Learner, run: RunConfig) -> float:
    """Greedy policy, full channel, the run's eval scenario (E10), dt = 0.1 s: the fraction reached (Fig. 15).

    A run on generated channels: the mean fraction over its validation channels (never training channels).
    """
    return evaluate_fractions(learner, run)[f"eval_fraction_{run.eval_scenario}"]


def evaluate_fractions(learner: Learner, run: RunConfig) -> dict[str, float]:
    """The periodic evaluation: the eval column (E10, a test scenario; :func:`evaluate_fraction`) and
    :data:`SELECT_COLUMN`, the mean fraction over the run's training scenarios, sailed in the same batch at
    dt = 0.1 s. A run on generated channels has one number for both: its validation channels' mean fraction."""
    from navsim.env.pool import mean_fraction_reached, validation_env
    from navsim.evaluation import evaluate_policy, evaluation_env, sail_full_channel

    pool = run.pool_settings()
    physics = run.physics_terms()
    column = f"eval_fraction_{run.eval_scenario}"
    scenarios = [run.eval_scenario, *run.scenarios]
    key = (run.channel, run.vessel, tuple(scenarios), run.eval_dt, run.seed, run.observation, run.rudder_set, pool,
           physics, run.grounding)
    if pool is not None:
        if key not in _EVAL_ENVS:
            _EVAL_ENVS[key] = validation_env(pool, run.eval_scenario, dt=run.eval_dt, observation=run.observation,
                                             seed=run.seed, rudder_set=run.rudder_set, physics=physics,
                                             grounding=run.grounding)
        final, _ = sail_full_channel(_EVAL_ENVS[key], lambda obs: learner.act(obs, explore=False), record=False,
                                     seed=run.seed)
        fraction = mean_fraction_reached(final)
        return {column: fraction, SELECT_COLUMN: fraction}
    if key not in _EVAL_ENVS:
        _EVAL_ENVS[key] = evaluation_env(run.channel, scenarios, dt=run.eval_dt, vessel=run.vessel, record=False,
                                         seed=run.seed,
                                         observation=run.observation, rudder_set=run.rudder_set, physics=physics,
                                         grounding=run.grounding)
    result = evaluate_policy(lambda obs: learner.act(obs, explore=False), run.channel, scenarios,
                             dt=run.eval_dt, record=False, seed=run.seed, env=_EVAL_ENVS[key])
    fractions = [float(summary.fraction_reached) for summary in result.summaries]
    return {column: fractions[0], SELECT_COLUMN: float(np.mean(fractions[1:]))}
