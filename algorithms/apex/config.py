"""Ape-X DQN settings: the paper's values (IV-C) as defaults, each with its source and interpretation.

How each paper setting is interpreted (the ambiguities are those of RLlib's APEX-DQN, ``ApexDQNConfig`` in
ray-project/ray ``rllib/algorithms/apex_dqn/apex_dqn.py``):

* ``target_update_every = 800_000`` (T_theta = 8e5 "steps of experience tuples"): counted in *trained
  samples* (gradient steps x batch size), as RLlib's Ape-X counts it. At the default replay ratio of 1
  trained sample per collected experience this equals 8e5 collected experiences, so both readings agree:
  a 6e6-experience run makes about 7 target copies.
* ``epsilon``: the paper's linear decay from 100 % to 10 % over 2e6 steps (Fig. 12), evaluated at the total
  number of collected experiences and shared by every actor. RLlib's PerWorkerEpsilonGreedy would override
  such a schedule; ``exploration = "per-actor"`` gives Ape-X's fixed eps_i = 0.4^(1 + 7 i / (N - 1)) instead.
* Segment ends bootstrap (they are ``truncated``); only collisions and the channel end are terminal.
* ``local_buffer = 50`` (b): an actor flushes its local buffer (with priorities from its own parameters,
  Eq. 11) once it holds at least b experiences; an actor steps all its vessels at once, so with >= 50
  vessels per actor every step is a flush.
* ``actor_sync_every = 400``: T_actor is not given in the paper; RLlib's Ape-X default
  (max_weight_sync_delay = 400 experiences) is used.
* Targets: Eqs. 11 and 13 are written one-step with a plain max, but the paper ran RLlib's APEX-DQN, whose
  defaults are 3-step returns and the double-Q target (RLlib ``n_step=3``, ``double_q=True``; Horgan et al. 2018
  also use 3-step double-Q). We follow the implementation:
  ``n_step = 3`` (exact at episode ends: a truncated end keeps gamma^k and bootstraps from the final
  observation, a terminal end does not bootstrap) and ``double_q = True`` (argmax from the online net, value
  from the target net). ``n_step = 1, double_q = False`` gives the equations as printed. Measured on Porto
  Sudeste (E04/E08/F04/F08, seed 0): with the printed one-step targets the greedy policy was still stuck at the
  first bend (E10 fraction 0.37) after 6e6 experiences; with 3-step double-Q it first completed E10 after
  0.6e6 (replay ratio 4) or 1.65e6 (replay ratio 1) experiences.
* ``replay_ratio = 4`` trained samples per collected experience: not given by the paper (RLlib's Ape-X default
  training_intensity is 1). 4 keeps the learner near its measured ~550 updates/s on this 2-core machine while the
  actors run at ~17k experiences/s. It was first picked by the E10 numbers above, and E10 is a test scenario, so
  that choice does not count: the figure profiles take the ratio from the tuning record
  (``paper_figures/tuning.py``), where candidates are scored on the training scenarios only with a held-out seed.
  In that sweep (1e6 experiences) ratio 4 completed the training scenarios (0.375 for ratio 1), so the
  default stands.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from algorithms.common.replay import DEFAULT_CAPACITY, DEFAULT_IS_BETA, DEFAULT_PRIORITY_ALPHA
from algorithms.common.schedules import PAPER_EPSILON_DECAY_STEPS, PAPER_EPSILON_END, PAPER_EPSILON_START
from algorithms.shared_settings import SHARED_BATCH_SIZE, SHARED_HIDDEN, SHARED_LEARNING_RATE, SHARED_N_ACTORS

#: gamma^k of an n-step transition (0 if it ended terminal): the replay's column beyond (s, a, r, s')
REPLAY_EXTRA_COLUMNS = {"discount": ((), np.float32)}


@dataclass
class ApexConfig:
    """Ape-X DQN hyperparameters (defaults: paper IV-C unless the comment names another source)."""

    hidden: tuple[int, ...] = SHARED_HIDDEN
    learning_rate: float = SHARED_LEARNING_RATE
    adam_eps: float = 1e-8  # torch / RLlib DQN default
    batch_size: int = SHARED_BATCH_SIZE
    replay_capacity: int = DEFAULT_CAPACITY  # N_buf = 4.8e5 (paper IV-C), FIFO removal of the oldest
    priority_alpha: float = DEFAULT_PRIORITY_ALPHA  # Ape-X paper / RLlib prioritized_replay_alpha
    priority_beta: float = DEFAULT_IS_BETA  # Ape-X paper / RLlib prioritized_replay_beta (fixed, no annealing)
    priority_eps: float = 1e-6  # RLlib prioritized_replay_eps
    replay_ratio: float = 4.0  # trained samples per collected experience (our choice, see the module docstring)
    learning_starts: int = 50_000  # RLlib Ape-X num_steps_sampled_before_learning_starts
    target_update_every: int = 800_000  # T_theta, in trained samples (see module docstring)
    grad_clip_norm: float = 40.0  # RLlib DQN grad_clip
    huber_delta: float = 1.0  # Eq. 12 + DQN: squared inside +-1, absolute outside
    double_q: bool = True  # RLlib APEX-DQN default (the paper's implementation); Eq. 13 as printed: False
    n_step: int = 3  # RLlib APEX-DQN / Ape-X paper; Eqs. 11 and 13 as printed: 1
    exploration: str = "linear"  # "linear" (paper Fig. 12) or "per-actor" (Ape-X eps_i)
    epsilon_start: float = PAPER_EPSILON_START  # paper IV-C
    epsilon_end: float = PAPER_EPSILON_END  # paper IV-C
    epsilon_decay_steps: int = PAPER_EPSILON_DECAY_STEPS  # paper IV-C
    per_actor_base: float = 0.4  # Ape-X eps (Horgan et al. 2018)
    per_actor_alpha: float = 7.0  # Ape-X alpha
    n_actors: int = SHARED_N_ACTORS  # logical actors, each a slice of the vessels with its own parameters
    local_buffer: int = 50  # b, paper IV-C
    actor_sync_every: int = 400  # T_actor in experiences per actor (RLlib max_weight_sync_delay)
    mode: str = "async"  # "async": actor process(es) + learner run concurrently; "sync": deterministic, one process
    actor_processes: int = 1  # async mode: processes hosting the logical actors (each its own Taichi runtime)
    queue_size: int = 16  # async mode: batches in flight between actors and learner (back-pressure)
    backend: str = "local"  # "local" or "ray" (actors as Ray actors)
    ray_address: str = ""  # Ray cluster address; "" starts a local Ray instance
    ray_replay_shards: int = 1  # Ray backend: replay memory shards
    torch_threads: int = 1  # measured: 1 thread is fastest for this MLP (see common/networks.py)
