"""The learner interface every algorithm implements, and the run-level settings shared by all.

A learner is built from (environment spec, its config dataclass, seed), acts on observation batches, and
trains in *iterations*: each :meth:`Learner.run_iteration` consumes at least ``steps_per_iteration``
environment steps (1,000 collected experiences, paper IV-C) and reports what happened. The driver
(:mod:`algorithms.runner`) owns the run directory, metrics, evaluation, checkpoints and resume, so a
learner only knows the environment interface (``make_env``) and never the physics.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from algorithms.shared_settings import PAPER_BUDGET_EXPERIENCES
from channels.errors import NavsimError
from navsim.env.spec import DEFAULT_OBSERVATION, DEFAULT_RUDDER_SET
from navsim.timing import EVAL_DT_S, TRAIN_DT_S

#: Discount factor. The paper does not state it; 0.99 is RLlib's DQN/PPO default, which the paper's
#: RLlib-based training most likely used (our reasoning: an effective horizon 1 / (1 - gamma) of ~100 actions,
#: 17 min at 10 s per action).
DEFAULT_GAMMA = 0.99


class ConfigError(NavsimError):
    """A bad configuration key or value (``--set``, ``--config``)."""


class NoPolicyExportError(NavsimError):
    """The learner's greedy policy cannot be exported on its own (a shipped pilot's weights)."""


class NoContinuousPolicyError(NavsimError):
    """The learner has no continuous-rudder policy (only its discrete actions of paper III-C)."""


@dataclass(frozen=True)
class ContinuousPolicy:
    """A continuous-rudder policy for the environment's ``action_mode="continuous"``.

    ``act`` maps an (N, 7) observation batch to (N,) commanded rudder angles as fractions in [-1, 1] of the
    vessel's maximum angle (+ = starboard), called every ``interval_s`` seconds of simulated time;
    ``rudder_change_deg`` is the smallest change of the command counted as a rudder change.
    """

    act: Callable[[np.ndarray], np.ndarray]
    interval_s: float
    rudder_change_deg: float


@dataclass
class RunConfig:
    """Run-level settings shared by every learner; the defaults reproduce the paper's IV-D training."""

    channel: str = "porto-sudeste"  # paper IV-A
    #: the ship (paper IV-A: the Suezmax tanker): a built-in vessel name or a vessel TOML file. A run trained on a
    #: file keeps a copy, RUN/vessel.toml, and its config.toml says ``vessel = "vessel.toml"`` (relative to the run)
    vessel: str = "suezmax"
    scenarios: tuple[str, ...] = ("E04", "E08", "F04", "F08")  # paper IV-D multi-scenario training
    steps: int = PAPER_BUDGET_EXPERIENCES  # paper IV-D: 6e6 collected experiences
    seed: int = 0
    n_vessels: int = 64  # vessels stepped together in the batch environment
    dt: float = TRAIN_DT_S  # Delta T_train, paper IV-C
    steps_per_iteration: int = 1000  # N_step-per-iter, paper IV-C
    eval_every_iterations: int = 10  # paper IV-D: evaluation every 10 training iterations
    eval_scenario: str = "E10"  # paper IV-D: unseen, among the most critical
    eval_dt: float = EVAL_DT_S  # Delta T_eval, paper IV-C
    checkpoint_every_iterations: int = 50
    #: the periodic evaluation in a process of its own while training goes on: "auto" (runs of 2e5 experiences or
    #: more), "on", "off" (algorithms.background_eval; the same numbers as inline, only sooner)
    eval_process: str = "auto"
    gamma: float = DEFAULT_GAMMA
    #: the observation set: "paper" (Tables 1/2 + context variable) or "extended" (navsim.env.spec)
    observation: str = DEFAULT_OBSERVATION
    #: the discrete rudder levels: "paper" (the five of III-C) or "hard-over" (those and +-100 %; navsim.env.spec)
    rudder_set: str = DEFAULT_RUDDER_SET
    #: weight of the safe-distance term of the training reward (not in the paper; 0 = Eqs. 6-10; navsim.env.spec)
    margin_penalty: float = 0.0
    # channel = "generated" (navsim.env.pool): the training pool, the condition ranges, the validation channels
    pool_size: int = 64  # generated channels in the pool; vessel i sails channel i % pool_size
    pool_seed: int = 1  # generator seed of the pool (never the benchmark's 900001)
    pool_navigable_only: bool = True  # only channels the feasibility rule of channels.generate passes
    current_kn: tuple[float, float] = (0.0, 1.5)  # current at the reference station, kn, either tide
    wind_kn: tuple[float, float] = (0.0, 30.0)  # wind, kn, from any direction
    start_lateral_m: float = 20.0  # largest lateral start offset from the path, m
    validation_seed: int = 2  # generator seed of the channels of the periodic evaluation
    validation_count: int = 8
    # restricted-water physics (navsim.physics.confined.PhysicsTerms; not in the paper: all false = its model)
    depth_field: bool = True  # the channel's bathymetry at every RK4 stage (false: one nominal depth)
    very_shallow_factors: bool = True  # shallow-water factors continued below h/T 1.2 (false: clamped at 1.2)
    bank_effect: bool = True  # Lataire et al. (2009) bank sway force and yaw moment
    squat: bool = True  # ICORELS / Tuck sinkage in the under-keel clearance
    shallow_resistance: bool = True  # Lackenby's resistance increase in shallow water
    grounding: bool = True  # an under-keel clearance <= 0 ends the episode (terminated, collision penalty)

    def physics_terms(self):
        """The :class:`navsim.physics.confined.PhysicsTerms` of these settings."""
        from navsim.physics.confined import PhysicsTerms

        return PhysicsTerms(depth_field=self.depth_field, very_shallow_factors=self.very_shallow_factors,
                            bank_effect=self.bank_effect, squat=self.squat,
                            shallow_resistance=self.shallow_resistance)

    def pool_settings(self, vessel: str | None = None):
        """The :class:`navsim.env.pool.PoolSettings` of a generated-channel run (None for a named channel), its
        channels sized for ``vessel`` (default: the run's own)."""
        from navsim.env.pool import GENERATED, PoolSettings

        vessel = self.vessel if vessel is None else vessel
        if self.channel != GENERATED:
            return None
        return PoolSettings(pool_size=self.pool_size, pool_seed=self.pool_seed,
                            navigable_only=self.pool_navigable_only, current_kn=tuple(self.current_kn),
                            wind_kn=tuple(self.wind_kn), start_lateral_m=self.start_lateral_m,
                            condition_seed=self.seed, validation_seed=self.validation_seed,
                            validation_count=self.validation_count, vessel=vessel)


@dataclass
class IterationResult:
    """What one training iteration did.

    ``env_steps``: total environment steps (experiences) collected so far; ``episode_returns`` and
    ``episode_lengths``: episodes that ended during the iteration; ``diagnostics``: the learner's own
    columns (loss, TD error, epsilon, ...), all floats.
    """

    env_steps: int
    episode_returns: list[float] = field(default_factory=list)
    episode_lengths: list[float] = field(default_factory=list)
    diagnostics: dict[str, float] = field(default_factory=dict)


MakeEnv = Callable[..., Any]


def vessel_slice_env(make_env: MakeEnv, vessels: Any) -> MakeEnv:
    """``make_env`` for the worker process that holds ``vessels`` (consecutive indices) of the run: a factory
    that knows vessels apart (a generated-channel run gives each its own channel and condition) is told the
    first; any other is returned as it is."""
    if not getattr(make_env, "accepts_first_vessel", False) or len(vessels) == 0:
        return make_env
    return functools.partial(make_env, first_vessel=int(vessels[0]))


def episode_seed(seed: int, env_steps: int) -> int:
    """The environment seed of a run's ``setup``: ``seed`` at the start; on resume (``env_steps`` > 0) a seed of
    its own, derived from both, so a resumed run starts fresh episodes instead of replaying the first ones."""
    if env_steps == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(env_steps)]).generate_state(1)[0] & 0x7FFFFFFF)


def environment_state(env: Any, obs: Any) -> dict[str, Any] | None:
    """The running training batch and its last observations, for a checkpoint (None before ``setup``).

    With it a resumed run continues the very episodes it was sailing, so a run interrupted and resumed
    gives the same metrics as one that ran through.
    """
    if env is None or obs is None or not hasattr(env, "get_state"):
        return None
    return {"env": env.get_state(), "obs": np.array(obs, dtype=np.float32)}


def start_environment(make_env: MakeEnv, n_vessels: int, seed: int,
                      saved: dict[str, Any] | None) -> tuple[Any, np.ndarray]:
    """Build the training batch and its first observations: reset with ``seed``, or restored from ``saved``
    (an :func:`environment_state` of a checkpoint)."""
    env = make_env(n_vessels=n_vessels, seed=seed)
    if saved is None:
        return env, env.reset(seed=seed)
    env.set_state(saved["env"])
    return env, np.array(saved["obs"], dtype=np.float32)


class Learner(ABC):
    """Base of every learner. Subclasses set ``name``, ``description`` and ``Config`` (a dataclass)."""

    name: ClassVar[str]
    description: ClassVar[str]
    Config: ClassVar[type]
    #: diagnostics columns this learner always writes (so metrics.csv has a fixed header)
    diagnostic_keys: ClassVar[tuple[str, ...]] = ()

    def __init__(self, spec: Any, config: Any, seed: int, run: RunConfig | None = None):
        self.spec = spec
        self.config = config
        self.seed = int(seed)
        self.run = run or RunConfig(seed=seed)

    @abstractmethod
    def act(self, observations: np.ndarray, explore: bool = False) -> np.ndarray:
        """Action indices (N,) int64 for an (N, 7) float32 observation batch."""

    @abstractmethod
    def setup(self, make_env: MakeEnv) -> None:
        """Create the training environment(s); ``make_env(n_vessels=..., seed=...)`` builds a batch env."""

    @abstractmethod
    def run_iteration(self) -> IterationResult:
        """Collect at least ``run.steps_per_iteration`` experiences and learn from them."""

    @abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue training (weights, optimiser, buffers, counters, RNG states)."""

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from :meth:`state_dict`."""

    def policy_state(self) -> dict[str, Any]:
        """What greedy acting needs and nothing else (no replay, optimiser, counters): a shipped pilot's weights."""
        raise NoPolicyExportError(f"the {self.name!r} learner cannot export its policy alone (Ape-X DQN and PPO can)")

    def load_policy_state(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`policy_state`, ready to ``act(obs, explore=False)``."""
        raise NoPolicyExportError(f"the {self.name!r} learner cannot load a policy alone (Ape-X DQN and PPO can)")

    def continuous_policy(self) -> ContinuousPolicy:
        """The learner's continuous-rudder policy; learners with discrete actions only raise
        :class:`NoContinuousPolicyError`."""
        raise NoContinuousPolicyError(f"the {self.name!r} learner has discrete rudder actions only (paper III-C); "
                                      f"continuous-rudder evaluation needs a learner with a continuous policy "
                                      f"(the autopilot)")

    def close(self) -> None:  # noqa: B027 - a no-op by default; learners with worker processes override it
        """Release environments and worker processes."""


# ------------------------------------------------------------------ config helpers
def config_fields(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls)}


def parse_value(cls: type, key: str, raw: Any) -> Any:
    """Convert ``raw`` (a string from --set, or a TOML value) to the type of ``cls.key``."""
    fields = config_fields(cls)
    if key not in fields:
        raise ConfigError(f"unknown setting {key!r}; valid: {', '.join(sorted(fields))}")
    hints = typing.get_type_hints(cls)
    target = hints[key]
    try:
        return _convert(target, raw)
    except (TypeError, ValueError, OverflowError) as exc:
        shown = repr(raw) if len(repr(raw)) <= 60 else repr(raw)[:57] + "..."
        raise ConfigError(f"setting {key!r}: cannot use {shown} as {_type_name(target)} ({exc})") from None


def _type_name(t: Any) -> str:
    return getattr(t, "__name__", str(t))


def _convert(target: Any, raw: Any) -> Any:
    origin = typing.get_origin(target)
    if origin is tuple:
        args = typing.get_args(target)
        if not isinstance(raw, (str, list, tuple)):
            raise TypeError(f"expected a list or a comma-separated string, got {type(raw).__name__}")
        items = raw.split(",") if isinstance(raw, str) else list(raw)
        inner = args[0] if args else str
        return tuple(_convert(inner, x.strip() if isinstance(x, str) else x) for x in items if x != "")
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        args = [a for a in typing.get_args(target) if a is not type(None)]
        if isinstance(raw, str) and raw.lower() in ("none", "null"):
            return None
        return _convert(args[0], raw)
    if target is bool:
        if isinstance(raw, bool):
            return raw
        if str(raw).lower() in ("1", "true", "yes", "on"):
            return True
        if str(raw).lower() in ("0", "false", "no", "off"):
            return False
        raise ValueError("expected true or false")
    if target is int:
        if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
            raise ValueError("expected an integer")
        if isinstance(raw, float):
            if not raw.is_integer():
                raise ValueError("expected an integer")
            return int(raw)
        value = float(raw) if isinstance(raw, str) and ("e" in raw.lower() or "." in raw) else raw
        if isinstance(value, float):
            if not value.is_integer():
                raise ValueError("expected an integer")
            return int(value)
        return int(value)
    if target is float:
        if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
            raise TypeError(f"expected a number, got {type(raw).__name__}")
        value = float(raw)
        if value != value:
            raise ValueError("NaN is not allowed")
        return value
    if target is str:
        if not isinstance(raw, str):
            raise TypeError(f"expected a string, got {type(raw).__name__}")
        return raw
    return raw


def check_sizes(config: Any, limits: dict[str, int]) -> None:
    """Each named integer setting of ``config`` within its stated limit (channels/limits.py), and its ``hidden``
    layers, if it has them, within MAX_HIDDEN_LAYERS x MAX_HIDDEN_UNITS: checked before anything is allocated."""
    from channels.limits import MAX_HIDDEN_LAYERS, MAX_HIDDEN_UNITS, check_count

    for key, limit in limits.items():
        check_count(getattr(config, key), f"setting {key!r}", limit, ConfigError, minimum=0)
    hidden = getattr(config, "hidden", None)
    if hidden is not None:
        check_count(len(hidden), "setting 'hidden' (hidden layers)", MAX_HIDDEN_LAYERS, ConfigError, minimum=0)
        for units in hidden:
            check_count(units, "setting 'hidden' (units of a layer)", MAX_HIDDEN_UNITS, ConfigError)


def apply_settings(obj: Any, settings: dict[str, Any]) -> Any:
    """A copy of dataclass ``obj`` with ``settings`` (key -> raw value) converted and applied."""
    if not isinstance(settings, dict):
        raise ConfigError(f"settings must be a table of key = value, got {type(settings).__name__}")
    converted = {k: parse_value(type(obj), k, v) for k, v in settings.items()}
    return dataclasses.replace(obj, **converted)


def to_plain(obj: Any) -> dict[str, Any]:
    """A dataclass as a TOML-friendly dict (tuples as lists, None dropped)."""
    out = {}
    for k, v in dataclasses.asdict(obj).items():
        if v is None:
            continue
        out[k] = list(v) if isinstance(v, tuple) else v
    return out
