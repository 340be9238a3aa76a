"""The batched 3-DOF MMG model (Taichi) and its float64 numpy reference. Knows nothing of channels or RL."""

from navsim.physics.confined import PAPER_TERMS, RESTRICTED_TERMS, PhysicsTerms
from navsim.physics.params import build_params, equilibrium_rps, shallow_water_factors
from navsim.physics.reference import STATE_COLUMNS
from navsim.physics.simulator import CONTROL_INTERVAL_S, EVAL_DT_S, TRAIN_DT_S, BatchSimulator

__all__ = ["BatchSimulator", "STATE_COLUMNS", "CONTROL_INTERVAL_S", "TRAIN_DT_S", "EVAL_DT_S",
           "build_params", "equilibrium_rps", "shallow_water_factors", "PhysicsTerms", "PAPER_TERMS",
           "RESTRICTED_TERMS"]
