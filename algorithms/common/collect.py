"""One batched environment step as the learners' collection loops see it.

Every learner's collection loop (FQI, Q-learning, PPO, the Ape-X actors) steps the auto-resetting batch
environment and needs the same things from it: the observation to continue from, the observation to
bootstrap from, the end flags and the statistics of the episodes that ended. The rule that matters is the
bootstrap observation: with SAME_STEP auto-reset the environment returns the *next* episode's first
observation for a vessel whose episode ended, and puts the state actually reached in ``info["final_obs"]``;
a truncated episode (segment done, time limit; paper III-B) must bootstrap from that state, not from the
next start (Pardo et al. 2018, *Time Limits in Reinforcement Learning*, ICML).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Transition:
    """One step of N vessels (observations (N, 7) in the scaled units of paper Table 2).

    ``obs``, ``action``: what the step started from and applied; ``reward``: (N,) Eq. 6; ``next_obs``: the
    observation to continue from (the next episode's first one where an episode ended); ``reached_obs``: the
    observation of the state reached by the step (``info["final_obs"]`` where an episode ended, else
    ``next_obs``), the one to bootstrap from; ``terminated`` / ``truncated`` / ``ended``: (N,) bool
    (``ended`` is the environment's ``info["_final"]``); ``episode_returns`` / ``episode_lengths``: the
    return and the length (actions) of each episode that ended in this step, in vessel order.
    """

    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    next_obs: np.ndarray
    reached_obs: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    ended: np.ndarray
    episode_returns: list[float]
    episode_lengths: list[float]


def step_batch(env: Any, obs: np.ndarray, actions: np.ndarray) -> Transition:
    """Apply ``actions`` to ``env`` (a :class:`~navsim.env.batch.BatchChannelEnv` or the same interface) in
    state ``obs`` and return the :class:`Transition`."""
    next_obs, reward, terminated, truncated, info = env.step(actions)
    ended = np.asarray(info["_final"], dtype=bool)
    reached = np.where(ended[:, None], info["final_obs"], next_obs)
    if ended.any():
        episode = info["episode"]
        returns = np.asarray(episode["return"])[ended].astype(float).tolist()
        lengths = np.asarray(episode["length"])[ended].astype(float).tolist()
    else:
        returns, lengths = [], []
    return Transition(obs=obs, action=actions, reward=reward, next_obs=next_obs, reached_obs=reached,
                      terminated=np.asarray(terminated, dtype=bool), truncated=np.asarray(truncated, dtype=bool),
                      ended=ended, episode_returns=returns, episode_lengths=lengths)
