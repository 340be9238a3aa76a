"""Settings the paper gives every learner alike (paper IV-C), owned by no learner: Ape-X and PPO import them."""

from __future__ import annotations

SHARED_LEARNING_RATE = 1e-3  # paper IV-C: l_r = 0.001
SHARED_BATCH_SIZE = 128  # paper IV-C: B = 128
SHARED_HIDDEN = (64, 32)  # paper IV-C: 7-64-32-5 MLP, ReLU
PAPER_BUDGET_EXPERIENCES = 6_000_000  # paper IV-D: each training run collects 6e6 experiences
#: paper IV-C: "the target network was updated ... at a rate of T_theta = 8.10^5 steps of experience tuples
#: collected" (Ape-X DQN and the SB3 DQN peer)
PAPER_TARGET_UPDATE_EXPERIENCES = 800_000
#: what ``target_update_every`` counts: collected experiences (the paper's words) or trained samples (gradient
#: steps x batch size, RLlib's Ape-X counter; the two agree at replay ratio 1)
TARGET_UPDATE_UNITS = ("experiences", "trained_samples")
SHARED_N_ACTORS = 4  # logical actors (paper: one per core of 48); slices of the batched environment
