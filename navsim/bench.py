"""Benchmarks that print figures (never timed tests): physics transitions per second.

One transition = one vessel advanced by one 10 s control interval at dt = 2 s (5 RK4 substeps), with the
full model: a spatially varying current grid sampled at every RK4 stage, wind, shallow water (19 m).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from navsim.env.spec import APPROACH_SPEED_MPS, RUDDER_LEVELS
from navsim.fields.grid import FieldGrid, FieldSet
from navsim.physics import reference
from navsim.physics.simulator import BatchSimulator
from navsim.timing import TRAIN_DT_S

DEFAULT_SIZES = (1, 64, 1024, 16384, 65536)


@dataclass
class PhysicsBenchRow:
    n: int
    taichi_transitions_per_s: float
    numpy_transitions_per_s: float
    ratio: float


def _bench_fields(seed: int = 0) -> FieldSet:
    rng = np.random.default_rng(seed)
    current = FieldGrid(-5000.0, -5000.0, 50.0, 50.0, rng.normal(0.0, 0.3, (201, 201, 2)), name="current")
    return FieldSet([current, FieldGrid.uniform(0.0, -10.3, name="wind-N-20kn")])


def _start_state(n: int, rng: np.random.Generator) -> np.ndarray:
    s = np.zeros((n, 7))
    s[:, 0] = rng.uniform(-2000, 2000, n)
    s[:, 1] = rng.uniform(-2000, 2000, n)
    s[:, 2] = rng.uniform(-np.pi, np.pi, n)
    s[:, 3] = APPROACH_SPEED_MPS
    return s


def _timed(fn, min_time_s: float) -> float:
    """Seconds per call of ``fn``, repeating until ``min_time_s`` has passed (at least twice)."""
    fn()  # warm-up (compilation, caches)
    calls, start = 0, time.perf_counter()
    while True:
        fn()
        calls += 1
        elapsed = time.perf_counter() - start
        if calls >= 2 and elapsed >= min_time_s:
            return elapsed / calls


def bench_physics(sizes=DEFAULT_SIZES, *, arch: str | None = None, min_time_s: float = 1.0,
                  numpy_max_n: int | None = None) -> list[PhysicsBenchRow]:
    """Taichi kernel against the vectorised numpy reference, measured in the same run."""
    from navsim.runtime import ti

    fields = _bench_fields()
    rng = np.random.default_rng(1)
    rows = []
    for n in sizes:
        sim = BatchSimulator(n, "suezmax", depth_m=19.0, fields=fields, dt=TRAIN_DT_S, arch=arch)
        s0 = _start_state(n, rng)
        sim.set_state(s0)
        sim.set_rudder_levels(rng.choice(RUDDER_LEVELS, n))
        sim.set_field_ids(np.zeros(n, np.int32), np.ones(n, np.int32))

        def run_taichi(sim=sim):
            sim.step()
            ti.sync()

        t_taichi = _timed(run_taichi, min_time_s)
        numpy_rate = float("nan")
        if numpy_max_n is None or n <= numpy_max_n:
            cmd = sim.command_numpy().astype(np.float64)
            ids0, ids1 = np.zeros(n, np.int64), np.ones(n, np.int64)

            def run_numpy(s0=s0, cmd=cmd, ids0=ids0, ids1=ids1, sim=sim):
                reference.advance(s0, cmd[:, 0], cmd[:, 1], sim.params_f64, fields, ids0, ids1, sim.h, sim.n_substeps)

            numpy_rate = n / _timed(run_numpy, min_time_s)
        taichi_rate = n / t_taichi
        rows.append(PhysicsBenchRow(n, taichi_rate, numpy_rate, taichi_rate / numpy_rate))
    return rows


@dataclass
class EnvBenchRow:
    n: int
    transitions_per_s: float


def bench_env(sizes=(1, 256, 4096, 16384), *, arch: str | None = None, min_time_s: float = 1.0,
              channel: str = "porto-sudeste", scenarios=("E04", "E08", "F04", "F08")) -> list[EnvBenchRow]:
    """Environment transitions/s: physics, observations, rewards, geometry and auto-reset included."""
    from navsim.env.batch import BatchChannelEnv

    rows = []
    for n in sizes:
        env = BatchChannelEnv(channel, list(scenarios), n_vessels=n, arch=arch, seed=0)
        env.reset(seed=0)
        actions = np.random.default_rng(0).integers(0, 5, size=(64, n))
        counter = [0]

        def run(env=env, actions=actions, counter=counter):
            env.step(actions[counter[0] % 64])
            counter[0] += 1

        rows.append(EnvBenchRow(n, n / _timed(run, min_time_s)))
    return rows


def bench_gym_env(*, min_time_s: float = 1.0) -> float:
    """Steps/s of the single-vessel Gymnasium env (random actions, auto-reset by the caller)."""
    from navsim.env.gym_env import ChannelEnv

    env = ChannelEnv()
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def run():
        _, _, terminated, truncated, _ = env.step(int(rng.integers(0, 5)))
        if terminated or truncated:
            env.reset()

    return 1.0 / _timed(run, min_time_s)
