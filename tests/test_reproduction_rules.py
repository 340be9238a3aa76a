"""The honest-reproduction rules: seed medians with order-statistic intervals of stated coverage, exact permutation
tests with Holm's correction, ranking verdicts that say "inconclusive" when readings disagree or nothing is
significant, transit claims over every seed, the tuning protocol's choice, and best.pt chosen on the training
scenarios."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from paper_figures.context import FigureContext
from paper_figures.figure_runs import RunData
from paper_figures.profiles import PROFILES, QUICK
from paper_figures.results import claim_adoption, claim_convergence, claim_min_distance
from paper_figures.results_readme import peer_rows
from paper_figures.seed_stats import (
    AGREES,
    DIFFERS,
    INCONCLUSIVE,
    NOT_ASSESSED,
    PARTLY,
    Rule,
    apply_rule,
    holm_significant,
    median_interval,
    permutation_p,
    ranking_verdict,
    seeds_verdict,
    sustained_time,
)
from paper_figures.transits import TransitData
from paper_figures.tuning import SWEEPS, TuningError, choose, chosen_settings

SEEDS = range(5)


def eval_run(algo: str, seed: int, evaluation: list[float], *, every: int = 1000, reward=None,
             wall_per_step: float = 1e-3, select=None) -> RunData:
    """A made-up run with one E10 evaluation per row (``every`` experiences apart); the training scenarios' greedy
    fraction is ``select`` (default: the E10 curve)."""
    x = np.arange(1, len(evaluation) + 1, dtype=np.float64) * every + seed
    reward = np.linspace(-5, 10, len(x)) if reward is None else np.asarray(reward, dtype=np.float64)
    metrics = {"env_steps": x, "wall_s": x * wall_per_step, "reward_mean_100": reward,
               "eval_fraction_E10": np.asarray(evaluation, dtype=np.float64),
               "select_fraction": np.asarray(evaluation if select is None else select, dtype=np.float64)}
    return RunData(algo, seed, Path(f"/synthetic/{algo}-s{seed}"), metrics, int(x[-1]), ("E04",), "porto-sudeste",
                   "E10", 8)


def context(runs: dict[str, list[RunData]]) -> FigureContext:
    ctx = FigureContext(profile=QUICK, out_dir=Path("/nonexistent"))
    ctx.runs = runs
    return ctx


# ------------------------------------------------------------------ statistics
def test_median_interval_states_its_exact_coverage():
    five = median_interval([50.0, 10.0, 30.0, 40.0, 20.0])
    assert (five.median, five.low, five.high) == (30.0, 10.0, 50.0)
    assert five.coverage == pytest.approx(1 - 2 / 32)  # the range of 5 seeds: 93.75 %, short of 95 %
    assert median_interval([1.0, 2.0, 3.0]).coverage == pytest.approx(0.75)
    nine = median_interval([float(v) for v in range(1, 10)])
    assert (nine.low, nine.high) == (2.0, 8.0) and nine.coverage == pytest.approx(1 - 2 * 10 / 512)
    assert median_interval([5.0]).n == 1
    never = median_interval([1.0, math.inf, math.inf, 2.0, math.inf])
    assert never.median == math.inf and never.low == 1.0 and never.high == math.inf


def test_exact_permutation_p():
    assert permutation_p([1, 2, 3, 4, 5], [6, 7, 8, 9, 10]) == pytest.approx(2 / 252)
    assert permutation_p([1, 2, 3], [4, 5, 6]) == pytest.approx(2 / 20)  # 3 seeds can never reach 0.05
    assert permutation_p([1, 1, 1], [1, 1, 1]) == 1.0
    # never (inf) ties among itself and ranks last
    assert permutation_p([1, 2, 3, 4, 5], [math.inf] * 5) == pytest.approx(2 / 252)
    assert permutation_p([1, 6, 3, 8, 5], [2, 7, 4, 9, 10]) > 0.05


def test_holm_steps_down_and_stops_at_the_first_failure():
    assert holm_significant([0.008, 0.02]) == [True, True]  # 0.008 <= 0.025, then 0.02 <= 0.05
    assert holm_significant([0.03, 0.008]) == [True, True]  # 0.008 <= 0.025, then 0.03 <= 0.05
    assert holm_significant([0.03, 0.03]) == [False, False]  # the smaller already exceeds 0.05 / 2
    assert holm_significant([0.04, 0.03, 0.008, 0.5]) == [False, False, True, False]
    assert holm_significant([math.nan, 0.01]) == [False, True]


def test_sustained_time_is_after_the_last_dip():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    assert sustained_time(x, np.array([0.99, 0.2, 0.96, 0.97, 1.0]), 0.95) == 3.0
    assert sustained_time(x, np.array([0.99, 1.0, 1.0, 1.0, 0.3]), 0.95) == math.inf
    assert sustained_time(x, np.array([np.nan, 0.99, np.nan, 1.0, np.nan]), 0.95) == 2.0


# ------------------------------------------------------------------ verdicts
def test_two_readings_that_disagree_give_inconclusive():
    """Ape-X touches 95 % first but only holds it late; PPO gets there later and stays: the 'first' reading
    says Ape-X, the 'sustained' one PPO, both significant over 5 seeds. The verdict must be inconclusive."""
    apex_curve = [0.3, 0.97, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.97, 1.0]  # first at 2k, sustained from 9k
    ppo_curve = [0.3, 0.3, 0.3, 0.3, 0.96, 0.97, 1.0, 1.0, 1.0, 1.0]  # first and sustained at 5k
    ctx = context({"apex-dqn": [eval_run("apex-dqn", s, apex_curve) for s in SEEDS],
                   "ppo": [eval_run("ppo", s, ppo_curve) for s in SEEDS]})
    claim = claim_adoption(ctx)
    assert claim.verdict.startswith(f"{INCONCLUSIVE}: the readings point different ways"), claim.verdict
    assert "'first': Ape-X first" in claim.verdict and "'sustained': PPO first" in claim.verdict
    assert "reading 'first'" in claim.ours and "reading 'sustained'" in claim.ours  # both numbers are shown
    assert "2,000" in claim.ours and "9,000" in claim.ours and "5,000" in claim.ours
    assert "93.8 % interval of the median" in claim.ours and "p = 0.008" in claim.ours


def test_every_reading_agreeing_and_significant_agrees_and_the_mirror_differs():
    early = [0.3, 0.96, 1.0, 1.0, 1.0, 1.0]
    never = [0.3, 0.3, 0.4, 0.4, 0.4, 0.4]
    fast = {"apex-dqn": [eval_run("apex-dqn", s, early) for s in SEEDS],
            "ppo": [eval_run("ppo", s, never) for s in SEEDS]}
    assert claim_adoption(context(fast)).verdict.startswith(AGREES)
    slow = {"apex-dqn": [eval_run("apex-dqn", s, never) for s in SEEDS],
            "ppo": [eval_run("ppo", s, early) for s in SEEDS]}
    assert claim_adoption(context(slow)).verdict.startswith(DIFFERS)


def test_three_seeds_are_never_significant():
    """Complete separation of 3 runs against 3 has p = 0.10: inconclusive, whatever the medians."""
    early = [0.3, 0.96, 1.0, 1.0, 1.0, 1.0]
    never = [0.3, 0.3, 0.4, 0.4, 0.4, 0.4]
    ctx = context({"apex-dqn": [eval_run("apex-dqn", s, early) for s in range(3)],
                   "ppo": [eval_run("ppo", s, never) for s in range(3)]})
    claim = claim_adoption(ctx)
    assert claim.verdict.startswith(f"{INCONCLUSIVE}: no reading is significant"), claim.verdict
    assert "75.0 % interval of the median" in claim.ours


def test_overlapping_seeds_are_inconclusive_even_when_the_medians_differ():
    def at(k: int) -> list[float]:
        return [0.3] * (k - 1) + [1.0] * (10 - k + 1)

    ctx = context({"apex-dqn": [eval_run("apex-dqn", s, at(k)) for s, k in enumerate((2, 4, 9, 3, 6))],
                   "ppo": [eval_run("ppo", s, at(k)) for s, k in enumerate((3, 5, 8, 4, 7))]})
    claim = claim_adoption(ctx)
    assert claim.verdict.startswith(f"{INCONCLUSIVE}: no reading is significant"), claim.verdict


def test_convergence_claim_shows_the_papers_and_the_greedy_readings():
    """PPO's behaviour reward rises early to a lower final level, Ape-X's later to a higher one, but Ape-X's greedy
    policy sails the training scenarios first: the paper's readings put PPO first, the greedy ones Ape-X, so the
    verdict is inconclusive and every reading's numbers are shown."""
    n = 40
    t = np.arange(n, dtype=np.float64)
    greedy_apex = [0.3] * 5 + [1.0] * (n - 5)
    greedy_ppo = [0.3] * 20 + [1.0] * (n - 20)
    apex = [eval_run("apex-dqn", s, [0.5] * n, reward=-5 + 20 * (1 - np.exp(-t / 12)), select=greedy_apex)
            for s in SEEDS]
    ppo = [eval_run("ppo", s, [0.5] * n, reward=-5 + 15 * (1 - np.exp(-t / 3)), select=greedy_ppo) for s in SEEDS]
    claim = claim_convergence(context({"apex-dqn": apex, "ppo": ppo}))
    for reading in ("paper reading 'own rise'", "paper reading 'common level'", "greedy reading 'greedy first'",
                    "greedy reading 'greedy sustained'"):
        assert reading in claim.ours
    assert claim.verdict.startswith(f"{INCONCLUSIVE}: the readings point different ways"), claim.verdict
    only_paper = [eval_run("ppo", s, [0.5] * n, reward=-5 + 15 * (1 - np.exp(-t / 3)), select=greedy_apex)
                  for s in SEEDS]
    apex_late = [eval_run("apex-dqn", s, [0.5] * n, reward=-5 + 20 * (1 - np.exp(-t / 12)), select=greedy_ppo)
                 for s in SEEDS]
    assert claim_convergence(context({"apex-dqn": apex_late, "ppo": only_paper})).verdict.startswith(DIFFERS)


def test_ranking_verdict_of_no_rule_is_inconclusive():
    assert ranking_verdict([]) == (INCONCLUSIVE, [])
    rule = Rule("x", "the value", lambda r: float(r))
    assert ranking_verdict([apply_rule(rule, [1.0] * 5, [2.0] * 5)])[0] == AGREES
    assert ranking_verdict([apply_rule(rule, [2.0] * 5, [2.0] * 5)])[0] == INCONCLUSIVE


def test_seed_verdicts_of_transit_claims():
    assert seeds_verdict([True] * 5) == AGREES
    assert seeds_verdict([False] * 5) == DIFFERS
    assert seeds_verdict([True, False, True, True, True]) == PARTLY
    assert seeds_verdict([True, None, True]) == PARTLY  # a seed not judged never counts as meeting it
    assert seeds_verdict([None, None]) == NOT_ASSESSED and seeds_verdict([]) == NOT_ASSESSED


def _transit(seed: int, margin_m: float) -> TransitData:
    summary = {"reason": "channel_end", "collided": False, "min_ukc_m": None, "fraction_reached": 1.0,
               "min_margin_distance_m": margin_m, "min_margin_at_t_s": 1500.0}
    return TransitData(f"apex-dqn-s{seed}", f"/synthetic/apex-dqn-s{seed}", "latest.pt", 6_000_000, "porto-sudeste",
                       0.1, ["E08"], [summary], [np.zeros((1, 1))], ("t_s",))


def test_a_transit_claim_counts_the_seeds_that_meet_it():
    ctx = context({})
    ctx.seed_transits = [_transit(s, m) for s, m in enumerate((40.0, 30.0, 10.0, 50.0, 25.0))]
    claim = claim_min_distance(ctx)
    assert claim.verdict.startswith(f"{PARTLY}: 4 of 5 seeds"), claim.verdict
    assert "apex-dqn-s2: 10.0 m" in claim.ours
    ctx.seed_transits = []
    assert claim_min_distance(ctx).verdict == "not available"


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
