"""A track-keeping autopilot, the classical baseline of fast-time ship simulation (issue 11, paper Section I).

Fast-time simulators steer with a "numerical pilot": SHIPMA's track-keeping autopilot responds to track and
course deviations and anticipates curves by a user "anticipation distance" (MARIN/Deltares SHIPMA
capabilities). This module is that controller, built on the learners' interface and constraints: it reads
only the 7-value observation (spec.py, Table 1/2), so it runs on any channel file with no per-channel code,
and in its discrete mode it commands the paper's rudder levels {0, +-20 %, +-50 %} held for 10 s, as the learners do.

The control law, per vessel and per control step (angles in rad, + = clockwise / starboard):

1. **Line-of-sight guidance** on the current path segment (Fossen 2011, *Handbook of Marine Craft
   Hydrodynamics and Motion Control*, §10.3.2): with cross-track error ``e`` (m, + = right of the path) and
   look-ahead distance ``D``, the desired course over ground is the segment heading plus ``atan2(-e, D)``,
   so the course error is ``cog_error + atan2(-e, D)`` (``cog_error`` = segment heading - COG, from the
   observation). Steering on the course *over ground* makes the law correct for drift by wind and current.
2. **Curve anticipation** (SHIPMA's anticipation distance): once the distance to the end way-point is
   below ``A``, the autopilot steers for the next segment. ``anticipation_mode = "line"`` runs the
   line-of-sight law on the next segment's line, whose cross-track error follows from the observation
   alone (distance to the way-point, cross-track error and the next segment's relative heading, see
   :func:`next_line_cross_track`); ``"heading"`` only adds the heading change to the course error.
3. **PD(+I) law**: ``delta = Kp * course_error - Kd * rate_of_turn + Ki * I`` with
   ``I = integral of atan2(-e, D) dt`` (a drift trim on the cross-track error, clamped for anti-windup).
   The derivative of the course error is taken as ``-rate_of_turn`` (observed; no differencing).
4. **Output**: ``continuous``: ``delta`` clipped to the vessel's maximum angle (35 deg for the paper's
   Suezmax); the steering gear of the physics model (2.32 deg/s, the SOLAS II-1/29 minimum; 1 s lag as in
   Fossen's MSS toolbox) rate-limits it.
   ``discrete``: the level of :data:`~navsim.env.spec.RUDDER_LEVELS` nearest to ``delta / maximum angle``,
   with a hysteresis: the previous level is kept unless another one is nearer by more than ``hysteresis``
   (fraction of the maximum angle).

State across steps (the integral and the previous level) lives in :class:`TrackKeepingController`, one
row per batch position. It is reset (a) for the rows of an explicit ``episode_starts`` mask (the gains
search passes it; :meth:`Autopilot.act` accepts it), (b) for every row when the batch size changes, and
(c) inferred from the observation alone, for callers that pass only observations (``evaluate_policy``): a
jump of ``dist_to_waypoint`` by more than ``reset_jump_m`` between two calls means a new path segment
(way-point passed, or a new episode): the integral restarts, so it is a per-leg trim; if the rate of turn
is also exactly 0 (every teleporting start sets r = 0; a ship under way practically never has r == 0.0)
the previous level is reset to amidships too, as the environment does at a start.

Tuning (``navsim train --algo autopilot``): the "trial and error" of the paper's Section I, done by a
cross-entropy search (a diagonal-Gaussian evolution strategy: Rubinstein & Kroese 2004, *The Cross-Entropy
Method*) over the gains (look-ahead, Kp, Kd, anticipation, optionally Ki) in a normalised box. Each
generation sails every candidate through the full training channel once per training scenario (paper IV-D:
E04, E08, F04, F08), in one batched environment (discrete mode, ``run.dt``); every vessel-step of those
episodes is one experience of the run budget, the same accounting as the learners. The objective of a
candidate is the mean over scenarios of ``fraction reached - w_m * shortfall of the margin target -
w_r * rudder changes per minute``. Episodes are deterministic (full channel, fixed start), so a fixed seed
gives the same search.

Continuous mode runs through the environment's continuous action mode (the commanded angle as a fraction
of the vessel's maximum, one order every ``continuous_interval_s``), with the environment's start, geometry,
collision and end rules: :meth:`Autopilot.continuous_policy` for
``evaluate_policy(..., action_mode="continuous")`` and ``navsim evaluate RUN --continuous``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from algorithms.base import ConfigError, ContinuousPolicy, IterationResult, Learner, MakeEnv, RunConfig
from channels.geometry import wrap_angle
from channels.model import WAYPOINT_SPACING_M
from navsim.env.batch import LearnerEnvInfo
from navsim.env.spec import AMIDSHIPS, DIVIDING_FACTORS, OBS_DIM, RUDDER_LEVELS, T_TRANSITION_S

LEVELS = np.asarray(RUDDER_LEVELS, dtype=np.float64)
_SCALE = np.asarray(DIVIDING_FACTORS, dtype=np.float64)
GAIN_NAMES = ("look_ahead_m", "kp", "kd_s", "ki_per_s", "anticipation_m")


@dataclass(frozen=True)
class AutopilotConfig:
    """Every gain, bound and setting of the autopilot and its search, with its source."""

    # --- initial gains (the start of the search); from a quick LOS study of this ship and channel that
    #     completed calm and the flood scenarios (issue 11 brief; measured: an independent LOS + PD run on this
    #     physics model completed them)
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


# ------------------------------------------------------------------ the control law (vectorised)
def unscale(observations: np.ndarray) -> np.ndarray:
    """The (N, 7) observation in SI units (m, rad, rad/s, m/s), undoing the Table 2 factors."""
    obs = np.asarray(observations, dtype=np.float64).reshape(-1, OBS_DIM)
    return obs * _SCALE


def next_line_cross_track(cross_m: np.ndarray, dist_to_waypoint_m: np.ndarray,
                          next_diff_rad: np.ndarray) -> np.ndarray:
    """Signed cross-track error (m, + = right) relative to the *next* segment's line, from the observation.

    In the current segment's frame (along-track a, cross-track l to the right) the end way-point is the
    origin and the ship sits at ``(s, e)`` with ``s = -sqrt(d^2 - e^2)`` (before the way-point). The next
    segment leaves the way-point in direction ``(cos t, sin t)`` (t = its heading change, + = starboard),
    so the ship's cross-track error relative to that line is ``-s sin t + e cos t``.
    """
    s = -np.sqrt(np.maximum(dist_to_waypoint_m ** 2 - cross_m ** 2, 0.0))
    return -s * np.sin(next_diff_rad) + cross_m * np.cos(next_diff_rad)


def guidance(obs_si: np.ndarray, look_ahead_m: np.ndarray, anticipation_m: np.ndarray,
             mode: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """LOS course error (rad), the LOS angle on the current segment, and the anticipation mask."""
    cross, cog_error, dwp, next_diff = obs_si[:, 0], obs_si[:, 1], obs_si[:, 5], obs_si[:, 6]
    los = np.arctan2(-cross, look_ahead_m)
    error = cog_error + los
    anticipating = (dwp < anticipation_m) & (next_diff != 0.0)
    if mode == "line":
        next_cross = next_line_cross_track(cross, dwp, next_diff)
        next_error = wrap_angle(cog_error + next_diff) + np.arctan2(-next_cross, look_ahead_m)
    else:
        next_error = error + next_diff
    return np.where(anticipating, next_error, error), los, anticipating


def nearest_level(command_fraction: np.ndarray, previous: np.ndarray, hysteresis: float) -> np.ndarray:
    """Index of the rudder level nearest to ``command_fraction``; keep ``previous`` unless the nearest
    level is closer by more than ``hysteresis`` (all as fractions of the maximum angle)."""
    distance = np.abs(np.asarray(command_fraction, dtype=np.float64)[:, None] - LEVELS[None, :])
    nearest = np.argmin(distance, axis=1)
    rows = np.arange(len(nearest))
    keep = distance[rows, previous] <= distance[rows, nearest] + hysteresis
    return np.where(keep, previous, nearest).astype(np.int64)


class TrackKeepingController:
    """The control law for a batch of N vessels, each with its own gains and its own state.

    ``gains``: a :class:`Gains` (shared) or an (N, 5) array in :data:`GAIN_NAMES` order.
    """

    def __init__(self, config: AutopilotConfig, gains: Gains | np.ndarray, n: int,
                 max_rudder_rad: float | None = None):
        self.config = config
        self.n = int(n)
        # the rudder levels are fractions of the vessel's maximum angle (the default vessel's when not given)
        self.max_rudder_rad = LearnerEnvInfo().max_rudder_angle_rad if max_rudder_rad is None else max_rudder_rad
        g = gains.as_array() if isinstance(gains, Gains) else np.asarray(gains, dtype=np.float64)
        self.gains = np.broadcast_to(g, (self.n, len(GAIN_NAMES))).copy()
        self.integral = np.zeros(self.n)  # rad*s of LOS angle on the current leg
        self.previous = np.full(self.n, AMIDSHIPS, dtype=np.int64)  # last discrete level
        self.last_dwp = np.full(self.n, np.nan)

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Start new episodes for the rows in ``mask`` (all rows without one)."""
        m = np.ones(self.n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        self.integral[m] = 0.0
        self.previous[m] = AMIDSHIPS
        self.last_dwp[m] = np.nan

    def _infer_resets(self, obs_si: np.ndarray) -> None:
        new_leg = obs_si[:, 5] - self.last_dwp > self.config.reset_jump_m  # NaN (fresh row) compares False
        self.integral[new_leg] = 0.0
        self.previous[new_leg & (obs_si[:, 2] == 0.0)] = AMIDSHIPS
        self.last_dwp = obs_si[:, 5].copy()

    def rudder_command(self, observations: np.ndarray, interval_s: float) -> np.ndarray:
        """Commanded rudder angle (rad, clipped to +- the maximum angle) for each vessel; advances the integral by
        ``interval_s`` (the time until the next call)."""
        obs_si = unscale(observations)
        if len(obs_si) != self.n:
            raise ConfigError(f"controller built for {self.n} vessels got {len(obs_si)} observations")
        self._infer_resets(obs_si)
        look_ahead, kp, kd, ki, anticipation = self.gains.T
        error, los, anticipating = guidance(obs_si, look_ahead, anticipation, self.config.anticipation_mode)
        limit = math.radians(self.config.integral_limit_deg)
        trim = np.clip(ki * self.integral, -limit, limit)
        delta = kp * error - kd * obs_si[:, 2] + trim
        # anti-windup: integrate only on the current leg's line and while the trim is not saturated
        grow = ~anticipating & (np.abs(ki * (self.integral + los * interval_s)) <= limit)
        self.integral = np.where(grow, self.integral + los * interval_s, self.integral)
        return np.clip(delta, -self.max_rudder_rad, self.max_rudder_rad)

    def discrete_action(self, observations: np.ndarray) -> np.ndarray:
        """Action indices into RUDDER_LEVELS (each held for the 10 s control interval)."""
        delta = self.rudder_command(observations, T_TRANSITION_S)
        self.previous = nearest_level(delta / self.max_rudder_rad, self.previous, self.config.hysteresis)
        return self.previous.copy()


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
    per_min = np.asarray(rudder_changes) / np.maximum(np.asarray(length_steps) * T_TRANSITION_S / 60.0, 1e-9)
    return np.asarray(fraction) - config.margin_weight * shortfall - config.rudder_change_weight * per_min


# ------------------------------------------------------------------ the learner
class Autopilot(Learner):
    """Line-of-sight PD(+I) track-keeping autopilot with curve anticipation; gains found by a search."""

    name = "autopilot"
    description = "line-of-sight PD track-keeping autopilot, gains searched"
    Config = AutopilotConfig
    default_steps = 1_000_000  # search budget in experiences; one generation costs about 13,000
    diagnostic_keys = ("generation", "candidates_evaluated", "best_score", "generation_best_score",
                       "generation_mean_score", "search_sigma", *(f"best_{n}" for n in GAIN_NAMES),
                       *(f"search_{n}" for n in GAIN_NAMES))

    def __init__(self, spec: Any, config: AutopilotConfig, seed: int, run: RunConfig | None = None):
        super().__init__(spec, config, seed, run)
        _validate(config)
        self.space = GainSpace(config)
        self.search = CrossEntropySearch(config, self.space, seed)
        self.gains = Gains.from_config(config)  # the best gains so far (the initial ones before any search)
        self.best_score = -math.inf
        self.env_steps = 0
        self.candidates_evaluated = 0
        self.last_generation = {"generation_best_score": math.nan, "generation_mean_score": math.nan}
        self._act_controller: TrackKeepingController | None = None
        self._env = None
        self._population: np.ndarray | None = None  # unit-cube candidates of the generation in progress
        self._search_controller: TrackKeepingController | None = None
        self._obs: np.ndarray | None = None
        self._results: dict[str, np.ndarray] = {}
        self._saved_generation: dict[str, Any] | None = None  # a checkpoint's generation in progress, for setup

    # ---- acting
    def act(self, observations: np.ndarray, explore: bool = False,
            episode_starts: np.ndarray | None = None) -> np.ndarray:
        """Discrete actions with the best gains; ``explore`` is ignored (the autopilot is deterministic; its
        exploration is the gains search). ``episode_starts`` (N,) bool resets those rows' state."""
        controller = self._controller_for(len(np.asarray(observations).reshape(-1, OBS_DIM)))
        if episode_starts is not None:
            controller.reset(episode_starts)
        return controller.discrete_action(observations)

    def rudder_command(self, observations: np.ndarray, interval_s: float,
                       episode_starts: np.ndarray | None = None) -> np.ndarray:
        """Continuous mode: commanded rudder angles (rad, within +- the maximum angle) with the best gains."""
        controller = self._controller_for(len(np.asarray(observations).reshape(-1, OBS_DIM)))
        if episode_starts is not None:
            controller.reset(episode_starts)
        return controller.rudder_command(observations, interval_s)

    def continuous_policy(self) -> ContinuousPolicy:
        """Continuous mode with the best gains: a fresh controller (its state starts with the first call)
        commanding ``rudder_command / maximum angle`` (a fraction of the maximum angle, + = starboard) every
        ``continuous_interval_s``; an order moving the command by ``continuous_change_deg`` is a change."""
        interval = float(self.config.continuous_interval_s)
        controllers: list[TrackKeepingController] = []

        def act(observations: np.ndarray) -> np.ndarray:
            n = len(np.asarray(observations).reshape(-1, OBS_DIM))
            if not controllers or controllers[0].n != n:
                controllers[:] = [self._new_controller(self.gains, n)]
            return np.clip(controllers[0].rudder_command(observations, interval) / controllers[0].max_rudder_rad,
                           -1.0, 1.0)

        return ContinuousPolicy(act, interval, float(self.config.continuous_change_deg))

    def reset_state(self) -> None:
        """Forget the per-vessel state of :meth:`act` (the next call starts fresh episodes)."""
        self._act_controller = None

    def _new_controller(self, gains: Gains | np.ndarray, n: int) -> TrackKeepingController:
        return TrackKeepingController(self.config, gains, n, getattr(self.spec, "max_rudder_angle_rad", None))

    def _controller_for(self, n: int) -> TrackKeepingController:
        if self._act_controller is None or self._act_controller.n != n:
            self._act_controller = self._new_controller(self.gains, n)
        return self._act_controller

    # ---- the search
    def setup(self, make_env: MakeEnv) -> None:
        scenarios = list(self.run.scenarios)
        n = self.config.population * len(scenarios)
        self._env = make_env(n_vessels=n, mode="full", checks_per_action=self.config.search_checks_per_action,
                             autoreset=False, max_episode_steps=self.config.search_max_steps,
                             vessel_scenarios=[scenarios[i % len(scenarios)] for i in range(n)])
        saved, self._saved_generation = self._saved_generation, None
        if saved is not None:  # resume the generation the checkpoint cut, exactly where it was
            self._start_generation()
            self._env.set_state(saved["env"])
            self._obs = np.array(saved["obs"])
            self._results = {key: np.array(value) for key, value in saved["results"].items()}
            for key, value in saved["controller"].items():
                getattr(self._search_controller, key)[...] = np.asarray(value)

    def _start_generation(self) -> None:
        if self._population is None:
            self._population = self.search.ask()
        gains = np.repeat(self.space.to_gains(self._population), len(self.run.scenarios), axis=0)
        self._search_controller = self._new_controller(gains, self._env.num_envs)
        self._obs = self._env.reset()
        nan = np.full(self._env.num_envs, np.nan)
        self._results = {key: nan.copy() for key in ("fraction", "min_margin_m", "rudder_changes", "length")}

    def _finish_generation(self) -> None:
        r = self._results
        per_vessel = transit_objective(self.config, r["fraction"], r["min_margin_m"], r["rudder_changes"],
                                       r["length"])
        scores = per_vessel.reshape(self.config.population, len(self.run.scenarios)).mean(axis=1)
        k = int(np.argmax(scores))
        if scores[k] > self.best_score:
            self.best_score = float(scores[k])
            self.gains = Gains(*self.space.to_gains(self._population[k])[0])
            self._act_controller = None
        self.search.tell(self._population, scores)
        self.candidates_evaluated += len(scores)
        self.last_generation = {"generation_best_score": float(scores.max()),
                                "generation_mean_score": float(scores.mean())}
        self._population = None
        self._search_controller = None

    def run_iteration(self) -> IterationResult:
        if self._env is None:
            raise ConfigError("call setup(make_env) before run_iteration()")
        consumed = 0
        returns: list[float] = []
        lengths: list[float] = []
        while consumed < self.run.steps_per_iteration:
            if self._search_controller is None:
                self._start_generation()
            active = self._env.active.copy()
            actions = self._search_controller.discrete_action(self._obs)
            self._obs, _, _, _, info = self._env.step(np.where(active, actions, AMIDSHIPS))
            consumed += int(active.sum())
            ended = info["_final"] & active
            episode = info["episode"]
            for key, source in (("fraction", "fraction"), ("min_margin_m", "min_margin_m"),
                                ("rudder_changes", "rudder_changes"), ("length", "length")):
                self._results[key][ended] = episode[source][ended]
            returns.extend(episode["return"][ended].tolist())
            lengths.extend(episode["length"][ended].tolist())
            if not self._env.active.any():
                self._finish_generation()
        self.env_steps += consumed
        return IterationResult(env_steps=self.env_steps, episode_returns=returns, episode_lengths=lengths,
                               diagnostics=self._diagnostics())

    def _diagnostics(self) -> dict[str, float]:
        centre = self.space.to_gains(self.search.mean)[0]
        out = {"generation": float(self.search.generation), "candidates_evaluated": float(self.candidates_evaluated),
               "best_score": self.best_score if math.isfinite(self.best_score) else math.nan,
               "search_sigma": float(self.search.sigma.mean()), **self.last_generation}
        for j, name in enumerate(GAIN_NAMES):
            out[f"best_{name}"] = float(getattr(self.gains, name))
            out[f"search_{name}"] = float(centre[j])
        return out

    # ---- checkpoints
    def state_dict(self) -> dict[str, Any]:
        return {"gains": asdict(self.gains), "best_score": self.best_score, "search": self.search.state_dict(),
                "env_steps": self.env_steps, "candidates_evaluated": self.candidates_evaluated,
                "last_generation": dict(self.last_generation),
                "population": None if self._population is None else self._population.tolist(),
                # a generation cut by the checkpoint continues where it was (its batch, controllers, results)
                "generation": self._generation_state()}

    def _generation_state(self) -> dict[str, Any] | None:
        c = self._search_controller
        if c is None or self._env is None:
            return None
        return {"env": self._env.get_state(), "obs": np.array(self._obs), "results": dict(self._results),
                "controller": {"integral": c.integral.copy(), "previous": c.previous.copy(),
                               "last_dwp": c.last_dwp.copy()}}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.gains = Gains(**{k: float(v) for k, v in state["gains"].items()})
        self.best_score = float(state["best_score"])
        self.search.load_state_dict(state["search"])
        self.env_steps = int(state["env_steps"])
        self.candidates_evaluated = int(state["candidates_evaluated"])
        self.last_generation = dict(state["last_generation"])
        pop = state.get("population")
        self._population = None if pop is None else np.asarray(pop, dtype=np.float64)
        self._search_controller = None
        self._act_controller = None
        self._saved_generation = state.get("generation") if pop is not None else None


def _validate(config: AutopilotConfig) -> None:
    if config.anticipation_mode not in ("line", "heading"):
        raise ConfigError(f"anticipation_mode must be 'line' or 'heading', got {config.anticipation_mode!r}")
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
