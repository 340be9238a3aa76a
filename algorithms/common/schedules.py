"""Exploration schedules: the paper's linear ε decay and Ape-X's fixed per-actor ε.

Both return plain floats / numpy arrays; the counter they are evaluated at (sampled env steps, trained
samples, ...) is the caller's choice and should be named where it is used (our convention).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "PAPER_EPSILON_START",
    "PAPER_EPSILON_END",
    "PAPER_EPSILON_DECAY_STEPS",
    "APEX_EPSILON_BASE",
    "APEX_EPSILON_ALPHA",
    "linear_schedule",
    "paper_epsilon",
    "per_actor_epsilons",
]

PAPER_EPSILON_START = 1.0  # paper IV-C / Fig. 12: ε starts at 100 %
PAPER_EPSILON_END = 0.1  # paper IV-C / Fig. 12: ... and ends at 10 %
PAPER_EPSILON_DECAY_STEPS = 2_000_000  # paper IV-C: linear decay over 2e6 steps
APEX_EPSILON_BASE = 0.4  # Horgan et al. 2018 §4 (ε in ε_i = ε^(1 + α i / (N-1))); RLlib PerWorkerEpsilonGreedy
APEX_EPSILON_ALPHA = 7.0  # Horgan et al. 2018 §4 (α there; call it `eps_alpha`, not the PER exponent)


def linear_schedule(start: float, end: float, duration: float, t: ArrayLike) -> float | np.ndarray:
    """Value moving linearly from ``start`` (t <= 0) to ``end`` (t >= ``duration``), constant afterwards.

    ``t`` may be a scalar (returns a float) or an array (returns float64 of its shape). ``duration <= 0``
    means the schedule is at ``end`` from t = 0 on.
    """
    t_arr = np.asarray(t, dtype=np.float64)
    if duration <= 0:
        frac = np.ones_like(t_arr)
    else:
        frac = np.clip(t_arr / float(duration), 0.0, 1.0)
    value = start + frac * (end - start)
    return float(value) if value.ndim == 0 else value


def paper_epsilon(t: ArrayLike) -> float | np.ndarray:
    """The paper's exploration rate at step ``t``: 1.0 → 0.1 linearly over 2e6 steps (IV-C, Fig. 12)."""
    return linear_schedule(PAPER_EPSILON_START, PAPER_EPSILON_END, PAPER_EPSILON_DECAY_STEPS, t)


def per_actor_epsilons(n_actors: int, base: float = APEX_EPSILON_BASE, alpha: float = APEX_EPSILON_ALPHA) -> np.ndarray:
    """Ape-X's constant ε of actor i: ``base^(1 + alpha·i/(N−1))``, i = 0..N−1 (float64, shape (N,)).

    ε_0 = base, ε_{N−1} = base^(1 + alpha) (0.4^8 ≈ 6.55e-4 with the defaults), log-spaced and strictly
    decreasing. A single actor gets ``base`` (RLlib guards N = 1 the same way).
    """
    n_actors = int(n_actors)
    if n_actors < 1:
        raise ValueError(f"n_actors must be >= 1, got {n_actors}")
    i = np.arange(n_actors, dtype=np.float64)
    return np.power(float(base), 1.0 + alpha * i / max(n_actors - 1, 1))
