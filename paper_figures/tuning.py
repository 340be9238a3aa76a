"""The tuning protocol: settings that depart from the paper are chosen on the *training* scenarios only.

Each learner of the comparison gets the same small sweep budget: :data:`SWEEPS` lists its candidate settings,
the first being the paper's (or its implementation's) default. Every candidate trains one run with the
held-out seed :data:`TUNING_SEED` (never a seed of the profile's runs) on the profile's budget, and is scored
by its final greedy full-channel fraction over the training scenarios E04/E08/F04/F08 (``select_fraction`` of
``final_eval.json``, the selection evaluation of :mod:`algorithms.trainer`). The highest score wins; a tie
keeps the earlier candidate, so the paper's default stands unless another does strictly better. E10 and the
Table 4 scenarios are never read: they stay test-only.

The sweep's runs, scores and choice are written to :data:`RECORD_PATH` (committed with the figures), and the
profile's runs take the chosen settings from it (:func:`chosen_settings`). Without a record every learner
keeps its first candidate.

``navsim figures --profile session --tune`` trains the sweep (resumable like every run) and writes the record.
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

#: the held-out seed of every tuning run
TUNING_SEED = 100
#: candidate settings per learner; the first is the paper's / its implementation's default
SWEEPS: dict[str, tuple[dict[str, str], ...]] = {
    # replay ratio: RLlib's Ape-X training intensity default 1 (the paper ran RLlib) against 4
    "apex-dqn": ({"replay_ratio": "1"}, {"replay_ratio": "4"}),
    # epochs per rollout: the PPO paper's Table 3 (10) against its Atari setting (3)
    "ppo": ({"update_epochs": "10"}, {"update_epochs": "3"}),
}
SCORE_KEY = "select_fraction"
RECORD_PATH = Path(__file__).resolve().parent / "tuning_record.json"


class TuningError(NavsimError):
    """A tuning record that cannot be read or does not match the sweep."""


def read_record(path: Path = RECORD_PATH) -> dict[str, Any] | None:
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


def chosen_settings(algo: str, path: Path = RECORD_PATH) -> dict[str, str]:
    """The settings the record chose for ``algo``; its first candidate when there is no record (or none for it)."""
    if algo not in SWEEPS:
        return {}
    record = read_record(path)
    entry = (record or {}).get("learners", {}).get(algo)
    if entry is None:
        return dict(SWEEPS[algo][0])
    chosen = entry.get("chosen")
    if chosen not in [dict(c) for c in SWEEPS[algo]]:
        raise TuningError(f"{path}: the choice {chosen!r} for {algo} is not a candidate of the sweep "
                          f"{list(SWEEPS[algo])}; tune again (navsim figures --tune)")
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
              record_path: Path = RECORD_PATH) -> dict[str, Any]:
    """Train every candidate of :data:`SWEEPS` for the profile's learners (seed :data:`TUNING_SEED`, the profile's
    budget and settings), score each on the training scenarios and write the record."""
    from algorithms.run_dir import is_finished
    from algorithms.runner import load_run_config, resolve_config, train

    learners: dict[str, Any] = {}
    for algo, candidates in SWEEPS.items():
        if algo not in profile.algo_names:
            continue
        plan = profile.plan_for(algo)
        base = {k: v for k, v in profile.settings_for(plan).items() if k not in candidates[0]}
        rows = []
        for k, candidate in enumerate(candidates):
            out = tuning_runs_dir(runs_dir) / f"{algo}-c{k}"
            if not is_finished(out, plan.budget()):
                resume = (out / "checkpoints" / "latest.pt").is_file() and (out / "config.toml").is_file()
                log(f"tuning {algo} candidate {k} {candidate}: training {out}")
                resolved = load_run_config(out) if resume else resolve_config(
                    algo, settings={**base, **candidate}, overrides={"steps": plan.budget(), "seed": TUNING_SEED})
                result = train(resolved, out, resume=resume, force=not resume, quiet=True,
                               command=f"navsim figures --profile {profile.name} --tune")
                if result.interrupted:
                    raise KeyboardInterrupt(str(out))
            final = json.loads((out / "final_eval.json").read_text(encoding="utf-8"))
            rows.append({"settings": candidate, "run": _shown(out), "score": final.get(SCORE_KEY, math.nan),
                         "env_steps": final.get("env_steps"), "wall_s": final.get("wall_s")})
            log(f"  {algo} {candidate}: {SCORE_KEY} {rows[-1]['score']:.3f}")
        winner = choose(rows)
        learners[algo] = {"candidates": rows, "chosen": rows[winner]["settings"], "budget": plan.budget()}
    record = {"written": time.strftime("%Y-%m-%d %H:%M"), "profile": profile.name, "seed": TUNING_SEED,
              "score": f"{SCORE_KEY}: final greedy full-channel fraction, mean over the training scenarios",
              "rule": "highest score; a tie keeps the earlier candidate (the paper's default first)",
              "learners": learners}
    atomic_write_text(record_path, json.dumps(record, indent=2) + "\n")
    log(f"tuning record: {record_path}")
    return record
