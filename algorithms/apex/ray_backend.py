"""Ape-X beyond one machine: actors and the replay memory as Ray actors (Ray core, no RLlib).

* Each actor is a Ray actor with its own Taichi batch environment (Taichi is initialised inside the actor's
  process, never inherited from the driver) and its own eps; it pushes flushed local buffers with their
  initial priorities straight to a replay shard, and reports only counts and episode statistics.
* The replay memory is one or more Ray actors (``ray_replay_shards``), each a :class:`PrioritizedReplay`
  of capacity / shards. The learner, in the driver, samples prioritized batches from them (prefetching a
  few calls ahead so the RPC latency overlaps SGD) and writes priorities back to the shard they came from.
* Weights are broadcast through the object store (``ray.put``), every ``actor_sync_every`` experiences.
* Fault tolerance: actors are created with ``max_restarts=-1``; Ray restarts an actor that died (its
  constructor builds a fresh environment); a call in flight at the death raises ``RayActorError`` and is
  resubmitted. Each actor incarnation reports a fresh id and whether Ray restarted it
  (``was_current_actor_reconstructed``), so every restart is counted, also one before the actor first answered.
  Experiences already in the replay are unaffected because the replay lives in other processes. A replay
  shard is not restarted (its contents would be gone): losing one ends the run with :class:`ReplayLostError`;
  the driver then writes a checkpoint (network, optimiser, counters; the replay contents are lost) to resume
  from.
"""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np

from algorithms.apex.actor import ActorMessage
from algorithms.apex.config import REPLAY_EXTRA_COLUMNS, ApexConfig
from algorithms.base import vessel_slice_env
from algorithms.run_config import RunConfig
from channels.errors import NavsimError

SAMPLE_BATCHES_PER_CALL = 8  # prioritized batches fetched per replay RPC (amortises ~2-4 ms per call)
PREFETCH_CALLS = 2  # sample calls kept in flight (our choice: hides the replay RPC latency behind SGD)


class RayUnavailableError(NavsimError):
    pass


class ReplayLostError(NavsimError):
    pass


class ActorsFailingError(NavsimError):
    pass


ACTOR_RESTART_TIMEOUT_S = 300.0  # an actor that produces nothing this long (e.g. cannot restart) ends the run
RETRY_DELAY_S = 0.5  # wait before resubmitting to an actor that Ray is restarting


def import_ray():
    try:
        import ray
    except ImportError:
        raise RayUnavailableError("the Ray backend needs Ray: pip install 'navsim[ray]'") from None
    return ray


def _remote_classes(ray):
    from algorithms.apex.actor import ActorWorker
    from algorithms.common.replay import PrioritizedReplay

    class ReplayShard:
        """One shard of the prioritized replay memory."""

        def __init__(self, capacity: int, obs_dim: int, alpha: float, eps: float, seed: int):

            self.replay = PrioritizedReplay(capacity, obs_dim, alpha=alpha, eps=eps, extra_columns=REPLAY_EXTRA_COLUMNS)
            self.rng = np.random.default_rng(seed)

        def add(self, batch: dict, priorities: np.ndarray) -> int:
            self.replay.add(batch, priorities)
            return self.replay.size

        def sample(self, n_batches: int, batch_size: int, beta: float):
            if self.replay.size == 0:
                return []
            return [self.replay.sample(batch_size, beta, self.rng) for _ in range(n_batches)]

        def update_priorities(self, indices: np.ndarray, td_errors: np.ndarray) -> None:
            self.replay.update_priorities(indices, td_errors)

        def stats(self) -> tuple[int, float, float]:
            return self.replay.size, float(self.replay.mean_priority), float(self.replay.tree.total)

        def state_dict(self) -> dict:
            return self.replay.state_dict()

        def load_state_dict(self, state: dict) -> int:
            self.replay.load_state_dict(state)
            return self.replay.size

    class RayActorWorker:
        """An Ape-X actor in its own process: a batch environment slice, its own parameters and eps."""

        def __init__(self, make_env, config: ApexConfig, n_vessels: int, seed: int, gamma: float, weights,
                     first_actor: int, n_actors_total: int, n_local: int):
            import uuid

            from algorithms.common.networks import set_torch_threads
            from navsim.runtime import ensure_init

            ensure_init("cpu", cpu_threads=1)
            set_torch_threads(1)
            self.incarnation = uuid.uuid4().hex  # a restarted actor (constructor run again) reports a new one
            self.restarted = bool(ray.get_runtime_context().was_current_actor_reconstructed)
            self.worker = ActorWorker(make_env, config, n_vessels=n_vessels, seed=seed, gamma=gamma,
                                      weights=weights, first_actor=first_actor, n_actors_total=n_actors_total,
                                      n_local=n_local)

        def pid(self) -> int:
            import os

            return os.getpid()

        def run(self, n_messages: int, weights, global_steps: int, shard) -> dict:
            """Collect ``n_messages`` local-buffer flushes, push each to ``shard``; return counts and stats."""
            if weights is not None:
                due = self.worker.needs_sync()
                if due.any():
                    self.worker.sync(weights, due)
            size, steps, returns, lengths, eps = 0, 0, [], [], []
            pushes = []
            for _ in range(n_messages):
                message = None
                while message is None:
                    message = self.worker.collect(global_steps + steps)
                pushes.append(shard.add.remote(message.batch, message.priorities))
                size += message.size
                steps += message.env_steps
                returns += message.episode_returns
                lengths += message.episode_lengths
                eps.append(message.epsilon_mean)
            ray.get(pushes)  # the experiences are in the replay before this call reports them
            return {"size": size, "steps": steps, "returns": returns, "lengths": lengths,
                    "eps": float(np.mean(eps)), "incarnation": self.incarnation, "restarted": self.restarted}

    return (ray.remote(max_restarts=0, num_cpus=0)(ReplayShard),
            ray.remote(max_restarts=-1, max_task_retries=0, num_cpus=1)(RayActorWorker))


class RayReplay:
    """The learner's view of the replay shards: the PrioritizedReplay methods the learner calls."""

    def __init__(self, ray, shards: list, batch_size: int, beta: float):
        self.ray = ray
        self.shards = shards
        self.batch_size = batch_size
        self.beta = beta
        self._ready: deque = deque()
        self._in_flight: deque = deque()
        self._last_shard = 0
        self._next_shard = 0
        self._size = 0
        self._mean_priority = 0.0

    def _call(self, ref):
        try:
            return self.ray.get(ref)
        except self.ray.exceptions.RayActorError as exc:
            raise ReplayLostError(f"a replay memory actor died ({type(exc).__name__}); its experiences are lost. "
                                  f"A checkpoint was written: resume with `navsim train --resume RUN_DIR`") from None

    def refresh_stats(self) -> None:
        stats = [self._call(s.stats.remote()) for s in self.shards]
        self._size = int(sum(s[0] for s in stats))
        self._mean_priority = float(np.mean([s[1] for s in stats])) if stats else 0.0

    @property
    def size(self) -> int:
        return self._size

    @size.setter
    def size(self, value: int) -> None:
        self._size = int(value)

    @property
    def mean_priority(self) -> float:
        return self._mean_priority

    def add(self, batch, priorities) -> None:
        """Add from the driver (actors normally push to their shard directly), round-robin over shards."""
        shard = self.shards[self._next_shard]
        self._next_shard = (self._next_shard + 1) % len(self.shards)
        self._size = self._call(shard.add.remote(batch, priorities))

    def sample(self, batch_size: int, beta: float, rng=None):
        while not self._ready:
            while len(self._in_flight) < PREFETCH_CALLS:
                shard = self._next_shard
                self._next_shard = (self._next_shard + 1) % len(self.shards)
                ref = self.shards[shard].sample.remote(SAMPLE_BATCHES_PER_CALL, batch_size, beta)
                self._in_flight.append((shard, ref))
            shard, ref = self._in_flight.popleft()
            for item in self._call(ref):
                self._ready.append((shard, item))
        shard, (batch, indices, weights) = self._ready.popleft()
        self._last_shard = shard
        return batch, indices, weights

    def update_priorities(self, indices, td_errors) -> None:
        self.shards[self._last_shard].update_priorities.remote(indices, td_errors)

    def state_dict(self) -> dict:
        return {"shards": [self._call(s.state_dict.remote()) for s in self.shards]}

    def load_state_dict(self, state: dict) -> None:
        shard_states = state["shards"] if "shards" in state else [state]
        if len(shard_states) != len(self.shards):
            raise NavsimError(f"the checkpoint's replay has {len(shard_states)} shard(s), this run {len(self.shards)}; "
                              f"resume with --set ray_replay_shards={len(shard_states)}")
        for s, st in zip(self.shards, shard_states, strict=True):
            self._call(s.load_state_dict.remote(st))
        self.refresh_stats()


class RayActors:
    """Driver side of the Ray backend: the same interface as the local actor backends."""

    def __init__(self, make_env, config: ApexConfig, run: RunConfig, weights, env_steps: int,
                 replay_state: dict | None = None):
        ray = import_ray()
        self.ray = ray
        if not ray.is_initialized():
            address = config.ray_address or None
            if address:
                ray.init(address=address, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(num_cpus=max(2, config.actor_processes), include_dashboard=False, log_to_driver=False)
            self._owns_ray = True
        else:
            self._owns_ray = False
        Shard, Actor = _remote_classes(ray)
        shards = max(1, config.ray_replay_shards)
        self.shards = [Shard.remote(math.ceil(config.replay_capacity / shards), 7, config.priority_alpha,
                                    config.priority_eps, run.seed + 17 * k) for k in range(shards)]
        self.replay = RayReplay(ray, self.shards, config.batch_size, config.priority_beta)
        self.capacity = math.ceil(config.replay_capacity / shards) * shards
        if replay_state is not None:
            self.replay.load_state_dict(replay_state)
        n_proc = config.actor_processes
        vessels = np.array_split(np.arange(run.n_vessels), n_proc)
        actors = np.array_split(np.arange(config.n_actors), n_proc)
        self.actors = []
        for p in range(n_proc):
            self.actors.append(Actor.remote(vessel_slice_env(make_env, vessels[p]), config, len(vessels[p]),
                                            run.seed + 1000 * p, run.gamma,
                                            weights, int(actors[p][0]) if len(actors[p]) else 0, config.n_actors,
                                            max(1, len(actors[p]))))
        # messages per call: about actor_sync_every experiences, so weights are refreshed between calls
        per_message = max(config.local_buffer, max(len(v) for v in vessels))
        self.messages_per_call = max(1, config.actor_sync_every // per_message)
        self.weights_ref = ray.put(weights)
        self.restarts = 0
        self._unavailable_since: list[float | None] = [None] * n_proc
        self._retry_at: dict[int, float] = {}
        self._incarnations: list[str | None] = [None] * n_proc
        self._calls = {}
        for k in range(len(self.actors)):
            self._submit(k, env_steps)

    def _submit(self, k: int, global_steps: int) -> None:
        shard = self.shards[k % len(self.shards)]
        ref = self.actors[k].run.remote(self.messages_per_call, self.weights_ref, int(global_steps), shard)
        self._calls[ref] = k

    def next_message(self, global_steps: int) -> ActorMessage:
        ray = self.ray
        while True:
            now = time.monotonic()
            for k, due in list(self._retry_at.items()):
                if now >= due:
                    del self._retry_at[k]
                    self._submit(k, global_steps)
            if not self._calls:
                time.sleep(RETRY_DELAY_S)
                continue
            ready, _ = ray.wait(list(self._calls), num_returns=1, timeout=RETRY_DELAY_S)
            if not ready:
                continue
            ref = ready[0]
            k = self._calls.pop(ref)
            try:
                result = ray.get(ref)
            except ray.exceptions.RayActorError as exc:
                # the actor died with this call in flight, or is being restarted by Ray: retry it shortly
                since = self._unavailable_since[k] or time.monotonic()
                self._unavailable_since[k] = since
                if time.monotonic() - since > ACTOR_RESTART_TIMEOUT_S:
                    raise ActorsFailingError(
                        f"Ape-X actor {k} produced nothing for {ACTOR_RESTART_TIMEOUT_S:.0f} s (it keeps failing or "
                        f"cannot restart); last error: {str(exc).splitlines()[0][:300]}") from None
                self._retry_at[k] = time.monotonic() + RETRY_DELAY_S
                continue
            except ray.exceptions.RayTaskError as exc:
                if "ReplayLost" in str(exc) or "RayActorError" in str(exc):
                    raise ReplayLostError("a replay memory actor died while an actor was pushing to it; "
                                          "resume from the checkpoint with `navsim train --resume RUN_DIR`") from None
                raise
            self._unavailable_since[k] = None
            if result["incarnation"] != self._incarnations[k] and result["restarted"]:
                self.restarts += 1  # a process Ray restarted answered for the first time
            self._incarnations[k] = result["incarnation"]
            self._submit(k, global_steps + result["steps"])
            self.replay.size = min(self.replay.size + result["size"], self.capacity)
            return ActorMessage(batch=None, priorities=np.zeros(result["size"], dtype=np.float32),
                                env_steps=result["steps"], episode_returns=result["returns"],
                                episode_lengths=result["lengths"], epsilon_mean=result["eps"])

    def publish(self, weights, global_steps: int) -> None:
        self.weights_ref = self.ray.put(weights)

    def close(self) -> None:
        ray = self.ray
        for actor in self.actors:
            try:
                ray.kill(actor, no_restart=True)
            except Exception:  # noqa: BLE001 - already gone
                pass
        for shard in self.shards:
            try:
                ray.kill(shard, no_restart=True)
            except Exception:  # noqa: BLE001
                pass
        if self._owns_ray:
            ray.shutdown()
