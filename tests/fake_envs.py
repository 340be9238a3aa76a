"""Tiny fake batch environments with BatchChannelEnv's reset/step/info interface, for learner tests."""

from __future__ import annotations

import numpy as np


class ContextBandit:
    """7-input observations; the correct action is a function of the context input obs[:, 6].

    Context in {-0.6, 0, +0.6} -> correct action {0, 2, 4}; reward 1 for it, 0 otherwise; every step ends an
    episode (terminated), so Q(s, a) = E[r].
    """

    def __init__(self, n_vessels: int = 16, seed: int = 0, episode_length: int = 1, **_):
        self.episode_length = episode_length
        self.t = 0
        self.n = n_vessels
        self.num_envs = n_vessels
        self.rng = np.random.default_rng(seed)
        self.obs = self._draw()

    def _draw(self) -> np.ndarray:
        obs = self.rng.normal(0.0, 0.3, (self.n, 7)).astype(np.float32)
        obs[:, 6] = self.rng.choice([-0.6, 0.0, 0.6], self.n)
        return obs

    @staticmethod
    def correct(obs: np.ndarray) -> np.ndarray:
        return np.where(obs[:, 6] < -0.3, 0, np.where(obs[:, 6] > 0.3, 4, 2))

    def reset(self, seed: int | None = None, mask=None) -> np.ndarray:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.obs = self._draw()
        return self.obs.copy()

    def step(self, actions):
        reward = (np.asarray(actions) == self.correct(self.obs)).astype(np.float32)
        self.t += 1
        terminated = np.full(self.n, self.t % self.episode_length == 0, dtype=bool)
        truncated = np.zeros(self.n, dtype=bool)
        final_obs = self.obs.copy()
        self.obs = self._draw()
        info = {"_final": terminated, "final_obs": final_obs,
                "episode": {"return": reward.copy(), "length": np.ones(self.n, dtype=np.float32)}}
        return self.obs.copy(), reward, terminated, truncated, info


def context_bandit_factory(n_vessels: int = 16, seed: int = 0, **_) -> ContextBandit:
    """A module-level (picklable) factory for worker processes."""
    return ContextBandit(n_vessels, seed)
