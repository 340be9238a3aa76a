"""The autopilot as a learner: the gains search mapped onto the driver's iterations, and acting."""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

import numpy as np

from algorithms.autopilot.config import GAIN_NAMES, AutopilotConfig, Gains, _validate
from algorithms.autopilot.law import TrackKeepingController, paper_columns
from algorithms.autopilot.search import CrossEntropySearch, GainSpace, transit_objective
from algorithms.base import ContinuousPolicy, IterationResult, Learner, MakeEnv
from algorithms.run_config import RunConfig
from algorithms.settings import ConfigError
from navsim.env.spec import AMIDSHIPS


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
        controller = self._controller_for(len(paper_columns(observations)))
        if episode_starts is not None:
            controller.reset(episode_starts)
        return controller.discrete_action(observations)

    def rudder_command(self, observations: np.ndarray, interval_s: float,
                       episode_starts: np.ndarray | None = None) -> np.ndarray:
        """Continuous mode: commanded rudder angles (rad, within +- the maximum angle) with the best gains."""
        controller = self._controller_for(len(paper_columns(observations)))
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
            n = len(paper_columns(observations))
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
    @property
    def cases(self) -> int:
        """Transits each candidate's score averages: one per training scenario, or on generated channels one per
        pool channel (each in its own condition drawn from the run's ranges)."""
        pool = self.run.pool_settings()
        return pool.pool_size if pool is not None else len(self.run.scenarios)

    def setup(self, make_env: MakeEnv) -> None:
        scenarios = list(self.run.scenarios)
        n = self.config.population * self.cases
        if self.run.pool_settings() is not None:
            layout = {"cases": self.cases}  # vessel i sails pool case i % cases
        else:
            layout = {"vessel_scenarios": [scenarios[i % len(scenarios)] for i in range(n)]}
        self._env = make_env(n_vessels=n, mode="full", checks_per_action=self.config.search_checks_per_action,
                             autoreset=False, max_episode_steps=self.config.search_max_steps, **layout)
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
        gains = np.repeat(self.space.to_gains(self._population), self.cases, axis=0)
        self._search_controller = self._new_controller(gains, self._env.num_envs)
        self._obs = self._env.reset()
        nan = np.full(self._env.num_envs, np.nan)
        self._results = {key: nan.copy() for key in ("fraction", "min_margin_m", "rudder_changes", "length")}

    def _finish_generation(self) -> None:
        r = self._results
        per_vessel = transit_objective(self.config, r["fraction"], r["min_margin_m"], r["rudder_changes"],
                                       r["length"])
        scores = per_vessel.reshape(self.config.population, self.cases).mean(axis=1)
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


