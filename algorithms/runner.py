"""The training driver shared by every learner: run directory, metrics, evaluation, checkpoints, resume.

Run directory layout::

    RUN/config.toml          resolved settings: [run], [algo_config], algo = NAME
    RUN/meta.json            versions, host, start time
    RUN/metrics.csv          one row per training iteration (every 1,000 experiences, paper IV-C)
    RUN/checkpoints/latest.pt  the last checkpoint (every K iterations, on Ctrl-C and at the end)
    RUN/checkpoints/best.pt    the policy with the best periodic evaluation so far
    RUN/checkpoints/adopted.pt the first policy whose evaluation reached 95 % of the channel (paper IV-D)
    RUN/final_eval.json      the evaluation of the final policy (and when the policy was first adopted)
    RUN/tb/                  TensorBoard events, when tensorboard is installed

A run killed with SIGKILL loses at most one checkpoint interval: ``--resume`` continues from the last
checkpoint, first truncating metrics.csv to the rows that checkpoint covers (no duplicated or lost rows).
"""

from __future__ import annotations

import collections
import csv
import json
import math
import os
import platform
import shutil
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from algorithms.base import ConfigError, Learner, RunConfig, apply_settings, to_plain
from algorithms.registry import get_learner_class
from channels.errors import NavsimError
from channels.files import describe, kind_hint, read_text, read_toml
from navsim.files import LOCK_NAME, DirectoryLock, atomic_path, atomic_write_text

ADOPTION_FRACTION = 0.95  # paper IV-D: a policy can be adopted once it reaches 95 % of the channel in E10
BASE_COLUMNS = ("iteration", "env_steps", "wall_s", "episodes", "reward_mean_100", "episode_len_mean_100",
                "epsilon", "env_steps_per_s")
#: 2: tensors and plain data only, read with torch.load(weights_only=True) (algorithms.common.checkpoint_codec);
#: 1: pickled numpy / scikit-learn objects (earlier releases), refused: convert with CONVERT_COMMAND
CHECKPOINT_VERSION = 2
CONVERT_COMMAND = "python -m algorithms.convert_checkpoint OLD.pt NEW.pt --trust"


class RunDirectoryError(NavsimError):
    pass


class CheckpointError(NavsimError):
    pass


@dataclass
class EnvFactory:
    """Builds the training environment (picklable, so worker processes can build their own)."""

    channel: str
    scenarios: tuple[str, ...]
    dt: float
    n_vessels: int
    seed: int

    def __call__(self, n_vessels: int | None = None, seed: int | None = None, scenarios=None, **kwargs):
        from navsim.env.batch import BatchChannelEnv

        return BatchChannelEnv(self.channel, list(scenarios or self.scenarios), n_vessels or self.n_vessels,
                               dt=self.dt, seed=self.seed if seed is None else seed, **kwargs)


@dataclass
class ResolvedConfig:
    algo: str
    run: RunConfig
    algo_config: Any

    def to_toml_dict(self) -> dict:
        return {"algo": self.algo, "run": to_plain(self.run), "algo_config": to_plain(self.algo_config)}


def resolve_config(algo: str, *, config_file: str | None = None, settings: dict[str, str] | None = None,
                   overrides: dict[str, Any] | None = None) -> ResolvedConfig:
    """Defaults <- config file ([run], [algo_config]) <- CLI overrides <- --set key=value.

    A ``--set`` key is looked up in the learner's config first, then in the run settings.
    """
    cls = get_learner_class(algo)
    run = RunConfig()
    default_steps = getattr(cls, "default_steps", None)
    if default_steps is not None:
        run = apply_settings(run, {"steps": default_steps})
    algo_cfg = cls.Config()
    if config_file:
        doc = read_toml(config_file, ConfigError, "run configuration file")
        unknown = set(doc) - {"run", "algo_config", "algo"}
        if unknown:
            raise ConfigError(f"{config_file}: unknown table(s) {sorted(unknown)}; use [run] and [algo_config]"
                              f"{kind_hint(doc, 'run configuration')}")
        if "algo" in doc and doc["algo"] != algo:
            raise ConfigError(f"{config_file}: algo = {describe(doc['algo'])} but --algo {algo!r} was given")
        run = _config_table(run, doc, "run", config_file, ConfigError)
        algo_cfg = _config_table(algo_cfg, doc, "algo_config", config_file, ConfigError)
    if overrides:
        run = apply_settings(run, {k: v for k, v in overrides.items() if v is not None})
    run_keys = set(RunConfig.__dataclass_fields__)
    algo_keys = set(type(algo_cfg).__dataclass_fields__)
    for key, value in (settings or {}).items():
        if key in algo_keys:
            algo_cfg = apply_settings(algo_cfg, {key: value})
        elif key in run_keys:
            run = apply_settings(run, {key: value})
        else:
            raise ConfigError(f"unknown setting {key!r} for {algo}; valid: {', '.join(sorted(algo_keys | run_keys))}")
    try:
        _validate_run(run)
    except NavsimError as exc:
        if not config_file:
            raise
        raise type(exc)(f"{exc} (settings from {config_file} and the command line)") from None
    return ResolvedConfig(algo, run, algo_cfg)


def _validate_run(run: RunConfig) -> None:
    from channels.scenarios import get_scenario

    for name in (*run.scenarios, run.eval_scenario):
        get_scenario(name)  # raises ScenarioError listing the known ones
    checks = {"steps": run.steps, "n_vessels": run.n_vessels, "steps_per_iteration": run.steps_per_iteration,
              "eval_every_iterations": run.eval_every_iterations,
              "checkpoint_every_iterations": run.checkpoint_every_iterations}
    for key, value in checks.items():
        if value < 1:
            raise ConfigError(f"setting {key!r} must be >= 1, got {value}")
    if not (0.0 < run.gamma <= 1.0):
        raise ConfigError(f"setting 'gamma' must be in (0, 1], got {run.gamma}")
    if not (run.dt > 0 and run.eval_dt > 0):
        raise ConfigError("settings 'dt' and 'eval_dt' must be positive")


def load_run_config(run_dir: Path) -> ResolvedConfig:
    path = run_dir / "config.toml"
    if not path.is_file():
        raise RunDirectoryError(f"{run_dir} is not a navsim run directory (no config.toml)")
    doc = read_toml(path, RunDirectoryError, "run configuration file")
    unknown = set(doc) - {"run", "algo_config", "algo"}
    if unknown:
        raise RunDirectoryError(f"{path}: unknown table(s) {sorted(unknown)}; a run's config.toml has algo, [run] "
                                f"and [algo_config]{kind_hint(doc, 'run configuration')}")
    algo = doc.get("algo")
    if not isinstance(algo, str):
        problem = "missing" if algo is None else f"must be a learner name, got {describe(algo)}"
        raise RunDirectoryError(f"{path}: algo: {problem}")
    try:
        cls = get_learner_class(algo)
    except NavsimError as exc:
        raise RunDirectoryError(f"{path}: algo: {exc}") from None
    run = _config_table(RunConfig(), doc, "run", path, RunDirectoryError)
    algo_cfg = _config_table(cls.Config(), doc, "algo_config", path, RunDirectoryError)
    return ResolvedConfig(algo, run, algo_cfg)


def _config_table(obj: Any, doc: dict, table: str, path: str | Path, error_cls: type[NavsimError]) -> Any:
    """``obj`` with the settings of ``doc[table]`` applied; a bad table or value raises ``error_cls`` naming the
    file, the table and the key."""
    values = doc.get(table, {})
    if not isinstance(values, dict):
        raise error_cls(f"{path}: {table}: must be a table [{table}], got {describe(values)}")
    try:
        return apply_settings(obj, values)
    except ConfigError as exc:
        raise error_cls(f"{path}: [{table}] {exc}") from None


# ------------------------------------------------------------------ checkpoints
def save_checkpoint(path: Path, learner: Learner, driver_state: dict, resolved: ResolvedConfig) -> None:
    """Write atomically (temporary file + rename), so a crash mid-write never destroys the last checkpoint.

    The payload is encoded to tensors and plain data (:mod:`algorithms.common.checkpoint_codec`), so that
    :func:`load_checkpoint` can read it with ``weights_only=True``; a state that holds anything else is refused.
    """
    from algorithms.common import checkpoint_codec

    payload = {"version": CHECKPOINT_VERSION, "algo": resolved.algo, "learner": learner.state_dict(),
               "driver": driver_state, "config": resolved.to_toml_dict()}
    try:
        checkpoint_codec.save(Path(path), payload)
    except checkpoint_codec.CodecError as exc:
        raise CheckpointError(f"cannot save checkpoint {str(path)!r}: {exc}") from None


def _refused_message(path: Path, exc: Exception) -> str:
    """Why ``torch.load(weights_only=True)`` refused ``path``; torch's own advice (allow-list the global, or load
    with weights_only=False) is deliberately not repeated."""
    import re

    found = re.search(r"GLOBAL ([\w.]+)", str(exc))
    name = found.group(1) if found else None
    if name is None:  # an opcode the restricted unpickler does not accept, or not a pickle at all
        detail = re.search(r"WeightsUnpickler error:\s*([^\n]+)", str(exc))
        return (f"checkpoint {str(path)!r} is corrupt or holds objects other than tensors and plain data"
                f"{f' ({detail.group(1).strip()})' if detail else ''} and was refused; nothing in it was run")
    message = (f"checkpoint {str(path)!r} holds objects other than tensors and plain data ({name}) and was "
               f"refused; nothing in it was run")
    if name and name.split(".")[0] in ("numpy", "sklearn"):
        message += (f". It looks like a checkpoint written by an earlier navsim release (version 1) with unsafe "
                    f"pickling: only if you trust where it came from, convert it once with `{CONVERT_COMMAND}`")
    return message


def load_checkpoint(path: Path) -> dict:
    """A checkpoint's payload, read with ``torch.load(weights_only=True)`` only, so a crafted file cannot run
    code; arrays are decoded back to numpy. Raises CheckpointError on anything but a well-formed version-2
    navsim checkpoint."""
    import pickle

    import torch

    from algorithms.common import checkpoint_codec

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {str(path)!r} does not exist")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:  # weights_only refused a global or an opcode: never retried unsafely
        raise CheckpointError(_refused_message(path, exc)) from None
    except Exception as exc:  # noqa: BLE001 - any other failure means the file is unusable
        raise CheckpointError(f"checkpoint {str(path)!r} is corrupt or unreadable ({type(exc).__name__})") from None
    version = data.get("version") if isinstance(data, dict) else None
    if type(version) is not int:
        raise CheckpointError(f"{str(path)!r} is not a navsim checkpoint (no version)")
    if version == 1:
        raise CheckpointError(f"checkpoint {str(path)!r} was written by an earlier navsim release (version 1) with "
                              f"unsafe pickling and is no longer loaded; only if you trust where it came from, "
                              f"convert it once with `{CONVERT_COMMAND}`")
    if version != CHECKPOINT_VERSION:
        raise CheckpointError(f"checkpoint {str(path)!r} has version {version}; this navsim reads version "
                              f"{CHECKPOINT_VERSION}")
    for key, kind in (("algo", str), ("learner", dict), ("driver", dict), ("config", dict)):
        if not isinstance(data.get(key), kind):
            raise CheckpointError(f"checkpoint {str(path)!r} is malformed: {key!r} is missing or not a {kind.__name__}")
    for key in ("iteration", "env_steps"):
        value = data["driver"].get(key)
        if type(value) is not int or value < 0:
            raise CheckpointError(f"checkpoint {str(path)!r} is malformed: driver {key!r} is {value!r}, not a count")
    try:
        return checkpoint_codec.decode(data)
    except checkpoint_codec.CodecError as exc:
        raise CheckpointError(f"checkpoint {str(path)!r} is malformed: {exc}") from None


def build_learner(resolved: ResolvedConfig) -> Learner:
    from navsim.env.batch import EnvSpec

    cls = get_learner_class(resolved.algo)
    return cls(EnvSpec(), resolved.algo_config, resolved.run.seed, resolved.run)


def load_policy(run_dir: str | Path, checkpoint: str | Path | None = None) -> tuple[Learner, ResolvedConfig]:
    """The learner of a run, restored from its latest (or the given) checkpoint, ready to ``act``."""
    run_dir = Path(run_dir)
    resolved = load_run_config(run_dir)
    path = Path(checkpoint) if checkpoint else run_dir / "checkpoints" / "latest.pt"
    data = load_checkpoint(path)
    if data["algo"] != resolved.algo:
        raise CheckpointError(f"checkpoint {path} is for {data['algo']!r}, the run is {resolved.algo!r}")
    learner = build_learner(resolved)
    try:
        learner.load_state_dict(data["learner"])
    except NavsimError:
        raise
    except Exception as exc:  # noqa: BLE001
        raise CheckpointError(f"checkpoint {path} does not fit this learner ({type(exc).__name__}: {exc})") from None
    return learner, resolved


# ------------------------------------------------------------------ the driver
@dataclass
class TrainResult:
    run_dir: Path
    iterations: int
    env_steps: int
    wall_s: float
    interrupted: bool = False
    last_eval_fraction: float = math.nan
    metrics_path: Path = field(default=Path())


def _metric_columns(learner_cls: type, run: RunConfig) -> list[str]:
    cols = list(BASE_COLUMNS) + [f"eval_fraction_{run.eval_scenario}"]
    for key in learner_cls.diagnostic_keys:
        if key not in cols:
            cols.append(key)
    return cols


def prepare_run_dir(out: Path, *, force: bool) -> None:
    if out.exists() and any(not p.name.startswith(LOCK_NAME) for p in out.iterdir()):
        if not force:
            raise RunDirectoryError(f"run directory {out} exists and is not empty; use --resume {out} to continue "
                                    f"it or --force to overwrite it")
        if not (out / "config.toml").is_file():
            raise RunDirectoryError(f"refusing to --force over {out}: it is not a navsim run directory")
        for entry in out.iterdir():  # everything but the lock this process holds
            if entry.name.startswith(LOCK_NAME):
                continue
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
    out.mkdir(parents=True, exist_ok=True)


def _write_meta(out: Path) -> None:
    import importlib.metadata as md

    versions = {}
    for pkg in ("navsim", "taichi", "torch", "numpy", "gymnasium", "scikit-learn"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = None
    meta = {"versions": versions, "python": platform.python_version(), "host": platform.node(),
            "started_unix": time.time()}
    atomic_write_text(out / "meta.json", json.dumps(meta, indent=2))


def _truncate_metrics(path: Path, last_iteration: int) -> None:
    if not path.exists():
        return
    damaged = "the metrics file is damaged; restore it, or start the run again with --force"
    try:
        rows = list(csv.reader(read_text(path, RunDirectoryError, "metrics file", "CSV").splitlines()))
    except csv.Error as exc:
        raise RunDirectoryError(f"{path}: not readable as CSV ({exc}); {damaged}") from None
    if not rows:
        return
    header, body = rows[0], rows[1:]
    if header[:1] != ["iteration"]:
        raise RunDirectoryError(f"{path}: line 1: the header does not start with 'iteration'; {damaged}")
    keep = []
    for line, r in enumerate(body, start=2):
        if not r or (line == len(body) + 1 and len(r) != len(header)):  # empty, or a row a kill cut short
            continue
        try:
            iteration = int(r[0])
        except ValueError:
            raise RunDirectoryError(f"{path}: line {line}: iteration {r[0][:20]!r} is not an integer; "
                                    f"{damaged}") from None
        if iteration <= last_iteration:
            keep.append(r)
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(keep)


def _tensorboard(out: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except Exception:  # noqa: BLE001 - tensorboard is optional
        return None
    return SummaryWriter(str(out / "tb"))


def _progress(total: int, initial: int):
    if os.environ.get("CI") or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", unit_scale=True, dynamic_ncols=True)


_EVAL_ENVS: dict[tuple, Any] = {}  # one full-channel evaluation batch per (channel, scenario, dt), reused


def evaluate_fraction(learner: Learner, run: RunConfig) -> float:
    """Greedy policy, full channel, the run's eval scenario (E10), dt = 0.1 s: the fraction reached (Fig. 15)."""
    from navsim.evaluation import evaluate_policy, evaluation_env

    key = (run.channel, run.eval_scenario, run.eval_dt, run.seed)
    if key not in _EVAL_ENVS:
        _EVAL_ENVS[key] = evaluation_env(run.channel, [run.eval_scenario], dt=run.eval_dt, record=False, seed=run.seed)
    result = evaluate_policy(lambda obs: learner.act(obs, explore=False), run.channel, [run.eval_scenario],
                             dt=run.eval_dt, record=False, seed=run.seed, env=_EVAL_ENVS[key])
    return float(result.summaries[0].fraction_reached)


def train(resolved: ResolvedConfig, out: str | Path, *, force: bool = False, resume: bool = False,
          quiet: bool = False, stop_after_iterations: int | None = None) -> TrainResult:
    """Train ``resolved.algo`` into run directory ``out`` (or continue it with ``resume=True``).

    One writer per run directory: a second ``train`` on a directory that a live process holds raises
    :class:`navsim.files.DirectoryLockedError`. ``stop_after_iterations`` stops (with a checkpoint) after
    that many iterations in this call: used by tests to interrupt a run deterministically.
    """
    out = Path(out)
    if resume and not (out / "config.toml").is_file():
        raise RunDirectoryError(f"{out} is not a navsim run directory (no config.toml); nothing to resume")
    with DirectoryLock(out, what="run directory"):
        return _train_locked(resolved, out, force=force, resume=resume, quiet=quiet,
                             stop_after_iterations=stop_after_iterations)


def _train_locked(resolved: ResolvedConfig, out: Path, *, force: bool, resume: bool, quiet: bool,
                  stop_after_iterations: int | None) -> TrainResult:
    cls = get_learner_class(resolved.algo)
    metrics_path = out / "metrics.csv"
    ckpt_path = out / "checkpoints" / "latest.pt"
    learner = build_learner(resolved)
    driver: dict[str, Any] = {"iteration": 0, "env_steps": 0, "wall_s": 0.0, "episodes": 0, "returns": [],
                              "lengths": [], "last_eval": math.nan}
    if resume:
        data = load_checkpoint(ckpt_path)
        if data["algo"] != resolved.algo:
            raise CheckpointError(f"{ckpt_path} is for {data['algo']!r}, not {resolved.algo!r}")
        try:
            learner.load_state_dict(data["learner"])
        except NavsimError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise CheckpointError(f"checkpoint {ckpt_path} does not fit this learner ({type(exc).__name__}: {exc})") \
                from None
        driver.update(data["driver"])
        _truncate_metrics(metrics_path, int(driver["iteration"]))
    else:
        prepare_run_dir(out, force=force)
        import tomli_w

        atomic_write_text(out / "config.toml", tomli_w.dumps(resolved.to_toml_dict()))
        _write_meta(out)
    run = resolved.run
    columns = _metric_columns(cls, run)
    new_file = not metrics_path.exists()
    fh = metrics_path.open("a", newline="")
    writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore", restval="")
    if new_file:
        writer.writeheader()
        fh.flush()
    returns = collections.deque(driver["returns"], maxlen=100)
    lengths = collections.deque(driver["lengths"], maxlen=100)
    tb = _tensorboard(out)
    bar = None if quiet else _progress(run.steps, int(driver["env_steps"]))
    factory = EnvFactory(run.channel, tuple(run.scenarios), run.dt, run.n_vessels, run.seed)
    interrupted = False
    iterations_this_call = 0

    def snapshot() -> dict:
        return {**driver, "returns": list(returns), "lengths": list(lengths)}

    previous_sigterm = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    start = time.perf_counter() - float(driver["wall_s"])
    try:
        learner.setup(factory)
        while driver["env_steps"] < run.steps:
            steps_before = driver["env_steps"]
            t_iter = time.perf_counter()
            result = learner.run_iteration()
            driver["iteration"] += 1
            driver["env_steps"] = int(result.env_steps)
            driver["episodes"] += len(result.episode_returns)
            returns.extend(result.episode_returns)
            lengths.extend(result.episode_lengths)
            driver["wall_s"] = time.perf_counter() - start
            row = {"iteration": driver["iteration"], "env_steps": driver["env_steps"],
                   "wall_s": round(driver["wall_s"], 3), "episodes": driver["episodes"],
                   "reward_mean_100": float(np.mean(returns)) if returns else math.nan,
                   "episode_len_mean_100": float(np.mean(lengths)) if lengths else math.nan,
                   "epsilon": result.diagnostics.get("epsilon", math.nan),
                   "env_steps_per_s": (driver["env_steps"] - steps_before) / max(time.perf_counter() - t_iter, 1e-9)}
            row.update(result.diagnostics)
            eval_key = f"eval_fraction_{run.eval_scenario}"
            if driver["iteration"] % run.eval_every_iterations == 0:
                driver["last_eval"] = evaluate_fraction(learner, run)
                row[eval_key] = driver["last_eval"]
                if driver["last_eval"] > driver.get("best_eval", -1.0):
                    # the best greedy policy so far, and the first that meets the adoption criterion (IV-D)
                    driver["best_eval"] = driver["last_eval"]
                    save_checkpoint(out / "checkpoints" / "best.pt", learner, snapshot(), resolved)
                if driver["last_eval"] >= ADOPTION_FRACTION and "adopted_at_env_steps" not in driver:
                    driver["adopted_at_env_steps"] = driver["env_steps"]
                    driver["adopted_at_wall_s"] = driver["wall_s"]
                    save_checkpoint(out / "checkpoints" / "adopted.pt", learner, snapshot(), resolved)
            writer.writerow(row)
            fh.flush()
            if tb is not None:
                for key, value in row.items():
                    if isinstance(value, (int, float)) and key != "iteration" and not math.isnan(float(value)):
                        tb.add_scalar(key, value, driver["env_steps"])
            if bar is not None:
                bar.update(driver["env_steps"] - bar.n)
                bar.set_postfix(sps=f"{row['env_steps_per_s']:.0f}", R100=f"{row['reward_mean_100']:.2f}",
                                evalE10=f"{driver['last_eval']:.2f}")
            iterations_this_call += 1
            if driver["iteration"] % run.checkpoint_every_iterations == 0:
                save_checkpoint(ckpt_path, learner, snapshot(), resolved)
            if stop_after_iterations is not None and iterations_this_call >= stop_after_iterations:
                interrupted = True
                break
    except KeyboardInterrupt:
        interrupted = True
    except NavsimError:
        # a learner failure (e.g. a lost Ray replay shard): leave a checkpoint to resume from, then report it
        fh.close()
        save_checkpoint(ckpt_path, learner, snapshot(), resolved)
        learner.close()
        raise
    finally:
        signal.signal(signal.SIGTERM, previous_sigterm)
        fh.close()
        if bar is not None:
            bar.close()
        if tb is not None:
            tb.close()
    save_checkpoint(ckpt_path, learner, snapshot(), resolved)
    if not interrupted:
        # the greedy policy at the end of the run, whatever the evaluation period (Fig. 15's last point)
        final = {"iteration": driver["iteration"], "env_steps": driver["env_steps"], "wall_s": driver["wall_s"],
                 f"eval_fraction_{run.eval_scenario}": evaluate_fraction(learner, run),
                 "best_eval_fraction": driver.get("best_eval"),
                 "adopted_at_env_steps": driver.get("adopted_at_env_steps"),
                 "adopted_at_wall_s": driver.get("adopted_at_wall_s")}
        driver["last_eval"] = final[f"eval_fraction_{run.eval_scenario}"]
        atomic_write_text(out / "final_eval.json", json.dumps(final, indent=2))
    learner.close()
    return TrainResult(out, int(driver["iteration"]), int(driver["env_steps"]), float(driver["wall_s"]),
                       interrupted, float(driver["last_eval"]), metrics_path)
