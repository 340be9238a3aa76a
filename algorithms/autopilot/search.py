"""The gains search: a box of gains, a cross-entropy search over it, and the transit objective."""

from __future__ import annotations

from typing import Any

import numpy as np

from algorithms.autopilot.config import GAIN_NAMES, AutopilotConfig, Gains
from algorithms.settings import ConfigError
from navsim.timing import CONTROL_INTERVAL_S


# ------------------------------------------------------------------ the gains search
class GainSpace:
    """The box of searched gains, mapped to and from the normalised cube [0, 1]^D."""

    def __init__(self, config: AutopilotConfig):
        self.config = config
        bounds = {"look_ahead_m": (config.look_ahead_bounds, True), "kp": (config.kp_bounds, True),
                  "kd_s": (config.kd_bounds, True), "anticipation_m": (config.anticipation_bounds, False)}
        if config.search_ki:
            bounds["ki_per_s"] = (config.ki_bounds, False)
        self.names = tuple(name for name in GAIN_NAMES if name in bounds)
        self.lo = np.array([bounds[n][0][0] for n in self.names], dtype=np.float64)
        self.hi = np.array([bounds[n][0][1] for n in self.names], dtype=np.float64)
        self.log = np.array([bounds[n][1] for n in self.names])
        for name, (b, is_log) in bounds.items():
            if len(b) != 2 or not b[0] < b[1] or (is_log and b[0] <= 0):
                raise ConfigError(f"bounds of {name}: need (low, high) with 0 < low < high for a log box, "
                                  f"low < high otherwise; got {b}")
        self.fixed = Gains.from_config(config)

    def to_gains(self, unit: np.ndarray) -> np.ndarray:
        """(P, D) points of the cube -> (P, 5) gains in GAIN_NAMES order."""
        u = np.clip(np.atleast_2d(unit), 0.0, 1.0)
        lin = self.lo + u * (self.hi - self.lo)
        safe_lo = np.where(self.log, self.lo, 1.0)
        logv = safe_lo * np.exp(u * np.log(np.where(self.log, self.hi, 1.0) / safe_lo))
        values = np.where(self.log, logv, lin)
        out = np.tile(self.fixed.as_array(), (len(u), 1))
        for j, name in enumerate(self.names):
            out[:, GAIN_NAMES.index(name)] = values[:, j]
        return out

    def to_unit(self, gains: Gains) -> np.ndarray:
        g = np.array([getattr(gains, name) for name in self.names], dtype=np.float64)
        g = np.clip(g, self.lo, self.hi)
        lin = (g - self.lo) / (self.hi - self.lo)
        safe_lo = np.where(self.log, self.lo, 1.0)
        safe_g = np.where(self.log, g, 1.0)
        logu = np.log(safe_g / safe_lo) / np.log(np.where(self.log, self.hi, 2.0) / safe_lo)
        return np.where(self.log, logu, lin)


class CrossEntropySearch:
    """Diagonal-Gaussian cross-entropy search in the unit cube, one numpy Generator (checkpointable)."""

    def __init__(self, config: AutopilotConfig, space: GainSpace, seed: int):
        self.config = config
        self.space = space
        self.rng = np.random.default_rng(seed)
        self.mean = space.to_unit(Gains.from_config(config))
        self.sigma = np.full(len(space.names), float(config.init_sigma))
        self.generation = 0

    def ask(self) -> np.ndarray:
        """(P, D) candidates; generation 0 starts with the initial gains themselves."""
        unit = np.clip(self.mean + self.sigma * self.rng.standard_normal((self.config.population, len(self.mean))),
                       0.0, 1.0)
        if self.generation == 0:
            unit[0] = self.mean
        return unit

    def tell(self, unit: np.ndarray, scores: np.ndarray) -> None:
        order = np.argsort(-np.asarray(scores), kind="stable")[: self.config.elite]
        elite = unit[order]
        a = self.config.smoothing
        self.mean = (1 - a) * self.mean + a * elite.mean(axis=0)
        self.sigma = np.maximum((1 - a) * self.sigma + a * elite.std(axis=0), self.config.min_sigma)
        self.generation += 1

    def state_dict(self) -> dict[str, Any]:
        return {"mean": self.mean.tolist(), "sigma": self.sigma.tolist(), "generation": self.generation,
                "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.mean = np.asarray(state["mean"], dtype=np.float64)
        self.sigma = np.asarray(state["sigma"], dtype=np.float64)
        self.generation = int(state["generation"])
        self.rng.bit_generator.state = state["rng"]


def transit_objective(config: AutopilotConfig, fraction: np.ndarray, min_margin_m: np.ndarray,
                      rudder_changes: np.ndarray, length_steps: np.ndarray) -> np.ndarray:
    """Per-episode score: fraction reached - margin shortfall penalty - rudder-changes-per-minute penalty."""
    shortfall = np.clip(1.0 - np.asarray(min_margin_m) / config.margin_target_m, 0.0, 1.0)
    per_min = np.asarray(rudder_changes) / np.maximum(np.asarray(length_steps) * CONTROL_INTERVAL_S / 60.0, 1e-9)
    return np.asarray(fraction) - config.margin_weight * shortfall - config.rudder_change_weight * per_min


