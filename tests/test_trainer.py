"""The training driver's state and progress label (issue 15): the checkpoint's driver entry keeps its version-2
keys, round-trips through :class:`TrainerState`, and the progress bar names the run's evaluation scenario."""

from __future__ import annotations

import math
from pathlib import Path

from algorithms.run_dir import MetricsWriter
from algorithms.runner import resolve_config
from algorithms.trainer import Trainer
from algorithms.trainer_state import TrainerState

#: the driver entry of a version-2 checkpoint written before the trainer existed (a new run's keys)
V2_KEYS = ["iteration", "env_steps", "wall_s", "episodes", "returns", "lengths", "last_eval"]


def test_state_keeps_the_version_2_driver_entry() -> None:
    assert list(TrainerState().to_dict()) == V2_KEYS
    entry = {"iteration": 7, "env_steps": 7000, "wall_s": 3.5, "episodes": 12,
             "returns": [float(i) for i in range(130)], "lengths": [5] * 3, "last_eval": 0.5, "best_eval": 0.97,
             "adopted_at_env_steps": 6000, "adopted_at_wall_s": 3.0, "unknown_key": "kept"}
    state = TrainerState.from_dict(entry)
    assert len(state.returns) == 100 and state.returns[0] == 30.0 and state.adopted_at_env_steps == 6000
    assert state.to_dict() == {**entry, "returns": entry["returns"][-100:]}
    partial = TrainerState.from_dict({"iteration": 2, "env_steps": 2000})
    assert partial.best_eval is None and math.isnan(partial.last_eval) and list(partial.to_dict()) == V2_KEYS


class _Bar:
    n = 0

    def update(self, n: int) -> None:
        self.n += n

    def set_postfix(self, **kwargs) -> None:
        self.postfix = kwargs


def test_progress_label_names_the_eval_scenario(tmp_path: Path) -> None:
    resolved = resolve_config("q-learning", settings={"eval_scenario": "E08"})
    trainer = Trainer(resolved, tmp_path, learner=None, factory=None, quiet=True)
    trainer._metrics = MetricsWriter(tmp_path / "metrics.csv", trainer.columns)
    trainer._bar = _Bar()
    trainer.state.last_eval = 0.25
    trainer.record({"iteration": 1, "env_steps": 1000, "env_steps_per_s": 10.0, "reward_mean_100": 1.0})
    assert trainer._bar.postfix == {"sps": "10", "R100": "1.00", "evalE08": "0.25"}
