"""The periodic evaluation in its own process (algorithms.background_eval): the same rows and chosen checkpoints as
the inline evaluation, a dead evaluation process falls back to inline, a checkpoint holds every evaluation before
it, and the setting is checked."""

from __future__ import annotations

import csv
import os
import signal

import pytest
import torch

from algorithms import runner
from algorithms.background_eval import AUTO_MIN_STEPS, BackgroundEvaluator, use_background_eval
from algorithms.registry import build_learner
from algorithms.run_config import ResolvedConfig
from channels.errors import NavsimError

TIMING = {"wall_s", "env_steps_per_s", "learner_updates_per_s", "experiences_per_s"}


def tiny(eval_process: str, steps: int = 12_000) -> ResolvedConfig:
    return runner.resolve_config("apex-dqn", settings={
        "n_vessels": "8", "mode": "sync", "learning_starts": "500", "replay_capacity": "8192",
        "eval_every_iterations": "3", "checkpoint_every_iterations": "3", "eval_process": eval_process},
        overrides={"steps": steps, "steps_per_iteration": 1000, "seed": 3, "channel": "straight",
                   "scenarios": ("calm",), "eval_scenario": "calm"})


def rows(run_dir) -> list[dict[str, str]]:
    with (run_dir / "metrics.csv").open(newline="") as f:
        return [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(f)]


def policy(path) -> dict[str, torch.Tensor]:
    data = torch.load(path, weights_only=True)
    return {k: v["data"] if isinstance(v, dict) else v for k, v in data["policy"]["online"].items()}


@pytest.fixture(scope="module")
def inline_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("inline") / "run"
    runner.train(tiny("off"), out, quiet=True)
    return out


def test_background_evaluation_writes_what_inline_evaluation_writes(inline_run, tmp_path):
    out = tmp_path / "background"
    runner.train(tiny("on"), out, quiet=True)
    assert rows(out) == rows(inline_run)
    evaluated = [r for r in rows(out) if r["eval_fraction_calm"]]
    assert [int(r["iteration"]) for r in evaluated] == [3, 6, 9, 12]
    for name in ("best", "adopted"):
        mine, theirs = policy(out / "checkpoints" / f"{name}.pt"), policy(inline_run / "checkpoints" / f"{name}.pt")
        assert mine.keys() == theirs.keys() and all(torch.equal(mine[k], theirs[k]) for k in mine)
        a = torch.load(out / "checkpoints" / f"{name}.pt", weights_only=True)["driver"]
        b = torch.load(inline_run / "checkpoints" / f"{name}.pt", weights_only=True)["driver"]
        assert {k: a[k] for k in a if "wall_s" not in k} == {k: b[k] for k in b if "wall_s" not in k}
    # the last checkpoint holds every evaluation up to its iteration: resuming from it continues the same rows
    latest = torch.load(out / "checkpoints" / "latest.pt", weights_only=True)["driver"]
    assert latest["iteration"] == 12 and latest["best_select"] is not None


def test_a_dead_evaluation_process_falls_back_to_inline(inline_run, tmp_path, monkeypatch, capsys):
    submit = BackgroundEvaluator.submit

    def submit_and_kill(self, job):
        submit(self, job)
        if job.iteration == 6:
            os.kill(self._process.pid, signal.SIGKILL)

    monkeypatch.setattr(BackgroundEvaluator, "submit", submit_and_kill)
    out = tmp_path / "killed"
    runner.train(tiny("on"), out, quiet=True)
    assert "evaluation process died" in capsys.readouterr().err
    assert rows(out) == rows(inline_run)


def test_the_setting_is_checked_and_auto_means_long_runs():
    learner = build_learner(tiny("auto"))
    assert not use_background_eval(tiny("auto").run, learner)
    assert use_background_eval(tiny("auto", steps=AUTO_MIN_STEPS).run, learner)
    assert not use_background_eval(tiny("off", steps=AUTO_MIN_STEPS).run, learner)
    q = build_learner(runner.resolve_config("q-learning"))
    assert not use_background_eval(tiny("on").run, q)  # a learner without a policy export: inline
    with pytest.raises(NavsimError, match="'eval_process' must be one of auto, on, off"):
        use_background_eval(tiny("sometimes").run, learner)
