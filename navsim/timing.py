"""The paper's time steps, defined once (no Taichi import, so every layer above may use them)."""

from __future__ import annotations

CONTROL_INTERVAL_S = 10.0  # T_transition, paper III-C: a rudder order is held for 10 s
TRAIN_DT_S = 2.0  # Delta T_train, paper IV-C: integration step in training
EVAL_DT_S = 0.1  # Delta T_eval, paper IV-C: integration step in evaluation

__all__ = ["CONTROL_INTERVAL_S", "EVAL_DT_S", "TRAIN_DT_S"]
