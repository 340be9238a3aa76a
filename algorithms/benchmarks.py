"""``navsim bench all``: every throughput figure of the performance targets, measured in one run, with the machine.

Figures (one batch size each, the targets' sizes): the physics kernel at N = 16,384 (the paper's model and the
restricted-water one, against the float64 numpy reference), the batched environment at N = 4,096, one
Gymnasium environment, the Ape-X learner (updates/s at batch 128) and its actors, a fast-time campaign (the
Table 3 example, 14 conditions x ``campaign_runs_per_case`` runs, the LOS autopilot with its default gains,
restricted water, the campaign file's step) and, with ``main_job``, the README's main job (Ape-X, 6e6
experiences, then the eight paper scenarios at dt 0.1 s). Benchmarks print figures; no test times anything.
"""

from __future__ import annotations

import dataclasses
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["bench_all", "bench_campaign", "bench_main_job", "machine_description"]

#: the campaign the target names (paper Table 3 x randomised runs)
CAMPAIGN_EXAMPLE = Path(__file__).resolve().parents[1] / "channels" / "data" / "campaigns" / "campaign_example.toml"
#: the README main job's evaluation: the eight paper scenarios
MAIN_JOB_SCENARIOS = ("E08", "E10", "E04", "E05", "E06", "F04", "F05", "F08")


def machine_description() -> dict[str, Any]:
    """CPU model, cores this process may use, memory, OS and the versions that set the figures."""
    import numpy
    import taichi
    import torch

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    memory_gib = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                memory_gib = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"cpu": cpu, "cores": cores, "memory_gib": memory_gib, "os": platform.platform(),
            "python": platform.python_version(), "numpy": numpy.__version__, "torch": torch.__version__,
            "taichi": ".".join(map(str, taichi.__version__)), "date": time.strftime("%Y-%m-%d %H:%M:%S %Z")}


def bench_campaign(runs_per_case: int = 100, vessel: str = "suezmax") -> dict[str, Any]:
    """Transits/min of the Table 3 example campaign (simulation alone, and with statistics and files)."""
    from algorithms.autopilot import Autopilot, AutopilotConfig
    from channels.campaign import load_campaign
    from navsim.campaign.run import run_campaign
    from navsim.env.batch import LearnerEnvInfo

    spec = dataclasses.replace(load_campaign(CAMPAIGN_EXAMPLE).with_vessels_per_case(runs_per_case), vessel=vessel)
    pilot = Autopilot(LearnerEnvInfo(), AutopilotConfig(), 0)
    with tempfile.TemporaryDirectory() as out:
        result = run_campaign(spec, lambda obs: pilot.act(obs, explore=False), channel="porto-sudeste",
                              out_dir=out, reset_policy=pilot.reset_state, show_progress=False, report=None)
    n = len(result.rows)
    return {"transits": n, "dt_s": spec.dt_s, "simulation_s": result.sim_wall_s, "total_s": result.wall_s,
            "transits_per_min_simulation": 60.0 * n / result.sim_wall_s,
            "transits_per_min_total": 60.0 * n / result.wall_s}


def bench_main_job(out_dir: str | None = None, seed: int = 0) -> dict[str, Any]:
    """The README's main job: ``navsim train --algo apex-dqn`` (6e6 experiences), then its eight scenarios."""
    from algorithms.runner import load_policy, resolve_config, train
    from navsim.evaluation import evaluate_policy

    resolved = resolve_config("apex-dqn", overrides={"seed": seed})
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = out_dir or f"{tmp}/run"
        t0 = time.perf_counter()
        train(resolved, run_dir, quiet=True)
        train_s = time.perf_counter() - t0
        learner, run = load_policy(run_dir)
        result = evaluate_policy(lambda obs: learner.act(obs), run.run.channel, list(MAIN_JOB_SCENARIOS),
                                 vessel=run.run.vessel)
    reached = {s.scenario: s.fraction_reached for s in result.summaries}
    return {"seed": seed, "train_s": train_s, "experiences": resolved.run.steps, "fraction_reached": reached,
            "completes_all_8": all(v >= 1.0 for v in reached.values())}


def bench_all(*, seconds: float = 2.0, campaign_runs_per_case: int = 100, main_job: bool = False,
              vessel: str = "suezmax", arch: str | None = None) -> dict[str, Any]:
    """Every figure, measured one after another in this process (run it on a quiet machine)."""
    from algorithms.apex.bench import bench_actors, bench_learner
    from algorithms.apex.config import ApexConfig
    from navsim.bench import bench_env, bench_gym_env, bench_physics

    physics = bench_physics([16384], arch=arch, min_time_s=seconds, vessel=vessel)[0]
    env = bench_env([4096], arch=arch, min_time_s=seconds, vessel=vessel)[0]
    config = ApexConfig()
    out: dict[str, Any] = {
        "machine": machine_description(), "vessel": vessel, "arch": arch or "cpu",
        "physics_16384": {"paper_transitions_per_s": physics.taichi_transitions_per_s,
                          "restricted_transitions_per_s": physics.restricted_transitions_per_s,
                          "numpy_reference_transitions_per_s": physics.numpy_transitions_per_s},
        "env_4096_transitions_per_s": env.transitions_per_s,
        "gym_env_steps_per_s": bench_gym_env(min_time_s=seconds, vessel=vessel),
        "apex_learner_updates_per_s": bench_learner(seconds=seconds, config=config),
        "apex_actor_experiences_per_s": bench_actors(seconds=seconds, config=config, vessel=vessel),
        "campaign": bench_campaign(campaign_runs_per_case, vessel),
    }
    if main_job:
        out["main_job"] = bench_main_job()
    return out
