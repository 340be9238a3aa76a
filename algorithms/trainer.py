"""The training loop shared by every learner: iterations, metrics rows, periodic evaluation, checkpoints, resume.

:class:`TrainerState` is the driver's progress, saved as a checkpoint's ``driver`` entry; :class:`Trainer`
runs one call of :func:`algorithms.runner.train` on a run directory that the caller has locked.
"""

from __future__ import annotations

import collections
import csv
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from algorithms.base import Learner, RunConfig
from algorithms.checkpoints import CheckpointError, load_checkpoint, restore_learner, save_checkpoint
from algorithms.registry import get_learner_class
from algorithms.run_config import ResolvedConfig
from algorithms.run_dir import (
    VesselCopy,
    prepare_run_dir,
    truncate_metrics,
    vessel_meta,
    write_config,
    write_meta,
    write_vessel_copy,
)
from channels.errors import NavsimError
from navsim.files import atomic_write_text

ADOPTION_FRACTION = 0.95  # paper IV-D: a policy can be adopted once it reaches 95 % of the channel in E10
#: metrics.csv column of the selection evaluation: the greedy policy's mean full-channel fraction over the run's
#: *training* scenarios (a run on generated channels: its validation channels). best.pt is chosen on it, never on
#: the test scenario of the eval column (E10 is unseen in training, paper IV-D).
SELECT_COLUMN = "select_fraction"
BASE_COLUMNS = ("iteration", "env_steps", "wall_s", "episodes", "reward_mean_100", "episode_len_mean_100",
                "epsilon", "env_steps_per_s")
#: Episodes in the running means reward_mean_100 and episode_len_mean_100.
WINDOW_EPISODES = 100
#: TrainerState fields a checkpoint's driver entry holds only once they are set.
_SET_LATER = ("best_eval", "best_select", "adopted_at_env_steps", "adopted_at_wall_s")


def _window() -> collections.deque:
    return collections.deque(maxlen=WINDOW_EPISODES)


@dataclass
class TrainerState:
    """Progress of a run since its start, kept across resumes.

    ``wall_s``: training time, s. ``returns`` / ``lengths``: the last 100 episodes' returns and lengths
    (steps). ``last_eval`` / ``best_eval``: fraction of the channel reached by the greedy policy in the eval
    scenario (0-1; NaN / None before the first evaluation); ``best_select``: the best selection evaluation
    (:data:`SELECT_COLUMN`), the one best.pt follows. ``adopted_at_*``: when an evaluation first reached
    ADOPTION_FRACTION.
    ``extra``: keys of a checkpoint's driver entry that this version does not know, written back unchanged.
    """

    iteration: int = 0
    env_steps: int = 0
    wall_s: float = 0.0
    episodes: int = 0
    returns: collections.deque = field(default_factory=_window)
    lengths: collections.deque = field(default_factory=_window)
    last_eval: float = math.nan
    best_eval: float | None = None
    best_select: float | None = None
    adopted_at_env_steps: int | None = None
    adopted_at_wall_s: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The checkpoint's ``driver`` entry (plain data; the ``_SET_LATER`` keys only once set)."""
        entry: dict[str, Any] = {"iteration": self.iteration, "env_steps": self.env_steps, "wall_s": self.wall_s,
                                 "episodes": self.episodes, "returns": list(self.returns),
                                 "lengths": list(self.lengths), "last_eval": self.last_eval}
        entry.update({key: getattr(self, key) for key in _SET_LATER if getattr(self, key) is not None})
        return {**entry, **self.extra}

    @classmethod
    def from_dict(cls, entry: dict[str, Any]) -> TrainerState:
        """The state of a checkpoint's ``driver`` entry (missing keys take the values of a new run)."""
        known = {f.name for f in fields(cls)} - {"extra", "returns", "lengths"}
        state = cls(**{k: v for k, v in entry.items() if k in known},
                    extra={k: v for k, v in entry.items() if k not in known | {"returns", "lengths"}})
        state.returns.extend(entry.get("returns", ()))
        state.lengths.extend(entry.get("lengths", ()))
        return state


@dataclass
class TrainResult:
    run_dir: Path
    iterations: int
    env_steps: int
    wall_s: float
    interrupted: bool = False
    last_eval_fraction: float = math.nan
    metrics_path: Path = field(default=Path())


def metric_columns(learner_cls: type, run: RunConfig) -> list[str]:
    """metrics.csv's header: the base columns, the evaluation column, then the learner's diagnostics."""
    cols = list(BASE_COLUMNS) + [f"eval_fraction_{run.eval_scenario}", SELECT_COLUMN]
    for key in learner_cls.diagnostic_keys:
        if key not in cols:
            cols.append(key)
    return cols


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


def _tensorboard(out: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except Exception:  # noqa: BLE001 - tensorboard is optional
        return None
    return SummaryWriter(str(out / "tb"))


def _progress(total: int, initial: int):
    if os.environ.get("CI") or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", unit_scale=True, dynamic_ncols=True)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt  # SIGTERM stops a run the way Ctrl-C does: with a checkpoint


class Trainer:
    """One call of training on a locked run directory: start or resume, iterate, evaluate, checkpoint, finish.

    ``factory`` builds the training environment (:class:`algorithms.runner.EnvFactory`);
    ``stop_after_iterations`` stops (with a checkpoint) after that many iterations in this call;
    ``vessel_copy``: a new run's vessel file, copied into the run directory at the start
    (:func:`algorithms.run_dir.pin_vessel`).
    """

    def __init__(self, resolved: ResolvedConfig, out: Path, learner: Learner, factory: Callable, *,
                 quiet: bool = False, stop_after_iterations: int | None = None, command: str | None = None,
                 vessel_copy: VesselCopy | None = None) -> None:
        self.resolved = resolved
        self.command = command
        self.vessel_copy = vessel_copy
        self.run_cfg = resolved.run
        self.out = out
        self.learner = learner
        self.factory = factory
        self.quiet = quiet
        self.stop_after_iterations = stop_after_iterations
        self.state = TrainerState()
        self.metrics_path = out / "metrics.csv"
        self.eval_column = f"eval_fraction_{self.run_cfg.eval_scenario}"
        self.columns = metric_columns(get_learner_class(resolved.algo), self.run_cfg)
        self._metrics_file = None
        self._writer: csv.DictWriter | None = None
        self._tb = None
        self._bar = None

    # ------------------------------------------------------------------ the call
    def run(self, *, force: bool = False, resume: bool = False) -> TrainResult:
        """Start (or with ``resume``, continue) the run and train until its step budget or an interruption."""
        if resume:
            self.resume()
        else:
            self.start(force=force)
        self._open_outputs()
        interrupted = False
        previous_sigterm = signal.getsignal(signal.SIGTERM)
        signal.signal(signal.SIGTERM, _interrupt)
        start = time.perf_counter() - float(self.state.wall_s)
        try:
            self.learner.setup(self.factory)
            interrupted = self._loop(start)
        except KeyboardInterrupt:
            interrupted = True
        except NavsimError:
            # a learner failure (e.g. a lost Ray replay shard): leave a checkpoint to resume from, then report it
            self._metrics_file.close()
            self.save_checkpoint("latest")
            self.learner.close()
            raise
        finally:
            signal.signal(signal.SIGTERM, previous_sigterm)
            self._close_outputs()
        self.save_checkpoint("latest")
        if not interrupted:
            self.finish()
        self.learner.close()
        s = self.state
        return TrainResult(self.out, int(s.iteration), int(s.env_steps), float(s.wall_s), interrupted,
                           float(s.last_eval), self.metrics_path)

    def _loop(self, start: float) -> bool:
        """Iterate until the step budget; True when stopped early by ``stop_after_iterations``."""
        run = self.run_cfg
        iterations_this_call = 0
        while self.state.env_steps < run.steps:
            row = self.iterate(start)
            if self.state.iteration % run.eval_every_iterations == 0:
                self.evaluate(row)
            self.record(row)
            iterations_this_call += 1
            if self.state.iteration % run.checkpoint_every_iterations == 0:
                self.save_checkpoint("latest")
            if self.stop_after_iterations is not None and iterations_this_call >= self.stop_after_iterations:
                return True
        return False

    # ------------------------------------------------------------------ setup
    def start(self, *, force: bool) -> None:
        """A new run: prepare the directory, write vessel.toml (a run on a vessel file), config.toml and meta.json."""
        prepare_run_dir(self.out, force=force)
        if self.vessel_copy is not None:
            write_vessel_copy(self.vessel_copy)
        write_config(self.out, self.resolved)
        write_meta(self.out, self.command, vessel_meta(self.resolved, self.vessel_copy))

    def resume(self) -> None:
        """Restore the learner and the state from checkpoints/latest.pt; drop the metrics rows after it."""
        path = self.checkpoint_path("latest")
        data = load_checkpoint(path)
        if data["algo"] != self.resolved.algo:
            raise CheckpointError(f"{path} is for {data['algo']!r}, not {self.resolved.algo!r}")
        restore_learner(self.learner, data, path, for_resume=True)
        self.state = TrainerState.from_dict(data["driver"])
        truncate_metrics(self.metrics_path, int(self.state.iteration))

    def _open_outputs(self) -> None:
        new_file = not self.metrics_path.exists()
        if not new_file:  # a run from an older version keeps its own header (new columns are left out)
            with self.metrics_path.open(newline="") as existing:
                header = next(csv.reader(existing), None)
            if header:
                self.columns = header
        self._metrics_file = self.metrics_path.open("a", newline="")
        self._writer = csv.DictWriter(self._metrics_file, fieldnames=self.columns, extrasaction="ignore", restval="")
        if new_file:
            self._writer.writeheader()
            self._metrics_file.flush()
        self._tb = _tensorboard(self.out)
        self._bar = None if self.quiet else _progress(self.run_cfg.steps, int(self.state.env_steps))

    def _close_outputs(self) -> None:
        self._metrics_file.close()
        if self._bar is not None:
            self._bar.close()
        if self._tb is not None:
            self._tb.close()

    # ------------------------------------------------------------------ one iteration
    def iterate(self, start: float) -> dict[str, Any]:
        """One learner iteration; its metrics row (``start``: perf_counter time the run's wall clock counts from)."""
        s = self.state
        steps_before = s.env_steps
        t_iter = time.perf_counter()
        result = self.learner.run_iteration()
        s.iteration += 1
        s.env_steps = int(result.env_steps)
        s.episodes += len(result.episode_returns)
        s.returns.extend(result.episode_returns)
        s.lengths.extend(result.episode_lengths)
        s.wall_s = time.perf_counter() - start
        row = {"iteration": s.iteration, "env_steps": s.env_steps, "wall_s": round(s.wall_s, 3),
               "episodes": s.episodes,
               "reward_mean_100": float(np.mean(s.returns)) if s.returns else math.nan,
               "episode_len_mean_100": float(np.mean(s.lengths)) if s.lengths else math.nan,
               "epsilon": result.diagnostics.get("epsilon", math.nan),
               "env_steps_per_s": (s.env_steps - steps_before) / max(time.perf_counter() - t_iter, 1e-9)}
        row.update(result.diagnostics)
        return row

    def evaluate(self, row: dict[str, Any]) -> None:
        """Evaluate the greedy policy into ``row``; save best.pt when the selection evaluation (training
        scenarios, :data:`SELECT_COLUMN`) is at least the best so far, so of equal scores the latest policy is
        kept; and, the first time the eval scenario reaches the adoption criterion (paper IV-D), adopted.pt,
        a record of when, never a selection."""
        s = self.state
        fractions = evaluate_fractions(self.learner, self.run_cfg)
        s.last_eval = fractions[self.eval_column]
        row.update(fractions)
        s.best_eval = s.last_eval if s.best_eval is None else max(s.best_eval, s.last_eval)
        select = fractions[SELECT_COLUMN]
        if s.best_select is None or select >= s.best_select:
            s.best_select = select
            self.save_checkpoint("best")
        if s.last_eval >= ADOPTION_FRACTION and s.adopted_at_env_steps is None:
            s.adopted_at_env_steps = s.env_steps
            s.adopted_at_wall_s = s.wall_s
            self.save_checkpoint("adopted")

    def record(self, row: dict[str, Any]) -> None:
        """Append ``row`` to metrics.csv (flushed), TensorBoard and the progress bar."""
        s = self.state
        self._writer.writerow(row)
        self._metrics_file.flush()
        if self._tb is not None:
            for key, value in row.items():
                if isinstance(value, (int, float)) and key != "iteration" and not math.isnan(float(value)):
                    self._tb.add_scalar(key, value, s.env_steps)
        if self._bar is not None:
            self._bar.update(s.env_steps - self._bar.n)
            self._bar.set_postfix(**{"sps": f"{row['env_steps_per_s']:.0f}", "R100": f"{row['reward_mean_100']:.2f}",
                                     f"eval{self.run_cfg.eval_scenario}": f"{s.last_eval:.2f}"})

    # ------------------------------------------------------------------ checkpoints and the end
    def checkpoint_path(self, name: str) -> Path:
        return self.out / "checkpoints" / f"{name}.pt"

    def save_checkpoint(self, name: str) -> None:
        """checkpoints/NAME.pt (latest, best or adopted), written atomically; best and adopted are chosen policies
        and hold the policy alone where the learner can export it (``save_checkpoint(policy_only=True)``)."""
        save_checkpoint(self.checkpoint_path(name), self.learner, self.state.to_dict(), self.resolved,
                        policy_only=name != "latest")

    def finish(self) -> None:
        """final_eval.json: the greedy policy at the end of the run, whatever the evaluation period (Fig. 15's
        last point), with the best evaluation and when the policy was first adopted."""
        s = self.state
        fractions = evaluate_fractions(self.learner, self.run_cfg)
        final = {"iteration": s.iteration, "env_steps": s.env_steps, "wall_s": s.wall_s, **fractions,
                 "best_eval_fraction": s.best_eval, "best_select_fraction": s.best_select,
                 "adopted_at_env_steps": s.adopted_at_env_steps,
                 "adopted_at_wall_s": s.adopted_at_wall_s}
        s.last_eval = final[self.eval_column]
        atomic_write_text(self.out / "final_eval.json", json.dumps(final, indent=2))
