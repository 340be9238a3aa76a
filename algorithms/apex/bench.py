"""``navsim bench apex``: where Ape-X's time goes, measured separately.

* actors: experiences/s collected by one actor worker (batched environment step, numpy Q forward for
  eps-greedy actions, n-step bookkeeping and initial priorities), no learner;
* learner: gradient updates/s on a filled replay (sample, forward/backward, Adam, priority write-back);
* end to end: a short asynchronous training run (actors and learner together), experiences/s and updates/s.
"""

from __future__ import annotations

import tempfile
import time
from typing import Any

import numpy as np

from algorithms.apex.actor import ActorWorker
from algorithms.apex.config import ApexConfig
from algorithms.apex.learner import ApexDQN
from algorithms.common.networks import numpy_weights
from algorithms.run_config import RunConfig
from algorithms.runner import EnvFactory


def bench_actors(n_vessels: int = 64, seconds: float = 3.0, config: ApexConfig | None = None,
                 vessel: str = "suezmax") -> float:
    """Experiences/s of one actor worker on ``vessel`` (a built-in name or a vessel TOML file)."""
    config = config or ApexConfig()
    run = RunConfig(n_vessels=n_vessels, vessel=vessel)
    learner = ApexDQN(_spec(), config, seed=0, run=run)
    factory = EnvFactory(run.channel, tuple(run.scenarios), run.dt, n_vessels, 0, vessel=vessel)
    worker = ActorWorker(factory, config, n_vessels=n_vessels, seed=0, gamma=run.gamma,
                         weights=numpy_weights(learner.online))
    for _ in range(5):
        worker.collect(1_000_000)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        worker.collect(1_000_000)
        steps += worker.n
    return steps / (time.perf_counter() - t0)


def bench_learner(seconds: float = 3.0, config: ApexConfig | None = None, fill: int = 100_000) -> float:
    config = config or ApexConfig()
    learner = ApexDQN(_spec(), config, seed=0, run=RunConfig())
    rng = np.random.default_rng(0)
    batch = {"obs": rng.normal(size=(fill, 7)).astype(np.float32), "action": rng.integers(0, 5, fill),
             "reward": rng.random(fill).astype(np.float32), "next_obs": rng.normal(size=(fill, 7)).astype(np.float32),
             "terminated": rng.random(fill) < 0.02, "truncated": rng.random(fill) < 0.03,
             "discount": np.full(fill, 0.99**3, np.float32)}
    learner.replay.add(batch, rng.random(fill))
    for _ in range(20):
        learner._train_step()
    updates, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        learner._train_step()
        updates += 1
    return updates / (time.perf_counter() - t0)


def bench_end_to_end(steps: int = 200_000, vessel: str = "suezmax") -> dict[str, float]:
    from algorithms.runner import resolve_config, train

    resolved = resolve_config("apex-dqn", settings={"learning_starts": "20000", "eval_every_iterations": "1000000"},
                              overrides={"steps": steps, "vessel": vessel})
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = train(resolved, f"{tmp}/run", quiet=True)
        wall = time.perf_counter() - t0
        import csv

        with result.metrics_path.open() as fh:
            rows = list(csv.DictReader(fh))
    late = rows[len(rows) // 2:]  # steady state: after start-up and learning_starts
    return {"wall_s": wall, "experiences_per_s": float(np.median([float(r["experiences_per_s"]) for r in late])),
            "learner_updates_per_s": float(np.median([float(r["learner_updates_per_s"]) for r in late]))}


def _spec():
    from navsim.env.batch import LearnerEnvInfo

    return LearnerEnvInfo()


def bench_apex(seconds: float = 3.0, end_to_end_steps: int = 200_000, vessel: str = "suezmax") -> dict[str, Any]:
    """The three measurements (``vessel``: the ship the actors sail; its name is the ``vessel`` entry)."""
    from navsim.vessels import load_vessel

    config = ApexConfig()
    out: dict[str, Any] = {"vessel": load_vessel(vessel).name,
                           "actor_experiences_per_s": bench_actors(seconds=seconds, config=config, vessel=vessel),
           "learner_updates_per_s": bench_learner(seconds=seconds, config=config)}
    out["learner_trained_samples_per_s"] = out["learner_updates_per_s"] * config.batch_size
    out["learner_bound_experiences_per_s"] = out["learner_trained_samples_per_s"] / config.replay_ratio
    if end_to_end_steps:
        e2e = bench_end_to_end(end_to_end_steps, vessel)
        out.update({f"end_to_end_{k}": v for k, v in e2e.items()})
    return out


__all__ = ["bench_apex", "bench_actors", "bench_learner", "bench_end_to_end"]
