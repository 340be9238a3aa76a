"""Benchmarks that print figures (never timed tests): physics transitions per second.

One transition = one vessel advanced by one 10 s control interval at dt = 2 s (5 RK4 substeps), with the
full model: a spatially varying current grid sampled at every RK4 stage, wind, shallow water (19 m). Every
benchmark takes ``vessel`` (a built-in name or a vessel TOML file; default the paper's suezmax) and its rows
record the ship's name.
"""

from __future__ import annotations

import math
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
    """Transitions/s of the paper's model (Taichi and numpy) and of the restricted-water model (all terms on, in
    a dredged trench), measured in the same run; ``restricted_fraction`` = restricted / paper (Taichi)."""

    n: int
    taichi_transitions_per_s: float
    numpy_transitions_per_s: float
    ratio: float
    restricted_transitions_per_s: float = float("nan")
    restricted_fraction: float = float("nan")
    vessel: str = "suezmax"


def _bench_fields(seed: int = 0) -> FieldSet:
    rng = np.random.default_rng(seed)
    current = FieldGrid(-5000.0, -5000.0, 50.0, 50.0, rng.normal(0.0, 0.3, (201, 201, 2)), name="current")
    return FieldSet([current, FieldGrid.uniform(0.0, -10.3, name="wind-N-20kn")])


def _bench_trench() -> FieldSet:
    """A 206 m wide, 19 m deep trench along north with 1:5 banks to an 11 m overbank (Porto Sudeste's section)."""
    xs = np.arange(-1500.0, 1500.1, 25.0)
    ys = np.arange(-5000.0, 5000.1, 25.0)
    beyond = np.abs(xs) - 103.0
    depth = np.where(beyond <= 0, 19.0, np.maximum(11.0, 19.0 - beyond / 5.0))
    values = np.zeros((len(ys), len(xs), 2))
    values[:, :, 0] = depth[None, :]
    return FieldSet([FieldGrid(xs[0], ys[0], 25.0, 25.0, values, name="trench")])


def _start_state(n: int, rng: np.random.Generator) -> np.ndarray:
    s = np.zeros((n, 7))
    s[:, 0] = rng.uniform(-2000, 2000, n)
    s[:, 1] = rng.uniform(-2000, 2000, n)
    s[:, 2] = rng.uniform(-np.pi, np.pi, n)
    s[:, 3] = APPROACH_SPEED_MPS
    return s


#: alternated measurements of the paper's and the restricted-water model per batch size (best of each)
BENCH_REPEATS = 3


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
                  numpy_max_n: int | None = None, vessel: str = "suezmax") -> list[PhysicsBenchRow]:
    """Taichi kernel against the vectorised numpy reference, measured in the same run, for ``vessel``."""
    from navsim.physics.confined import PAPER_TERMS, RESTRICTED_TERMS
    from navsim.runtime import ti
    from navsim.vessels import load_vessel

    ship = load_vessel(vessel)

    fields = _bench_fields()
    trench = _bench_trench()
    rng = np.random.default_rng(1)
    rows = []
    for n in sizes:
        sim = BatchSimulator(n, ship, depth_m=19.0, fields=fields, dt=TRAIN_DT_S, arch=arch, terms=PAPER_TERMS)
        s0 = _start_state(n, rng)
        levels = rng.choice(RUDDER_LEVELS, n)
        sim.set_state(s0)
        sim.set_rudder_levels(levels)
        sim.set_field_ids(np.zeros(n, np.int32), np.ones(n, np.int32))
        confined = BatchSimulator(n, ship, depth_m=19.0, fields=fields, dt=TRAIN_DT_S, arch=arch,
                                  terms=RESTRICTED_TERMS, bathymetry=trench)
        s1 = s0.copy()
        s1[:, 0] = rng.uniform(-60.0, 60.0, n)  # in the trench, headings as drawn
        confined.set_state(s1)
        confined.set_rudder_levels(levels)
        confined.set_field_ids(np.zeros(n, np.int32), np.ones(n, np.int32))

        def run_taichi(sim=sim):
            sim.step()
            ti.sync()

        def run_restricted(sim=confined):
            sim.step()
            ti.sync()

        # alternated, best of three each: the two models see the same machine load (a shared machine is noisy)
        t_taichi, t_restricted = math.inf, math.inf
        for _ in range(BENCH_REPEATS):
            t_taichi = min(t_taichi, _timed(run_taichi, min_time_s))
            t_restricted = min(t_restricted, _timed(run_restricted, min_time_s))
        restricted_rate = n / t_restricted
        numpy_rate = float("nan")
        if numpy_max_n is None or n <= numpy_max_n:
            cmd = sim.command_numpy().astype(np.float64)
            ids0, ids1 = np.zeros(n, np.int64), np.ones(n, np.int64)

            def run_numpy(s0=s0, cmd=cmd, ids0=ids0, ids1=ids1, sim=sim):
                reference.advance(s0, cmd[:, 0], cmd[:, 1], sim.params_f64, fields, ids0, ids1, sim.h, sim.n_substeps)

            numpy_rate = n / _timed(run_numpy, min_time_s)
        taichi_rate = n / t_taichi
        rows.append(PhysicsBenchRow(n, taichi_rate, numpy_rate, taichi_rate / numpy_rate, restricted_rate,
                                    restricted_rate / taichi_rate, ship.name))
    return rows


@dataclass
class EnvBenchRow:
    n: int
    transitions_per_s: float
    vessel: str = "suezmax"


def _env_transitions_per_s(env, n: int, min_time_s: float) -> float:
    """Transitions/s of ``env`` stepping 64 pre-drawn random action rows in turn (from a reset)."""
    from navsim.env.spec import N_ACTIONS

    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, N_ACTIONS, size=(64, n))
    counter = [0]

    def run() -> None:
        env.step(actions[counter[0] % 64])
        counter[0] += 1

    return n / _timed(run, min_time_s)


def bench_env(sizes=(1, 256, 4096, 16384), *, arch: str | None = None, min_time_s: float = 1.0,
              channel: str = "porto-sudeste", scenarios=("E04", "E08", "F04", "F08"),
              vessel: str = "suezmax") -> list[EnvBenchRow]:
    """Environment transitions/s: physics, observations, rewards, geometry and auto-reset included."""
    from navsim.env.batch import BatchChannelEnv
    from navsim.vessels import load_vessel

    ship = load_vessel(vessel)
    rows = []
    for n in sizes:
        env = BatchChannelEnv(channel, list(scenarios), n_vessels=n, vessel=ship, arch=arch, seed=0)
        rows.append(EnvBenchRow(n, _env_transitions_per_s(env, n, min_time_s), ship.name))
    return rows


def channel_variants(base: str = "porto-sudeste", count: int = 256) -> list:
    """``count`` distinct copies of a built-in channel for mixed-channel benchmarks, by a deterministic rule:
    variant j is mirrored east-west if bit 0 of j is set, turned by 180 degrees if bit 1 is, and shifted by
    20 km steps (east by (j >> 2) % 8, north by j >> 5); its tidal-current directions turn with it."""
    import dataclasses

    from channels.loader import load_channel

    ch = load_channel(base)

    def turn(spec, fn):
        if isinstance(spec, (int, float)):
            return fn(float(spec))
        return tuple((st, fn(float(d))) for st, d in spec)

    out = []
    for j in range(count):
        mirror, rotate = bool(j & 1), bool(j & 2)
        sx, sy = np.array([-1.0 if mirror else 1.0, 1.0]) * (-1.0 if rotate else 1.0)
        shift = np.array([20000.0 * ((j >> 2) % 8), 20000.0 * (j >> 5)])

        def move(p, sx=sx, sy=sy, shift=shift):
            return np.asarray(p, dtype=np.float64) * np.array([sx, sy]) + shift

        def deg(d, mirror=mirror, rotate=rotate):
            d = (360.0 - d) % 360.0 if mirror else d
            return (d + 180.0) % 360.0 if rotate else d

        left, right = move(ch.left_margin), move(ch.right_margin)
        if mirror:  # a reflection swaps the sides
            left, right = right, left
        tc = ch.tidal_current
        if tc is not None:
            tc = dataclasses.replace(tc, flood_towards_deg=turn(tc.flood_towards_deg, deg),
                                     ebb_towards_deg=turn(tc.ebb_towards_deg, deg))
        out.append(dataclasses.replace(ch, name=f"{ch.name}-v{j}", centerline=move(ch.centerline), left_margin=left,
                                       right_margin=right, frame=None, tidal_current=tc, path=None))
    return out


@dataclass
class MixedEnvBenchRow:
    n: int
    n_channels: int
    transitions_per_s: float


def bench_env_mixed(n: int = 4096, n_channels: int = 256, *, arch: str | None = None, min_time_s: float = 2.0,
                    base: str = "porto-sudeste", scenarios=("E04", "E08", "F04", "F08"),
                    channels: list | None = None, vessel: str = "suezmax") -> list[MixedEnvBenchRow]:
    """Environment transitions/s of N vessels in one channel against N vessels spread over ``n_channels``
    channels (vessel i in channel i % n_channels; default: :func:`channel_variants` of ``base``), the same
    scenarios and actions, measured in the same run."""
    from navsim.env.batch import BatchChannelEnv

    many = channels if channels is not None else channel_variants(base, n_channels)
    rows = []
    for chans in (many[:1], many):
        env = BatchChannelEnv(list(chans), list(scenarios), n_vessels=n, vessel=vessel, arch=arch, seed=0)
        rows.append(MixedEnvBenchRow(n, len(chans), _env_transitions_per_s(env, n, min_time_s)))
        del env
    return rows


def bench_gym_env(*, min_time_s: float = 1.0, vessel: str = "suezmax") -> float:
    """Steps/s of the single-vessel Gymnasium env (random actions, auto-reset by the caller)."""
    from navsim.env.gym_env import ChannelEnv

    env = ChannelEnv(vessel=vessel)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def run():
        _, _, terminated, truncated, _ = env.step(int(rng.integers(0, 5)))
        if terminated or truncated:
            env.reset()

    return 1.0 / _timed(run, min_time_s)
