"""The periodic evaluation (paper IV-D) in a spawned process, so training goes on while a snapshot of the policy sails.

:class:`BackgroundEvaluator` runs :func:`algorithms.periodic_eval.evaluate_fractions` on a
:meth:`Learner.policy_state` snapshot (its own Taichi runtime, one CPU thread), one evaluation in flight at a time;
the numbers are those of an inline evaluation of the same weights. Only learners that export their policy alone
qualify; :func:`use_background_eval` decides from ``eval_process``. Why: see docs/design_notes.md.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import queue as queue_module
from dataclasses import dataclass
from typing import Any

from algorithms.base import Learner
from algorithms.common.processes import ParentWatch, ignore_interrupts
from algorithms.periodic_eval import evaluate_fractions
from algorithms.registry import build_learner
from algorithms.run_config import ResolvedConfig, RunConfig
from channels.errors import NavsimError

#: ``eval_process = "auto"`` evaluates in the background from this run length on (experiences): starting the
#: process costs a few seconds (imports, Taichi's kernel cache), which a run of a few evaluations does not repay.
AUTO_MIN_STEPS = 200_000
EVAL_PROCESS_CHOICES = ("auto", "on", "off")
#: how long a result may take before the evaluator is presumed hung (s)
RESULT_TIMEOUT_S = 600.0


class BackgroundEvalError(NavsimError):
    """The evaluation process failed or died; ``job`` is the evaluation it did not deliver."""

    def __init__(self, message: str, job: EvalJob | None = None) -> None:
        super().__init__(message)
        self.job = job


def exports_policy(learner: Learner) -> bool:
    """Whether ``learner`` overrides :meth:`Learner.policy_state` (can hand its greedy policy to another process)."""
    return type(learner).policy_state is not Learner.policy_state


def use_background_eval(run: RunConfig, learner: Learner) -> bool:
    """The run's ``eval_process`` setting resolved for ``learner``: "on" and "auto" (for runs of at least
    :data:`AUTO_MIN_STEPS` experiences) evaluate in the background where the learner exports its policy."""
    if run.eval_process not in EVAL_PROCESS_CHOICES:
        raise NavsimError(f"setting 'eval_process' must be one of {', '.join(EVAL_PROCESS_CHOICES)}, "
                          f"got {run.eval_process!r}")
    if run.eval_process == "off" or not exports_policy(learner):
        return False
    return run.eval_process == "on" or run.steps >= AUTO_MIN_STEPS


@dataclass
class EvalJob:
    """A submitted evaluation: the iteration it belongs to, the policy snapshot and the driver state then."""

    iteration: int
    env_steps: int
    wall_s: float
    policy: dict[str, Any]
    driver: dict[str, Any]


def snapshot(state: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of a policy state taken now (its tensors share memory with the live, still-training weights,
    and a queue pickles what it is given later, in a feeder thread)."""
    return pickle.loads(pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))


def _evaluator_main(resolved: ResolvedConfig, inbox, outbox) -> None:
    """The evaluation process: build the learner once, then evaluate every policy snapshot it is sent."""
    ignore_interrupts()
    parent = ParentWatch()
    os.environ.setdefault("NAVSIM_THREADS", "1")
    from navsim.runtime import ensure_init

    ensure_init("cpu", cpu_threads=1)
    try:
        learner = build_learner(resolved)
    except Exception as exc:  # noqa: BLE001 - reported for the first job
        learner, failure = None, f"{type(exc).__name__}: {exc}"
    while True:
        try:
            policy = inbox.get(timeout=1.0)
        except queue_module.Empty:
            if parent.parent_gone():  # the training process was killed: no one will collect a result
                outbox.cancel_join_thread()
                return
            continue
        if policy is None:
            return
        if learner is None:
            outbox.put(("error", failure))
            continue
        try:
            learner.load_policy_state(policy)
            outbox.put(("ok", evaluate_fractions(learner, resolved.run)))
        except Exception as exc:  # noqa: BLE001 - reported to the trainer, which raises it as a navsim error
            outbox.put(("error", f"{type(exc).__name__}: {exc}"))


class BackgroundEvaluator:
    """A spawned evaluation process and the one job in flight (if any)."""

    def __init__(self, resolved: ResolvedConfig) -> None:
        ctx = mp.get_context("spawn")  # never fork a process that has initialised Taichi
        self._inbox = ctx.Queue()
        self._outbox = ctx.Queue()
        self._process = ctx.Process(target=_evaluator_main, args=(resolved, self._inbox, self._outbox),
                                    daemon=True, name="navsim-evaluator")
        self._process.start()
        self.pending: EvalJob | None = None

    def submit(self, job: EvalJob) -> None:
        if self.pending is not None:
            raise RuntimeError("an evaluation is already in flight; collect it first")
        self._inbox.put(job.policy)
        self.pending = job

    def collect(self, block: bool) -> tuple[EvalJob, dict[str, float]] | None:
        """The finished job and its fractions; None if none is pending, or (``block`` false) not finished yet."""
        if self.pending is None:
            return None
        waited = 0.0
        while True:
            try:
                status, value = self._outbox.get(timeout=1.0) if block else self._outbox.get_nowait()
                break
            except queue_module.Empty:
                if not self._process.is_alive():
                    job, self.pending = self.pending, None
                    raise BackgroundEvalError(f"the evaluation process died (exit code {self._process.exitcode}) "
                                              f"evaluating iteration {job.iteration}", job) from None
                if not block:
                    return None
                waited += 1.0
                if waited > RESULT_TIMEOUT_S:
                    job, self.pending = self.pending, None
                    raise BackgroundEvalError(f"no evaluation result after {RESULT_TIMEOUT_S:.0f} s", job) from None
        job, self.pending = self.pending, None
        if status != "ok":
            raise BackgroundEvalError(f"the evaluation of iteration {job.iteration} failed: {value}", job)
        return job, value

    def close(self) -> None:
        if self._process.is_alive():
            try:
                self._inbox.put(None)
            except (OSError, ValueError):
                pass
            self._process.join(timeout=5.0)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(timeout=5.0)
        self.pending = None
