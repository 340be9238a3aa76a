"""Building blocks shared by navsim's learners: sum tree, replay memories, schedules, networks, seeding.

Importing this package does not import torch; the torch-backed helpers in :mod:`.networks` import it
when called.
"""

from algorithms.common.networks import (
    NumpyMLP,
    hard_update,
    huber_td_loss,
    mlp,
    numpy_weights,
    set_torch_threads,
)
from algorithms.common.replay import ColumnSpec, PrioritizedReplay, UniformReplay, default_columns
from algorithms.common.schedules import linear_schedule, paper_epsilon, per_actor_epsilons
from algorithms.common.seeding import seed_everything, worker_seed
from algorithms.common.sumtree import SumTree

__all__ = [
    "ColumnSpec",
    "NumpyMLP",
    "PrioritizedReplay",
    "SumTree",
    "UniformReplay",
    "default_columns",
    "hard_update",
    "huber_td_loss",
    "linear_schedule",
    "mlp",
    "numpy_weights",
    "paper_epsilon",
    "per_actor_epsilons",
    "seed_everything",
    "set_torch_threads",
    "worker_seed",
]
