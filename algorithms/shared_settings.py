"""Settings the paper gives every learner alike (paper IV-C), owned by no learner: Ape-X and PPO import them."""

from __future__ import annotations

SHARED_LEARNING_RATE = 1e-3  # paper IV-C: l_r = 0.001
SHARED_BATCH_SIZE = 128  # paper IV-C: B = 128
SHARED_HIDDEN = (64, 32)  # paper IV-C: 7-64-32-5 MLP, ReLU
PAPER_BUDGET_EXPERIENCES = 6_000_000  # paper IV-D: each training run collects 6e6 experiences
SHARED_N_ACTORS = 4  # logical actors (paper: one per core of 48); slices of the batched environment
