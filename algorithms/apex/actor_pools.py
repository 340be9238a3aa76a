"""The actors of Ape-X DQN (:mod:`algorithms.apex.learner`): in this process (``mode = "sync"``) or in spawned
processes that feed a bounded queue (``mode = "async"``)."""

from __future__ import annotations

import queue as queue_module
import time
from typing import Any

import numpy as np

from algorithms.apex.actor import ActorFailure, ActorMessage, ActorWorker, actor_process_main, flatten_weights
from algorithms.apex.config import ApexConfig
from algorithms.base import MakeEnv, vessel_slice_env
from algorithms.run_config import RunConfig
from channels.errors import NavsimError

#: an actor process that ends this many times in a row without delivering an experience in between ends the run
MAX_ACTOR_FAILURES_IN_A_ROW = 3


class ActorFailedError(NavsimError):
    """An Ape-X actor process fails for good: the same way twice at its start, or too many times in a row."""


class InProcessActors:
    """Deterministic mode: the actor worker runs in this process, stepped when the learner needs data."""

    restarts = 0

    def __init__(self, make_env: MakeEnv, config: ApexConfig, run: RunConfig, weights):
        self.worker = ActorWorker(make_env, config, n_vessels=run.n_vessels, seed=run.seed, gamma=run.gamma,
                                  weights=weights)
        self.latest = weights

    def next_message(self, global_steps: int) -> ActorMessage:
        while True:
            due = self.worker.needs_sync()
            if due.any():
                self.worker.sync(self.latest, due)
            message = self.worker.collect(global_steps)
            if message is not None:
                return message

    def publish(self, weights, global_steps: int) -> None:
        self.latest = weights

    def state_dict(self) -> dict[str, Any]:
        return {"worker": self.worker.state_dict(), "latest": [(w.copy(), b.copy()) for w, b in self.latest]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.worker.load_state_dict(state["worker"])
        self.latest = [(np.asarray(w), np.asarray(b)) for w, b in state["latest"]]

    def close(self) -> None:
        pass


class ProcessActors:
    """Async mode: actor processes (spawned) feed a bounded queue; weights go out through shared memory.

    A process that ends is started again, within bounds: one that fails the same way twice before delivering
    anything (settings or an environment that cannot work), or :data:`MAX_ACTOR_FAILURES_IN_A_ROW` times without
    a delivery in between, ends the run with :class:`ActorFailedError`."""

    def __init__(self, make_env: MakeEnv, config: ApexConfig, run: RunConfig, weights, env_steps: int):
        import multiprocessing as mp

        ctx = mp.get_context("spawn")  # Taichi must never be forked (measured: a fork after ti.init hangs)
        flat = flatten_weights(weights)
        self.shared = ctx.Array("f", len(flat))
        np.frombuffer(self.shared.get_obj(), dtype=np.float32)[:] = flat
        self.version = ctx.Value("q", 0)
        self.global_steps = ctx.Value("q", int(env_steps))
        self.queue = ctx.Queue(maxsize=config.queue_size)
        self.stop = ctx.Event()
        self.restarts = 0
        self.procs = []
        n_proc = config.actor_processes
        vessels = np.array_split(np.arange(run.n_vessels), n_proc)
        actors = np.array_split(np.arange(config.n_actors), n_proc)
        self._spawn_args = []
        self.ctx = ctx
        self._delivered = [False] * n_proc  # the process (this incarnation) has sent an experience
        self._in_a_row = [0] * n_proc  # failures since the process last delivered
        self._start_failure: list[str | None] = [None] * n_proc  # how its last incarnation failed at start
        self._reasons: dict[int, str] = {}  # pid -> the exception an ended process reported
        for p in range(n_proc):
            args = (vessel_slice_env(make_env, vessels[p]), config, len(vessels[p]), run.seed + 1000 * p, run.gamma,
                    weights,
                    int(actors[p][0]) if len(actors[p]) else 0, config.n_actors, max(1, len(actors[p])),
                    self.shared, self.version, self.global_steps, self.queue, self.stop)
            self._spawn_args.append(args)
            self.procs.append(self._start(p))

    def _start(self, p: int):
        proc = self.ctx.Process(target=actor_process_main, args=self._spawn_args[p], kwargs={"process_index": p},
                                daemon=True, name=f"navsim-actor-{p}")
        proc.start()
        self._delivered[p] = False
        return proc

    def next_message(self, global_steps: int) -> ActorMessage:
        self.global_steps.value = int(global_steps)
        while True:
            try:
                message = self.queue.get(timeout=1.0)
            except queue_module.Empty:
                self._restart_dead()
                continue
            if isinstance(message, ActorFailure):
                self._reasons[message.pid] = message.reason
                if 0 <= message.source < len(self.procs) and self.procs[message.source].pid == message.pid:
                    self.procs[message.source].join(timeout=10.0)
                self._restart_dead()
                continue
            if 0 <= message.source < len(self.procs):
                self._delivered[message.source] = True
                self._in_a_row[message.source] = 0
                self._start_failure[message.source] = None
            return message

    def _restart_dead(self) -> None:
        for p, proc in enumerate(self.procs):
            if proc.is_alive():
                continue
            reason = self._reasons.pop(proc.pid, None) or f"ended with exit code {proc.exitcode}"
            self._in_a_row[p] += 1
            at_start = not self._delivered[p]
            if at_start and reason == self._start_failure[p]:
                raise ActorFailedError(f"apex-dqn: actor process {p} failed twice at its start, the same way: "
                                       f"{reason}")
            if self._in_a_row[p] >= MAX_ACTOR_FAILURES_IN_A_ROW:
                raise ActorFailedError(f"apex-dqn: actor process {p} ended {self._in_a_row[p]} times in a row "
                                       f"without delivering experiences (limit {MAX_ACTOR_FAILURES_IN_A_ROW}); "
                                       f"last: {reason}")
            self._start_failure[p] = reason if at_start else None
            self.restarts += 1
            self.procs[p] = self._start(p)

    def publish(self, weights, global_steps: int) -> None:
        flat = flatten_weights(weights)
        with self.shared.get_lock():
            np.frombuffer(self.shared.get_obj(), dtype=np.float32)[:] = flat
            self.version.value += 1

    def close(self) -> None:
        self.stop.set()
        deadline = time.time() + 10.0
        while any(p.is_alive() for p in self.procs) and time.time() < deadline:
            try:
                while True:
                    self.queue.get_nowait()
            except queue_module.Empty:
                pass
            time.sleep(0.05)
        for p in self.procs:
            if p.is_alive():
                p.terminate()
            p.join(timeout=2.0)
