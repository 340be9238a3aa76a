"""Ape-X DQN settings: the paper's values (IV-C) as defaults, each with its source.

How each paper setting is read where the paper is ambiguous (target-copy counting, epsilon, n-step double-Q
targets, the replay ratio) and the runs behind those choices: see docs/design_notes.md, "Ape-X DQN settings".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from algorithms.common.replay import DEFAULT_CAPACITY, DEFAULT_IS_BETA, DEFAULT_PRIORITY_ALPHA
from algorithms.common.schedules import PAPER_EPSILON_DECAY_STEPS, PAPER_EPSILON_END, PAPER_EPSILON_START
from algorithms.shared_settings import (
    PAPER_TARGET_UPDATE_EXPERIENCES,
    SHARED_BATCH_SIZE,
    SHARED_HIDDEN,
    SHARED_LEARNING_RATE,
    SHARED_N_ACTORS,
)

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
    replay_ratio: float = 8.0  # trained samples per experience: DQN's (Mnih et al. 2015), tuned (module docstring)
    learning_starts: int = 50_000  # RLlib Ape-X num_steps_sampled_before_learning_starts
    target_update_every: int = PAPER_TARGET_UPDATE_EXPERIENCES  # T_theta, paper IV-C, in target_update_unit
    target_update_unit: str = "experiences"  # paper IV-C "experience tuples collected"; or "trained_samples"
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
    torch_threads: int = 1  # 1 thread is fastest for this MLP (docs/design_notes.md)
