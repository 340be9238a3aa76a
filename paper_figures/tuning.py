"""The tuning protocol: settings that depart from the paper are chosen on the *training* scenarios only.

Each learner of the comparison gets the same small sweep: :func:`sweep` lists its candidate settings, the first
being the paper's (or its implementation's) default, the others a published alternative, none drawn from a test
scenario. Every candidate trains one run per held-out seed of :func:`tuning_seeds` (never a seed of the profile's
runs) on the profile's budget and settings, and is scored by the mean over those seeds of its final greedy
full-channel fraction over the training scenarios E04/E08/F04/F08 (``select_fraction`` of ``final_eval.json``,
the selection evaluation of :mod:`algorithms.trainer`). The highest score wins; a tie keeps the earlier
candidate, so the paper's default stands unless another does strictly better. E10 and the Table 4 scenarios are
never read: they stay test-only.

The sweep's runs, per-seed scores and choice are written to the profile's record (:func:`record_path`, committed
with the figures), and the profile's runs take the chosen settings from it (:func:`chosen_settings`). Without a
record every learner keeps its first candidate.

``navsim figures --profile NAME --tune`` trains the sweep (resumable like every run) and writes the record.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from channels.errors import NavsimError
from navsim.files import atomic_write_text

#: the session profile's sweep (15 Dec, one held-out seed), kept so that its committed record still reads; its
#: replay ratio 4 had first been chosen on E10, a test scenario (issue 31)
SESSION_SWEEPS: dict[str, tuple[dict[str, str], ...]] = {
    "apex-dqn": ({"replay_ratio": "1"}, {"replay_ratio": "4"}),
    "ppo": ({"update_epochs": "10"}, {"update_epochs": "3"}),
}
SESSION_SEEDS = (100,)
#: every other profile's sweep: for each learner its implementation's default and one published alternative
SWEEPS: dict[str, tuple[dict[str, str], ...]] = {
    # trained samples per collected experience: RLlib's Ape-X training intensity 1 (the paper ran RLlib) against
    # DQN's (Mnih et al. 2015): a minibatch of 32 every 4 steps, 8 samples per experience
    "apex-dqn": ({"replay_ratio": "1"}, {"replay_ratio": "8"}),
    # epochs per rollout: the PPO paper's Table 3 (10) against its Atari setting, Table 5 (3)
    "ppo": ({"update_epochs": "10"}, {"update_epochs": "3"}),
}
#: the held-out seeds of every tuning run (issue 31: at least 2 per candidate)
TUNING_SEEDS = (100, 101)
SCORE_KEY = "select_fraction"
RECORD_DIR = Path(__file__).resolve().parent


def sweep(profile_name: str) -> dict[str, tuple[dict[str, str], ...]]:
    return SESSION_SWEEPS if profile_name == "session" else SWEEPS


def tuning_seeds(profile_name: str) -> tuple[int, ...]:
    return SESSION_SEEDS if profile_name == "session" else TUNING_SEEDS


def record_path(profile_name: str) -> Path:
    """``paper_figures/tuning_record.json`` for the session profile (its name when it was the only one),
    ``paper_figures/tuning_record_<profile>.json`` for the others."""
    return RECORD_DIR / ("tuning_record.json" if profile_name == "session" else f"tuning_record_{profile_name}.json")


class TuningError(NavsimError):
    """A tuning record that cannot be read or does not match the sweep."""


def read_record(path: Path) -> dict[str, Any] | None:
    """The committed tuning record, or None when there is none."""
    if not Path(path).is_file():
        return None
    try:
        record = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TuningError(f"{path}: not a readable tuning record ({exc}); delete it to tune again") from None
    if not isinstance(record, dict) or not isinstance(record.get("learners"), dict):
        raise TuningError(f"{path}: not a tuning record (no 'learners' table); delete it to tune again")
    return record


def chosen_settings(algo: str, profile_name: str, path: Path | None = None) -> dict[str, str]:
    """The settings the profile's record chose for ``algo``; its first candidate when there is no record (or
    none for it). ``path``: another record file (tests)."""
    candidates = sweep(profile_name).get(algo)
    if candidates is None:
        return {}
    path = record_path(profile_name) if path is None else path
    record = read_record(path)
    entry = (record or {}).get("learners", {}).get(algo)
    if entry is None:
        return dict(candidates[0])
    chosen = entry.get("chosen")
    if chosen not in [dict(c) for c in candidates]:
        raise TuningError(f"{path}: the choice {chosen!r} for {algo} is not a candidate of the sweep "
                          f"{list(candidates)}; tune again (navsim figures --profile {profile_name} --tune)")
    return dict(chosen)


def choose(candidates: list[dict[str, Any]]) -> int:
    """Index of the winning candidate: the highest score, the earliest of equal scores; a NaN never wins."""
    best, best_score = 0, -math.inf
    for k, candidate in enumerate(candidates):
        score = float(candidate["score"])
        if math.isfinite(score) and score > best_score:
            best, best_score = k, score
    return best


def _shown(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it (the record is committed)."""
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return Path(path).as_posix()


def tuning_runs_dir(runs_dir: Path) -> Path:
    return Path(runs_dir) / "tuning"


def run_sweep(profile: Any, runs_dir: Path, log: Callable[[str], None] = print,
              record_path_: Path | None = None) -> dict[str, Any]:
    """Train every candidate of the profile's sweep for its learners (each seed of :func:`tuning_seeds`, the
    profile's budget and settings), score each on the training scenarios and write the record."""
    from algorithms.run_dir import is_finished
    from algorithms.runner import load_run_config, resolve_config, train

    seeds = tuning_seeds(profile.name)
    learners: dict[str, Any] = {}
    for algo, candidates in sweep(profile.name).items():
        if algo not in profile.algo_names:
            continue
        plan = profile.plan_for(algo)
        base = {k: v for k, v in profile.settings_for(plan).items() if k not in candidates[0]}
        rows = []
        for k, candidate in enumerate(candidates):
            runs, scores, steps, walls = [], [], [], []
            for seed in seeds:
                out = tuning_runs_dir(runs_dir) / (f"{algo}-c{k}" if len(seeds) == 1 else f"{algo}-c{k}-s{seed}")
                if not is_finished(out, plan.budget()):
                    resume = (out / "checkpoints" / "latest.pt").is_file() and (out / "config.toml").is_file()
                    log(f"tuning {algo} candidate {k} {candidate} seed {seed}: training {out}")
                    resolved = load_run_config(out) if resume else resolve_config(
                        algo, settings={**base, **candidate}, overrides={"steps": plan.budget(), "seed": seed})
                    result = train(resolved, out, resume=resume, force=not resume, quiet=True,
                                   command=f"navsim figures --profile {profile.name} --tune")
                    if result.interrupted:
                        raise KeyboardInterrupt(str(out))
                final = json.loads((out / "final_eval.json").read_text(encoding="utf-8"))
                runs.append(_shown(out))
                scores.append(float(final.get(SCORE_KEY, math.nan)))
                steps.append(final.get("env_steps"))
                walls.append(final.get("wall_s"))
            score = float(sum(scores) / len(scores))
            rows.append({"settings": candidate, "runs": runs, "seeds": list(seeds), "scores": scores,
                         "score": score, "env_steps": steps, "wall_s": walls})
            log(f"  {algo} {candidate}: {SCORE_KEY} {', '.join(f'{v:.3f}' for v in scores)} (mean {score:.3f})")
        winner = choose(rows)
        learners[algo] = {"candidates": rows, "chosen": rows[winner]["settings"], "budget": plan.budget()}
    record = {"written": time.strftime("%Y-%m-%d %H:%M"), "profile": profile.name, "seeds": list(seeds),
              "score": f"{SCORE_KEY}: final greedy full-channel fraction over the training scenarios, mean over "
                       f"the {len(seeds)} held-out seed(s)",
              "rule": "highest score; a tie keeps the earlier candidate (the paper's default first)",
              "learners": learners}
    path = record_path(profile.name) if record_path_ is None else record_path_
    atomic_write_text(path, json.dumps(record, indent=2) + "\n")
    log(f"tuning record: {path}")
    return record
