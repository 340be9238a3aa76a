"""The honest-reproduction rules: seed medians with bootstrap CIs, ranking verdicts that say "inconclusive" when
two readings of a claim disagree, the tuning protocol's choice, and best.pt chosen on the training scenarios."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from paper_figures.context import FigureContext
from paper_figures.figure_runs import RunData
from paper_figures.profiles import PROFILES, QUICK
from paper_figures.results import claim_adoption, claim_convergence
from paper_figures.results_readme import peer_rows
from paper_figures.seed_stats import (
    AGREES,
    DIFFERS,
    INCONCLUSIVE,
    Rule,
    apply_rule,
    median_ci,
    ranking_verdict,
    sustained_time,
)
from paper_figures.tuning import SWEEPS, TuningError, choose, chosen_settings


def eval_run(algo: str, seed: int, evaluation: list[float], *, every: int = 1000, reward=None,
             wall_per_step: float = 1e-3) -> RunData:
    """A made-up run with one E10 evaluation per row (``every`` experiences apart)."""
    x = np.arange(1, len(evaluation) + 1, dtype=np.float64) * every + seed
    reward = np.linspace(-5, 10, len(x)) if reward is None else np.asarray(reward, dtype=np.float64)
    metrics = {"env_steps": x, "wall_s": x * wall_per_step, "reward_mean_100": reward,
               "eval_fraction_E10": np.asarray(evaluation, dtype=np.float64)}
    return RunData(algo, seed, Path(f"/synthetic/{algo}-s{seed}"), metrics, int(x[-1]), ("E04",), "porto-sudeste",
                   "E10", 8)


def context(runs: dict[str, list[RunData]]) -> FigureContext:
    ctx = FigureContext(profile=QUICK, out_dir=Path("/nonexistent"))
    ctx.runs = runs
    return ctx


# ------------------------------------------------------------------ statistics
def test_median_ci_contains_the_median_and_handles_never():
    median, low, high = median_ci([10.0, 20.0, 30.0, 40.0, 50.0])
    assert median == 30.0 and 10.0 <= low <= median <= high <= 50.0 and low < high
    assert median_ci([5.0]) == (5.0, 5.0, 5.0)
    median, low, high = median_ci([1.0, math.inf, math.inf])
    assert median == math.inf and low == 1.0 and high == math.inf
    assert median_ci([1.0, 2.0, math.inf, math.inf])[0] == math.inf


def test_sustained_time_is_after_the_last_dip():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    assert sustained_time(x, np.array([0.99, 0.2, 0.96, 0.97, 1.0]), 0.95) == 3.0
    assert sustained_time(x, np.array([0.99, 1.0, 1.0, 1.0, 0.3]), 0.95) == math.inf
    assert sustained_time(x, np.array([np.nan, 0.99, np.nan, 1.0, np.nan]), 0.95) == 2.0


# ------------------------------------------------------------------ verdicts
def test_two_rules_that_disagree_give_inconclusive():
    """Ape-X touches 95 % first but only holds it late; PPO gets there later and stays: the 'first' reading
    says Ape-X, the 'sustained' one PPO, both beyond the seed spread. The verdict must be inconclusive."""
    apex_curve = [0.3, 0.97, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.97, 1.0]  # first at 2k, sustained from 9k
    ppo_curve = [0.3, 0.3, 0.3, 0.3, 0.96, 0.97, 1.0, 1.0, 1.0, 1.0]  # first and sustained at 5k
    ctx = context({"apex-dqn": [eval_run("apex-dqn", s, apex_curve) for s in range(3)],
                   "ppo": [eval_run("ppo", s, ppo_curve) for s in range(3)]})
    claim = claim_adoption(ctx)
    assert claim.verdict.startswith(f"{INCONCLUSIVE}: the rules disagree"), claim.verdict
    assert "'first': Ape-X first" in claim.verdict and "'sustained': PPO first" in claim.verdict
    assert "rule 'first'" in claim.ours and "rule 'sustained'" in claim.ours  # both numbers are shown
    assert "2,000" in claim.ours and "9,000" in claim.ours and "5,000" in claim.ours


def test_every_rule_agreeing_and_separated_agrees_and_the_mirror_differs():
    early = [0.3, 0.96, 1.0, 1.0, 1.0, 1.0]
    never = [0.3, 0.3, 0.4, 0.4, 0.4, 0.4]
    fast = {"apex-dqn": [eval_run("apex-dqn", s, early) for s in range(3)],
            "ppo": [eval_run("ppo", s, never) for s in range(3)]}
    assert claim_adoption(context(fast)).verdict.startswith(AGREES)
    slow = {"apex-dqn": [eval_run("apex-dqn", s, never) for s in range(3)],
            "ppo": [eval_run("ppo", s, early) for s in range(3)]}
    assert claim_adoption(context(slow)).verdict.startswith(DIFFERS)


def test_overlapping_seeds_are_inconclusive_even_when_the_medians_differ():
    def at(k: int) -> list[float]:
        return [0.3] * (k - 1) + [1.0] * (10 - k + 1)

    ctx = context({"apex-dqn": [eval_run("apex-dqn", s, at(k)) for s, k in enumerate((2, 4, 9))],
                   "ppo": [eval_run("ppo", s, at(k)) for s, k in enumerate((3, 5, 8))]})
    claim = claim_adoption(ctx)
    assert claim.verdict.startswith(f"{INCONCLUSIVE}: no rule separates") and "CIs overlap" in claim.ours


def test_convergence_claim_shows_both_readings():
    """PPO's reward rises early to a lower final level, Ape-X's later to a higher one: both readings put PPO
    first beyond the seed spread, so "PPO converges more slowly" DIFFERS, with both readings' numbers."""
    n = 40
    t = np.arange(n, dtype=np.float64)
    apex = [eval_run("apex-dqn", s, [0.5] * n, reward=-5 + 20 * (1 - np.exp(-t / 12))) for s in range(3)]
    ppo = [eval_run("ppo", s, [0.5] * n, reward=-5 + 15 * (1 - np.exp(-t / 3))) for s in range(3)]
    claim = claim_convergence(context({"apex-dqn": apex, "ppo": ppo}))
    assert claim.verdict.startswith(DIFFERS) and "rule 'own rise'" in claim.ours and "rule 'common level'" in claim.ours


def test_ranking_verdict_of_no_rule_is_inconclusive():
    assert ranking_verdict([]) == INCONCLUSIVE
    rule = Rule("x", "the value", lambda r: float(r))
    assert ranking_verdict([apply_rule(rule, [1.0, 1.0, 1.0], [2.0, 2.0, 2.0])]) == AGREES


def test_peer_rows_report_the_wall_time_ratio_and_a_peer_that_never_gets_there():
    apex = [eval_run("apex-dqn", s, [0.3, 0.96, 1.0, 1.0]) for s in range(3)]
    dqn = [eval_run("sb3-dqn", s, [0.3, 0.3, 0.96, 1.0, 1.0, 1.0, 1.0, 1.0], wall_per_step=2e-4) for s in range(3)]
    ppo = [eval_run("sb3-ppo", s, [0.3, 0.4, 0.5, 0.5]) for s in range(3)]
    rows = "\n".join(peer_rows(context({"apex-dqn": apex, "sb3-dqn": dqn, "sb3-ppo": ppo})))
    assert "| SB3 DQN (peer) | 3 |" in rows and "| SB3 PPO (peer) | 3 |" in rows
    # Ape-X reaches at 2k experiences = 2 s; SB3 DQN at 3k experiences = 0.6 s: ratio 2 / 0.6
    assert f"| {2.0 / 0.6:.2f} |" in rows
    assert "SB3 PPO (peer) never reaches 95 % (best E10 0.50)" in rows


# ------------------------------------------------------------------ tuning protocol
def test_tuning_choice_keeps_the_paper_default_on_a_tie_and_never_picks_nan():
    assert choose([{"score": 0.5}, {"score": 0.5}]) == 0
    assert choose([{"score": 0.5}, {"score": 0.6}]) == 1
    assert choose([{"score": math.nan}, {"score": 0.1}]) == 1
    assert choose([{"score": 0.4}, {"score": math.nan}]) == 0


def test_chosen_settings_from_a_record_and_bad_records(tmp_path):
    missing = tmp_path / "none.json"
    assert chosen_settings("apex-dqn", "paper-core", missing) == SWEEPS["apex-dqn"][0]
    assert chosen_settings("fqi", "paper-core", missing) == {}
    record = tmp_path / "record.json"
    record.write_text(json.dumps({"learners": {"ppo": {"chosen": dict(SWEEPS["ppo"][1])}}}))
    assert chosen_settings("ppo", "paper-core", record) == SWEEPS["ppo"][1]
    assert chosen_settings("apex-dqn", "paper-core", record) == SWEEPS["apex-dqn"][0]
    record.write_text(json.dumps({"learners": {"ppo": {"chosen": {"update_epochs": "99"}}}}))
    with pytest.raises(TuningError, match="not a candidate"):
        chosen_settings("ppo", "paper-core", record)
    record.write_text("{not json")
    with pytest.raises(TuningError, match="not a readable tuning record"):
        chosen_settings("ppo", "paper-core", record)


def test_the_paper_budget_sweep_tunes_each_candidate_on_two_held_out_seeds():
    from paper_figures.profiles import PROFILES
    from paper_figures.tuning import TUNING_SEEDS, record_path, sweep

    assert len(TUNING_SEEDS) >= 2
    core = PROFILES["paper-core"]
    for algo, candidates in sweep("paper-core").items():
        assert len(candidates) == len(sweep("paper-core")["apex-dqn"])  # the learners' sweeps alike
        assert not set(TUNING_SEEDS) & set(core.plan_for(algo).seeds)
    # the session profile's record (one seed, its own sweep) stays readable under its own name
    assert record_path("session").name == "tuning_record.json"
    assert record_path("paper-core").name == "tuning_record_paper-core.json"


def test_session_profile_trains_three_seeds_of_the_comparison_and_the_peers():
    session = PROFILES["session"]
    for algo in ("apex-dqn", "ppo", "sb3-dqn", "sb3-ppo"):
        assert len(session.plan_for(algo).seeds) >= 3
    assert session.plan_for("sb3-dqn").budget() >= session.plan_for("apex-dqn").budget()
    eps = int(session.settings_for(session.plan_for("apex-dqn"))["epsilon_decay_steps"])
    assert eps == session.plan_for("apex-dqn").budget() // 3


# ------------------------------------------------------------------ best.pt
def test_best_checkpoint_follows_the_training_scenarios_and_keeps_the_latest_of_equal_scores(monkeypatch, tmp_path):
    from algorithms import periodic_eval, trainer

    saved: list[tuple[str, int]] = []
    scores = iter([(0.2, 1.0), (0.9, 0.3), (0.9, 0.9), (0.5, 0.1)])  # (select, E10)

    def fractions(learner, run):
        select, e10 = next(scores)
        return {"eval_fraction_E10": e10, periodic_eval.SELECT_COLUMN: select}

    monkeypatch.setattr(trainer, "evaluate_fractions", fractions)
    host = trainer.Trainer.__new__(trainer.Trainer)
    host.state = trainer.TrainerState()
    host.eval_column = "eval_fraction_E10"
    host.run_cfg = None
    host.learner = None
    host.save_checkpoint = lambda name, job=None: saved.append((name, host.state.iteration))
    for iteration in range(1, 5):
        host.state.iteration = iteration
        row: dict = {}
        host.evaluate(row)
        assert row[periodic_eval.SELECT_COLUMN] is not None and "eval_fraction_E10" in row
    best = [it for name, it in saved if name == "best"]
    assert best == [1, 2, 3]  # E10's 1.0 at iteration 1 never chose it; the tie at iteration 3 replaced 2
    assert host.state.best_select == 0.9 and host.state.best_eval == 1.0
    assert [it for name, it in saved if name == "adopted"] == [1]  # adopted.pt records when E10 first reached 95 %


def test_tuning_sweep_trains_each_candidate_on_held_out_seeds_and_records_the_choice(tmp_path):
    """The sweep on the quick profile's budgets: one run per candidate and held-out seed, scored by the mean of
    the training scenarios' fraction over the seeds; a second call trains nothing and writes the same choice."""
    from paper_figures.tuning import SCORE_KEY, TUNING_SEEDS, read_record, run_sweep

    record_path = tmp_path / "record.json"
    lines: list[str] = []
    record = run_sweep(QUICK, tmp_path / "runs", log=lines.append, record_path_=record_path)
    assert read_record(record_path) == record
    assert record["seeds"] == list(TUNING_SEEDS)
    for algo, candidates in SWEEPS.items():
        entry = record["learners"][algo]
        assert [c["settings"] for c in entry["candidates"]] == [dict(c) for c in candidates]
        assert entry["chosen"] == entry["candidates"][choose(entry["candidates"])]["settings"]
        for c in entry["candidates"]:
            assert len(c["runs"]) == len(TUNING_SEEDS)
            for run, seed, score in zip(c["runs"], TUNING_SEEDS, c["scores"], strict=True):
                assert f"seed = {seed}" in (Path(run) / "config.toml").read_text()
                final = json.loads((Path(run) / "final_eval.json").read_text())
                assert score == final[SCORE_KEY] and 0.0 <= score <= 1.0
            assert c["score"] == pytest.approx(sum(c["scores"]) / len(c["scores"]))
    trained = sum("training" in line for line in lines)
    assert trained == sum(len(c) for c in SWEEPS.values()) * len(TUNING_SEEDS)
    again: list[str] = []
    assert run_sweep(QUICK, tmp_path / "runs", log=again.append, record_path_=record_path)["learners"] == \
        record["learners"]
    assert not any("training" in line for line in again)
