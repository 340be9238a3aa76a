"""Ape-X actors (paper Algorithm 1): slices of a batched environment acting eps-greedily with their own
copies of the Q-network, computing initial priorities (Eq. 11) and flushing local buffers of b experiences.

:class:`ActorWorker` is used in-process (deterministic mode) and inside actor processes
(:func:`actor_process_main`, async mode). One worker drives one batch environment whose vessels are split
into ``n_actors`` logical actors; each has its own parameters, synchronised every ``actor_sync_every`` of
its experiences, and (optionally) its own eps.
"""

from __future__ import annotations

import queue as queue_module
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from algorithms.apex.config import ApexConfig
from algorithms.common.collect import step_batch
from algorithms.common.networks import NumpyMLP
from algorithms.common.schedules import linear_schedule, per_actor_epsilons

Weights = list[tuple[np.ndarray, np.ndarray]]


@dataclass
class ActorMessage:
    """A flushed local buffer: transitions with initial priorities, and the episodes that ended."""

    batch: dict[str, np.ndarray] | None
    priorities: np.ndarray
    env_steps: int = 0  # vessel-steps collected since the previous flush (experiences, for budgets and eps)
    episode_returns: list[float] = field(default_factory=list)
    episode_lengths: list[float] = field(default_factory=list)
    epsilon_mean: float = float("nan")

    source: int = -1  # async mode: the actor process that sent it

    @property
    def size(self) -> int:
        return int(len(self.priorities))


@dataclass
class ActorFailure:
    """What an actor process sends before it ends on an exception: which process, and the exception (one line)."""

    source: int
    pid: int
    reason: str


#: the exit code of an actor process that ended on an exception (after sending an :class:`ActorFailure`)
ACTOR_FAILED_EXIT_CODE = 3


def td_errors_numpy(net_q: Callable, net_q_next: Callable, batch: dict[str, np.ndarray],
                    q_online_next: Callable | None = None) -> np.ndarray:
    """TD errors R + discount * max_a Q(s', a) - Q(s, a) (Eq. 11, with n-step returns when n > 1).

    ``batch["reward"]`` is the (n-step) discounted return and ``batch["discount"]`` is gamma^k for a
    transition of k steps, 0 when it ended in a terminal state; truncated transitions (segment ends, time
    limits) keep gamma^k and bootstrap from ``next_obs`` (the final observation). With ``q_online_next``
    the double-Q target is used: argmax from it, value from ``net_q_next``.
    """
    q = net_q(batch["obs"])
    q_sa = q[np.arange(len(q)), batch["action"]]
    q_next = net_q_next(batch["next_obs"])
    if q_online_next is None:
        best = q_next.max(axis=1)
    else:
        best = q_next[np.arange(len(q_next)), q_online_next(batch["next_obs"]).argmax(axis=1)]
    return (batch["reward"] + batch["discount"] * best - q_sa).astype(np.float32)


class NStepAccumulator:
    """Turns per-step experience of N vessels into n-step transitions, exact at episode ends.

    Slot ``t % n`` holds the transition that started at step t. Every step adds gamma^k r_t to the open
    transitions; a transition is emitted when it spans n steps or when its vessel's episode ends: a
    terminated end gives discount 0, a truncated end keeps gamma^k and bootstraps from the final observation
    (so no return is cut at the wrong discount, the fragment-tail defect of RLlib's old-stack ``adjust_nstep``,
    which truncates n at a fragment end but still bootstraps with gamma^n).
    """

    def __init__(self, n: int, n_vessels: int, obs_dim: int, gamma: float):
        self.n, self.gamma = int(n), float(gamma)
        self.obs = np.zeros((self.n, n_vessels, obs_dim), dtype=np.float32)
        self.action = np.zeros((self.n, n_vessels), dtype=np.int64)
        self.ret = np.zeros((self.n, n_vessels), dtype=np.float64)
        self.length = np.zeros((self.n, n_vessels), dtype=np.int64)
        self.open = np.zeros((self.n, n_vessels), dtype=bool)
        self.t = 0

    _STATE = ("obs", "action", "ret", "length", "open")

    def state_dict(self) -> dict[str, Any]:
        return {**{key: getattr(self, key).copy() for key in self._STATE}, "t": int(self.t)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for key in self._STATE:
            getattr(self, key)[...] = np.asarray(state[key])
        self.t = int(state["t"])

    def push(self, obs, action, reward, next_obs, terminated, truncated, final_obs) -> dict[str, np.ndarray]:
        """Add one step of every vessel; return the transitions completed by it (possibly none)."""
        slot = self.t % self.n
        self.obs[slot], self.action[slot] = obs, action
        self.ret[slot], self.length[slot], self.open[slot] = 0.0, 0, True
        rewards = np.broadcast_to(np.asarray(reward, dtype=np.float64), self.ret.shape)
        self.ret[self.open] += (self.gamma ** self.length[self.open]) * rewards[self.open]
        self.length[self.open] += 1
        done = terminated | truncated
        emit = self.open & ((self.length >= self.n) | done[None, :])
        k, v = np.nonzero(emit)
        self.open[emit] = False
        self.t += 1
        ended = done[v]
        discount = np.where(terminated[v], 0.0, self.gamma ** self.length[k, v])
        return {"vessel": v, "obs": self.obs[k, v], "action": self.action[k, v],
                "reward": self.ret[k, v].astype(np.float32),
                "next_obs": np.where(ended[:, None], final_obs[v], next_obs[v]).astype(np.float32),
                "terminated": terminated[v] & ended, "truncated": truncated[v] & ended,
                "discount": discount.astype(np.float32)}


class ActorWorker:
    """One batch environment split into logical actors."""

    def __init__(self, make_env: Callable, config: ApexConfig, *, n_vessels: int, seed: int, gamma: float,
                 weights: Weights, first_actor: int = 0, n_actors_total: int | None = None, n_local: int | None = None):
        self.config = config
        self.gamma = float(gamma)
        self.env = make_env(n_vessels=n_vessels, seed=seed)
        self.n = self.env.num_envs
        self.n_local = n_local or min(config.n_actors, self.n)
        # vessel -> logical actor (contiguous slices)
        self.actor_of = (np.arange(self.n) * self.n_local) // self.n
        self.slices = [np.flatnonzero(self.actor_of == a) for a in range(self.n_local)]
        self.nets = [NumpyMLP(weights) for _ in range(self.n_local)]
        self.since_sync = np.zeros(self.n_local, dtype=np.int64)
        total = n_actors_total or self.n_local
        eps_all = per_actor_epsilons(total, config.per_actor_base, config.per_actor_alpha)
        self.fixed_eps = np.asarray(eps_all[first_actor:first_actor + self.n_local], dtype=np.float64)
        self.rng = np.random.default_rng(seed + 7919)
        self.obs = self.env.reset(seed=seed)
        self.nstep = NStepAccumulator(config.n_step, self.n, self.obs.shape[1], self.gamma)
        self._pending: list[dict[str, np.ndarray]] = []
        self._pending_prio: list[np.ndarray] = []
        self._pending_size = 0
        self._pending_steps = 0
        self._returns: list[float] = []
        self._lengths: list[float] = []
        self._eps_trace: list[float] = []

    def state_dict(self) -> dict[str, Any]:
        """Everything that evolves while the worker collects: environment, n-step window, unflushed local
        buffer, per-actor parameters and sync counters, RNG (for an exact resume in deterministic mode)."""
        return {"env": self.env.get_state(), "obs": np.array(self.obs, dtype=np.float32),
                "nstep": self.nstep.state_dict(), "nets": [net.get_weights() for net in self.nets],
                "since_sync": self.since_sync.copy(), "rng": self.rng.bit_generator.state,
                "pending": list(self._pending), "pending_prio": list(self._pending_prio),
                "pending_size": int(self._pending_size), "pending_steps": int(self._pending_steps),
                "returns": list(self._returns), "lengths": list(self._lengths), "eps_trace": list(self._eps_trace)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.env.set_state(state["env"])
        self.obs = np.array(state["obs"], dtype=np.float32)
        self.nstep.load_state_dict(state["nstep"])
        for net, weights in zip(self.nets, state["nets"], strict=True):
            net.set_weights(weights)
        self.since_sync[...] = np.asarray(state["since_sync"])
        self.rng.bit_generator.state = state["rng"]
        self._pending = [dict(b) for b in state["pending"]]
        self._pending_prio = [np.asarray(p) for p in state["pending_prio"]]
        self._pending_size, self._pending_steps = int(state["pending_size"]), int(state["pending_steps"])
        self._returns, self._lengths = list(state["returns"]), list(state["lengths"])
        self._eps_trace = list(state["eps_trace"])

    def epsilon(self, global_steps: int) -> np.ndarray:
        """eps per vessel: the shared linear schedule (paper Fig. 12) or the fixed per-actor values."""
        if self.config.exploration == "per-actor":
            return self.fixed_eps[self.actor_of]
        eps = float(linear_schedule(self.config.epsilon_start, self.config.epsilon_end,
                                    self.config.epsilon_decay_steps, global_steps))
        return np.full(self.n, eps)

    def _q(self, obs: np.ndarray, vessels: np.ndarray | None = None) -> np.ndarray:
        """Q-values of rows ``obs`` with the parameters of the logical actor owning each row's vessel."""
        owner = self.actor_of if vessels is None else self.actor_of[vessels]
        out = np.empty((len(obs), self.nets[0].out_dim), dtype=np.float32)
        for a in range(self.n_local):
            rows = np.flatnonzero(owner == a)
            if rows.size:
                out[rows] = self.nets[a](obs[rows])
        return out

    def needs_sync(self) -> np.ndarray:
        return self.since_sync >= self.config.actor_sync_every

    def sync(self, weights: Weights, actors: np.ndarray | None = None) -> None:
        """theta_actor <- theta for the given logical actors (Algorithm 1, line 17)."""
        for a in np.flatnonzero(np.ones(self.n_local, bool) if actors is None else actors):
            self.nets[a].set_weights(weights)
            self.since_sync[a] = 0

    def collect(self, global_steps: int) -> ActorMessage | None:
        """Step every vessel once; return a flushed local buffer when it holds >= b experiences."""
        obs = self.obs
        q = self._q(obs)
        eps = self.epsilon(global_steps)
        greedy = q.argmax(axis=1)
        explore = self.rng.random(self.n) < eps
        actions = np.where(explore, self.rng.integers(0, q.shape[1], self.n), greedy).astype(np.int64)
        step = step_batch(self.env, obs, actions)
        # the state reached is the bootstrap observation where an episode ended (final_obs), next_obs elsewhere
        batch = self.nstep.push(obs.astype(np.float32), actions, step.reward, step.next_obs, step.terminated,
                                step.truncated, step.reached_obs)
        vessels = batch.pop("vessel")
        if len(batch["action"]):
            # initial priorities with the actor's own parameters (Eq. 11)
            q_rows = lambda x: self._q(x, vessels)  # noqa: E731
            td = td_errors_numpy(q_rows, q_rows, batch)
            self._pending.append(batch)
            self._pending_prio.append(np.abs(td).astype(np.float32))
            self._pending_size += len(batch["action"])
        self._returns.extend(step.episode_returns)
        self._lengths.extend(step.episode_lengths)
        self._eps_trace.append(float(eps.mean()))
        self._pending_steps += self.n
        self.obs = step.next_obs
        self.since_sync += np.bincount(self.actor_of, minlength=self.n_local)
        if self._pending_size < self.config.local_buffer:
            return None
        message = ActorMessage({k: np.concatenate([b[k] for b in self._pending]) for k in self._pending[0]},
                               np.concatenate(self._pending_prio), self._pending_steps, self._returns, self._lengths,
                               float(np.mean(self._eps_trace)))
        self._pending, self._pending_prio, self._pending_size, self._pending_steps = [], [], 0, 0
        self._returns, self._lengths, self._eps_trace = [], [], []
        return message


def flatten_weights(weights: Weights) -> np.ndarray:
    return np.concatenate([np.concatenate([w.ravel(), b.ravel()]) for w, b in weights]).astype(np.float32)


def unflatten_weights(flat: np.ndarray, template: Weights) -> Weights:
    out, k = [], 0
    for w, b in template:
        nw, nb = w.size, b.size
        out.append((flat[k:k + nw].reshape(w.shape).copy(), flat[k + nw:k + nw + nb].reshape(b.shape).copy()))
        k += nw + nb
    return out


def actor_process_main(make_env, config: ApexConfig, n_vessels: int, seed: int, gamma: float, template: Weights,
                       first_actor: int, n_actors_total: int, n_local: int, shared_weights, weights_version,
                       global_steps, out_queue, stop_event, process_index: int = -1) -> None:
    """Entry point of an actor process (spawned: Taichi is initialised here, never inherited). An exception is
    sent to the learner as one :class:`ActorFailure` (no traceback), and the process exits with
    :data:`ACTOR_FAILED_EXIT_CODE`; the learner decides whether to start it again."""
    import os
    import sys

    from algorithms.common.processes import ignore_interrupts

    ignore_interrupts()
    try:
        _actor_loop(make_env, config, n_vessels, seed, gamma, template, first_actor, n_actors_total, n_local,
                    shared_weights, weights_version, global_steps, out_queue, stop_event, process_index)
    except Exception as exc:  # noqa: BLE001 - reported to the learner, which names it in its error
        reason = f"{type(exc).__name__}: {str(exc).splitlines()[0][:300] if str(exc) else ''}".rstrip(": ")
        failure = ActorFailure(process_index, os.getpid(), reason)
        for _ in range(10):  # a full queue nobody reads: give up after 5 s (the learner sees the exit code)
            if stop_event.is_set():
                break
            try:
                out_queue.put(failure, timeout=0.5)
                break
            except queue_module.Full:
                continue
        out_queue.close()
        out_queue.join_thread()  # the failure is in the pipe before the process ends
        sys.exit(ACTOR_FAILED_EXIT_CODE)


def _actor_loop(make_env, config: ApexConfig, n_vessels: int, seed: int, gamma: float, template: Weights,
                first_actor: int, n_actors_total: int, n_local: int, shared_weights, weights_version,
                global_steps, out_queue, stop_event, process_index: int) -> None:
    import os

    from algorithms.common.processes import ParentWatch

    parent = ParentWatch()
    os.environ.setdefault("NAVSIM_THREADS", "1")
    from navsim.runtime import ensure_init

    ensure_init("cpu", cpu_threads=1)
    weights = unflatten_weights(np.frombuffer(shared_weights.get_obj(), dtype=np.float32).copy(), template)
    worker = ActorWorker(make_env, config, n_vessels=n_vessels, seed=seed, gamma=gamma, weights=weights,
                         first_actor=first_actor, n_actors_total=n_actors_total, n_local=n_local)
    seen_version = weights_version.value
    while not stop_event.is_set() and not parent.parent_gone():
        due = worker.needs_sync()
        if due.any() and weights_version.value != seen_version:
            with shared_weights.get_lock():
                flat = np.frombuffer(shared_weights.get_obj(), dtype=np.float32).copy()
                seen_version = weights_version.value
            worker.sync(unflatten_weights(flat, template), due)
        message = worker.collect(int(global_steps.value))
        if message is None:
            continue
        message.source = process_index
        while not stop_event.is_set() and not parent.parent_gone():
            try:
                out_queue.put(message, timeout=0.5)
                break
            except queue_module.Full:
                continue
    if parent.parent_gone():  # no one will read what is still buffered: do not wait for it at exit
        out_queue.cancel_join_thread()
