"""Autopilot settings (one dataclass, each default with its source) and the five searched gains."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from algorithms.settings import ConfigError, check_sizes
from channels.limits import MAX_BATCH_VESSELS, MAX_REPEATS
from channels.model import WAYPOINT_SPACING_M
from navsim.env.spec import DIVIDING_FACTORS, RUDDER_LEVELS

LEVELS = np.asarray(RUDDER_LEVELS, dtype=np.float64)
_SCALE = np.asarray(DIVIDING_FACTORS, dtype=np.float64)
GAIN_NAMES = ("look_ahead_m", "kp", "kd_s", "ki_per_s", "anticipation_m")


@dataclass(frozen=True)
class AutopilotConfig:
    """Every gain, bound and setting of the autopilot and its search, with its source."""

    # --- initial gains (the start of the search); from a quick LOS study of this ship and channel
    #     (issue 11 brief; see docs/autopilot.md, "Initial gains")
    look_ahead_m: float = 400.0  # LOS look-ahead D (about 1.5 Loa; Fossen 2011 §10.3.2 suggests 2-5 L)
    kp: float = 1.5  # rad of rudder per rad of course error
    kd_s: float = 60.0  # rad of rudder per rad/s of rate of turn
    ki_per_s: float = 0.0  # rad of rudder per rad*s of integrated LOS angle (0: PD)
    anticipation_m: float = 500.0  # SHIPMA's anticipation distance (MARIN/Deltares SHIPMA); 500 m is our choice
    anticipation_mode: str = "line"  # "line": LOS on the next segment; "heading": add its heading change
    integral_limit_deg: float = 5.0  # anti-windup: |Ki * I| <= this (a trim, not a steering term)
    hysteresis: float = 0.05  # discrete mode: keep the previous level unless another is nearer by this
    #                          (fraction of the maximum angle; 0.05 = 1.75 deg of 35)
    reset_jump_m: float = 50.0  # dist_to_waypoint rising by more than this = new segment (a ship at
    #                             4-4.5 m/s moves 45 m in 10 s, so it cannot happen within a segment)
    # --- continuous mode (the environment's continuous action mode, Autopilot.continuous_policy)
    continuous_interval_s: float = 1.0  # a new rudder order every second (the evaluation's check interval)
    continuous_change_deg: float = 1.0  # an order changing the command by >= 1 deg counts as a rudder change
    # --- the gains search (cross-entropy method, Rubinstein & Kroese 2004)
    population: int = 8  # candidates per generation (x training scenarios = vessels in the batch)
    elite: int = 2  # best candidates that move the search distribution (CEM: top 20-25 %)
    init_sigma: float = 0.2  # initial std of the search distribution in the normalised [0, 1] box
    min_sigma: float = 0.02  # floor of that std (keeps exploring)
    smoothing: float = 0.7  # weight of the elite statistics in each update (CEM smoothing, 0.5-0.9)
    search_ki: bool = True  # include Ki in the search (otherwise it stays at ki_per_s)
    look_ahead_bounds: tuple[float, ...] = (150.0, 1500.0)  # m, log-uniform box (0.5-5.5 Loa)
    kp_bounds: tuple[float, ...] = (0.3, 8.0)  # log box
    kd_bounds: tuple[float, ...] = (5.0, 300.0)  # s, log box
    ki_bounds: tuple[float, ...] = (0.0, 0.01)  # 1/s, linear box (0.01: 50 m off for 100 s -> 7 deg)
    anticipation_bounds: tuple[float, ...] = (0.0, WAYPOINT_SPACING_M)  # m, linear box; 650 m = a path segment of the
    #                                                        Porto Sudeste reconstruction (paper IV-C: L_segment)
    # --- the search objective (per scenario, averaged)
    margin_target_m: float = 24.0  # 0.5 B of the Suezmax: typical pilot acceptance margin (our assumption, unverified)
    margin_weight: float = 0.5  # penalty for a hull-to-margin distance of 0 (linear up to the target)
    rudder_change_weight: float = 0.02  # per rudder change per minute (pilots: < 2-4 /min; our assumption, unverified)
    search_checks_per_action: int = 5  # geometry checks per 10 s action in search episodes (every 2 s)
    search_max_steps: int = 800  # time limit of a search episode (8,000 s, about 2x a transit)


@dataclass(frozen=True)
class Gains:
    """One set of gains of the control law."""

    look_ahead_m: float
    kp: float
    kd_s: float
    ki_per_s: float
    anticipation_m: float

    @classmethod
    def from_config(cls, config: AutopilotConfig) -> Gains:
        return cls(*(float(getattr(config, name)) for name in GAIN_NAMES))

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, name) for name in GAIN_NAMES], dtype=np.float64)


def _validate(config: AutopilotConfig) -> None:
    if config.anticipation_mode not in ("line", "heading"):
        raise ConfigError(f"anticipation_mode must be 'line' or 'heading', got {config.anticipation_mode!r}")
    check_sizes(config, {"population": MAX_BATCH_VESSELS, "search_max_steps": MAX_REPEATS,
                         "search_checks_per_action": MAX_REPEATS})
    if config.population < 2 or not 1 <= config.elite <= config.population:
        raise ConfigError(f"need population >= 2 and 1 <= elite <= population, got {config.population}, "
                          f"{config.elite}")
    positive = ("look_ahead_m", "continuous_interval_s", "margin_target_m", "search_checks_per_action",
                "search_max_steps", "reset_jump_m")
    for name in positive:
        if not getattr(config, name) > 0:
            raise ConfigError(f"setting {name!r} must be > 0, got {getattr(config, name)}")
    nonneg = ("kp", "kd_s", "ki_per_s", "anticipation_m", "hysteresis", "integral_limit_deg", "init_sigma",
              "min_sigma", "margin_weight", "rudder_change_weight", "continuous_change_deg")
    for name in nonneg:
        if not getattr(config, name) >= 0:
            raise ConfigError(f"setting {name!r} must be >= 0, got {getattr(config, name)}")
    if not 0 < config.smoothing <= 1:
        raise ConfigError(f"setting 'smoothing' must be in (0, 1], got {config.smoothing}")
