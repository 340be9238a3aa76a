"""The paper's claims: each claim, the paper's value, ours (computed from the runs and the transits) and the run
that produced it; written to ``README.md`` beside the figures by :mod:`paper_figures.results_readme`.

A verdict is one of ``agrees``, ``DIFFERS`` or ``not available`` (inputs missing), with the rule that
decides it stated in the claim's row. Nothing of "ours" is typed in: every number comes from the loaded
metrics and the evaluation files.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from algorithms.periodic_eval import SELECT_COLUMN
from algorithms.shared_settings import PAPER_BUDGET_EXPERIENCES
from algorithms.trainer import ADOPTION_FRACTION
from paper_figures.context import FigureContext
from paper_figures.fig_transit import PAPER_DRIFT_LIMIT_DEG, PAPER_MIN_DISTANCE_M, PAPER_SOG_RANGE_MPS
from paper_figures.seed_stats import (
    AGREES,
    DIFFERS,
    NOT_ASSESSED,
    Rule,
    RuleResult,
    apply_rule,
    first_time,
    fmt_median_interval,
    fmt_value,
    median_interval,
    ranking_verdict,
    seeds_verdict,
    sustained_time,
)
from paper_figures.style import algo_label
from paper_figures.transits import TransitData, succeeded

MISSING = "not available"
#: paper IV-D: 6e6 experiences in less than 1 h 30 min on 48 cores
PAPER_BUDGET, PAPER_HOURS, PAPER_CORES = PAPER_BUDGET_EXPERIENCES, 1.5, 48
#: SOG agreement rule: both ends of our range within this of the paper's
SOG_TOLERANCE_MPS = 0.3
#: human-like rudder: typical pilot practice (our assumption, unverified), "fewer than ~2-4 commands per minute"
RUDDER_CHANGES_PER_MIN = (2.0, 4.0)
#: the safe distance of every transit claim: the lower end of the paper's acceptable 0.5-1 beam (Fig. 17)
SAFE_MARGIN_BEAMS = 0.5
#: convergence: experiences until a reward curve first covers this share of its rise
CONVERGENCE_SHARE = 0.9


@dataclass
class Claim:
    claim: str
    paper: str
    ours: str
    verdict: str
    run: str
    figures: tuple[str, ...]


def _fmt_steps(value: float | None) -> str:
    return "never" if value is None or not math.isfinite(value) else f"{value:,.0f}"


def _runs_text(runs) -> str:
    return ", ".join(str(r.run_dir) for r in runs)


def eval_column(runs) -> str:
    return runs[0].eval_column


def _curve(run, column: str) -> tuple[np.ndarray, np.ndarray]:
    return run.metrics["env_steps"], run.metrics.get(column, np.full(len(run.metrics["env_steps"]), np.nan))


def adoption_rules(column: str) -> tuple[Rule, ...]:
    """Fig. 15 ("Ape-X reaches 95 % of the channel in E10 before PPO"): two readings of "reaches"."""
    level = ADOPTION_FRACTION
    return (
        Rule("first", f"experiences until the first periodic greedy evaluation >= {level:.0%} (the paper's wording)",
             lambda r: first_time(*_curve(r, column), level), kind="paper"),
        Rule("sustained", f"experiences from which every later greedy evaluation stays >= {level:.0%} (adoptable "
                          f"for good)", lambda r: sustained_time(*_curve(r, column), level), kind="paper"),
    )


def greedy_convergence_rules() -> tuple[Rule, ...]:
    """The greedy reading of "converges": the periodic greedy evaluation over the *training* scenarios
    (``select_fraction``, sailed full-channel at dt = 0.1 s beside E10) reaching 95 %."""
    level = ADOPTION_FRACTION
    return (
        Rule("greedy first", f"experiences until the greedy policy first sails >= {level:.0%} of the channel on "
                             f"average over the training scenarios", lambda r: first_time(*_curve(r, SELECT_COLUMN),
                                                                                         level), kind="greedy"),
        Rule("greedy sustained", f"experiences from which the greedy policy's training-scenario fraction stays >= "
                                 f"{level:.0%}", lambda r: sustained_time(*_curve(r, SELECT_COLUMN), level),
             kind="greedy"),
    )


def final_reward(run) -> float:
    """Mean of the last 10 % of a run's rows of the 100-episode mean reward."""
    reward = run.metrics.get("reward_mean_100", np.zeros(0))
    finite = reward[np.isfinite(reward)]
    return float(np.mean(finite[int(0.9 * len(finite)):])) if len(finite) else math.nan


def _start_reward(run) -> float:
    reward = run.metrics.get("reward_mean_100", np.zeros(0))
    finite = reward[np.isfinite(reward)]
    return float(finite[0]) if len(finite) else math.nan


def convergence_rules(runs_a, runs_b) -> tuple[Rule, ...]:
    """Fig. 13 ("PPO converges more slowly"): its own rise, and a level both learners reach."""
    share = CONVERGENCE_SHARE

    def own_rise(run) -> float:
        start, final = _start_reward(run), final_reward(run)
        x, y = _curve(run, "reward_mean_100")
        return first_time(x, y, start + share * (final - start), below=final < start)

    start = float(np.median([_start_reward(r) for r in (*runs_a, *runs_b)]))
    finals = min(float(np.median([final_reward(r) for r in runs])) for runs in (runs_a, runs_b))
    common = start + share * (finals - start)
    return (
        Rule("own rise", f"experiences until the run's behaviour-policy reward covers {share:.0%} of its own rise "
                         f"(start to the mean of its last 10 %)", own_rise),
        Rule("common level", f"experiences until the run's behaviour-policy reward reaches {common:.2f}: "
                             f"{share:.0%} of the way from the median start ({start:.2f}) to the lower learner's "
                             f"median final reward ({finals:.2f})",
             lambda r: first_time(*_curve(r, "reward_mean_100"), common)),
    )


def _rule_text(result: RuleResult, significant: bool, label_a: str, label_b: str) -> str:
    unit = result.rule.unit
    seeds_a = ", ".join(fmt_value(v, unit) for v in result.values_a)
    seeds_b = ", ".join(fmt_value(v, unit) for v in result.values_b)
    first = {-1: f"{label_a} first", 1: f"{label_b} first", 0: "level"}[result.direction]
    test = f"exact permutation p = {result.p:.3f}" + (", significant after Holm" if significant else "")
    return (f"{result.rule.kind} reading '{result.rule.name}' ({result.rule.description}): {label_a} median "
            f"{fmt_median_interval(result.a, unit)} (seeds {seeds_a}); {label_b} "
            f"{fmt_median_interval(result.b, unit)} (seeds {seeds_b}); {first}, {test}")


def _ranking_claim(title: str, paper: str, figures: tuple[str, ...], results: list[RuleResult], extra: str,
                   runs) -> Claim:
    label_a, label_b = algo_label("apex-dqn"), algo_label("ppo")
    verdict, significant = ranking_verdict(results)
    firsts = ", ".join(f"'{r.rule.name}': {({-1: 'Ape-X first', 1: 'PPO first', 0: 'level'})[r.direction]} "
                       f"(p = {r.p:.3f})" for r in results)
    if verdict == AGREES:
        reason = "every reading puts Ape-X first and at least one is significant (family level 0.05, Holm)"
    elif verdict == DIFFERS:
        reason = "every reading puts PPO first (or level) and at least one is significant (family level 0.05, Holm)"
    elif not any(significant):
        reason = "no reading is significant at family level 0.05 (Holm)"
    else:
        reason = "the readings point different ways"
    ours = " | ".join(_rule_text(r, s, label_a, label_b) for r, s in zip(results, significant, strict=True))
    ours += f" | {extra}" if extra else ""
    return Claim(title, paper, ours, f"{verdict}: {reason} ({firsts})", _runs_text(runs), figures)


def claim_adoption(ctx: FigureContext) -> Claim:
    figures = ("fig15",)
    title = "Ape-X DQN reaches 95 % of the channel in E10 (periodic greedy evaluation) before PPO"
    paper = "Ape-X first (Fig. 15)"
    if not (ctx.runs.get("apex-dqn") and ctx.runs.get("ppo")):
        return Claim(title, paper, "Ape-X or PPO runs missing", MISSING, "", figures)
    runs_a, runs_b = ctx.runs_of("apex-dqn"), ctx.runs_of("ppo")
    column = eval_column(runs_a)
    results = [apply_rule(rule, runs_a, runs_b) for rule in adoption_rules(column)]
    best = "; ".join(f"best {column.removeprefix('eval_fraction_')} evaluation per seed, {algo_label(a)}: "
                     + ", ".join(f"{np.nanmax(r.metrics.get(column, [np.nan])):.2f}" for r in ctx.runs_of(a))
                     for a in ("apex-dqn", "ppo"))
    return _ranking_claim(title, paper, figures, results, best, runs_a + runs_b)


def claim_convergence(ctx: FigureContext) -> Claim:
    title = "PPO converges more slowly than Ape-X DQN (average accumulated reward; and a greedy reading)"
    paper = "PPO displayed a slower convergence (Fig. 13)"
    figures = ("fig13",)
    if not (ctx.runs.get("apex-dqn") and ctx.runs.get("ppo")):
        return Claim(title, paper, "Ape-X or PPO runs missing", MISSING, "", figures)
    runs_a, runs_b = ctx.runs_of("apex-dqn"), ctx.runs_of("ppo")
    rules = (*convergence_rules(runs_a, runs_b), *greedy_convergence_rules())
    results = [apply_rule(rule, runs_a, runs_b) for rule in rules]
    finals = "; ".join(f"final behaviour-policy reward (mean of the last 10 %), {algo_label(a)}: median "
                       f"{fmt_median_interval(median_interval([final_reward(r) for r in ctx.runs_of(a)]), '')}"
                       for a in ("apex-dqn", "ppo"))
    return _ranking_claim(title, paper, figures, results, finals, runs_a + runs_b)


def _incomplete(summary: dict) -> str:
    if succeeded(summary):
        return ""
    return (f" (the transit did not reach the channel end: {summary['reason'].replace('_', ' ')} at "
            f"{summary['fraction_reached']:.0%} of the channel, so only the part sailed counts)")


#: one seed's judgement of a transit claim: (meets the threshold, or None when it cannot be judged; the numbers)
Judgement = tuple[bool | None, str]


def _transit_claim(ctx: FigureContext, title: str, paper: str, figures: tuple[str, ...], rule: str,
                   judge: Callable[[TransitData], Judgement]) -> Claim:
    """A transit claim judged on the final policy of every seed of the evaluation learner (seed_stats rule)."""
    sets = ctx.all_transits()
    if not sets:
        return Claim(title, paper, "transits not evaluated", MISSING, "", figures)
    meets, parts = [], []
    for transits in sets:
        ok, text = judge(transits)
        meets.append(ok)
        parts.append(f"{transits.run_label}: {text}{'' if ok is not None else ' (not assessed)'}")
    verdict = seeds_verdict(meets)
    met = sum(m is True for m in meets)
    text = f"{verdict}: {met} of {len(meets)} seeds' final policies meet it (rule: {rule})"
    if verdict == NOT_ASSESSED:
        text = f"{NOT_ASSESSED}: no seed's transit could be judged (rule: {rule})"
    return Claim(title, paper, "; ".join(parts), text, ", ".join(t.policy_label for t in sets), figures)


def claim_min_distance(ctx: FigureContext) -> Claim:
    name = ctx.profile.transit_scenario
    beam = float(ctx.vessel.beam_m)
    safe = SAFE_MARGIN_BEAMS * beam

    def judge(transits: TransitData) -> Judgement:
        s = transits.summary(name)
        low, at = float(s["min_margin_distance_m"]), float(s["min_margin_at_t_s"])
        text = f"{low:.1f} m ({low / beam:.2f} beam, {low - PAPER_MIN_DISTANCE_M:+.1f} m from the paper's) at " \
               f"t = {at:.0f} s{_incomplete(s)}"
        return succeeded(s) and low >= safe, text

    return _transit_claim(ctx, f"Minimum hull-to-margin distance in {name} is acceptable (0.5-1 beam)",
                          f"{PAPER_MIN_DISTANCE_M:.0f} m at t = 1200 s in the first curve (Fig. 17)",
                          ("fig17", "fig16"),
                          f"the transit reaches the channel end keeping >= {SAFE_MARGIN_BEAMS:g} beam = {safe:.0f} m",
                          judge)


def claim_drift(ctx: FigureContext) -> Claim:
    name = ctx.profile.transit_scenario

    def judge(transits: TransitData) -> Judgement:
        s = transits.summary(name)
        drift = float(s["max_drift_deg"])
        return succeeded(s) and drift < PAPER_DRIFT_LIMIT_DEG, f"max |drift| {drift:.2f} deg{_incomplete(s)}"

    return _transit_claim(ctx, f"Drift angle below {PAPER_DRIFT_LIMIT_DEG:g} deg in {name}",
                          f"< {PAPER_DRIFT_LIMIT_DEG:g} deg (Fig. 18)", ("fig18",),
                          f"the transit reaches the channel end with |drift| < {PAPER_DRIFT_LIMIT_DEG:g} deg", judge)


def claim_unseen(ctx: FigureContext) -> Claim:
    names = ctx.profile.unseen_scenarios
    safe = SAFE_MARGIN_BEAMS * float(ctx.vessel.beam_m)

    def judge(transits: TransitData) -> Judgement:
        failures, lowest = [], (math.inf, "")
        for name in names:
            s = transits.summary(name)
            margin = float(s["min_margin_distance_m"])
            lowest = min(lowest, (margin, name))
            if not succeeded(s):
                failures.append(f"{name} {s['reason'].replace('_', ' ')} at {s['fraction_reached']:.0%}")
            elif margin < safe:
                failures.append(f"{name} {margin:.1f} m")
        both = len(names) - len(failures)
        text = f"{both} of {len(names)} (lowest margin {lowest[0]:.1f} m in {lowest[1]}" + \
            (f"; short: {', '.join(failures)})" if failures else ")")
        return both == len(names), text

    return _transit_claim(ctx, f"All {len(names)} unseen scenarios are sailed to the channel end with a safe distance",
                          f"all {len(names)} succeed with a safe distance to the margins (Figs. 21-23)",
                          ("fig21", "fig22", "fig23"),
                          f"each of the {len(names)} reaches the channel end and keeps >= {SAFE_MARGIN_BEAMS:g} beam "
                          f"= {safe:.0f} m", judge)


def claim_throughput(ctx: FigureContext) -> Claim:
    title = f"{PAPER_BUDGET / 1e6:g}e6 experiences of Ape-X DQN in < {PAPER_HOURS:g} h"
    paper = f"< {PAPER_HOURS:g} h on {PAPER_CORES} cores at 2.5 GHz (IV-D)"
    figures = ("fig27",)
    runs = ctx.runs.get("apex-dqn", [])
    if not runs:
        return Claim(title, paper, "no Ape-X run", MISSING, "", figures)
    cores = os.cpu_count() or 1
    rates = [r.env_steps / r.wall_s for r in runs if r.wall_s > 0]
    rate = float(np.mean(rates))
    hours = PAPER_BUDGET / rate / 3600.0
    steps = int(np.mean([r.env_steps for r in runs]))
    measured = f"{rate:,.0f} experiences/s on {cores} cores (mean of {len(runs)} run(s), {steps:,} experiences each, " \
               f"evaluations included)"
    if steps >= PAPER_BUDGET:
        wall = float(np.mean([r.wall_s for r in runs])) / 3600.0
        ours = f"{wall:.2f} h for {steps:,} experiences; {measured}"
        hours = wall
    else:
        ours = f"{measured}: {PAPER_BUDGET:,} would take {hours:.2f} h (extrapolated)"
    verdict = (f"{AGREES}: {hours:.2f} h" if hours < PAPER_HOURS else f"{DIFFERS}: {hours:.2f} h") + \
        f" on {cores} cores (paper: {PAPER_CORES}). Not like for like: ours is a 3-DOF MMG model (surge, sway, " \
        f"yaw) in Taichi, the paper's a 6-DOF simulator; the rule compares only the wall time of {PAPER_BUDGET:,} " \
        f"experiences, evaluations included"
    return Claim(title, paper, ours, verdict, _runs_text(runs), figures)


def claim_sog(ctx: FigureContext) -> Claim:
    name = ctx.profile.transit_scenario
    lo_p, hi_p = PAPER_SOG_RANGE_MPS

    def judge(transits: TransitData) -> Judgement:
        sog = transits.column(name, "sog_mps")
        s = transits.summary(name)
        lo, hi = float(np.nanmin(sog)), float(np.nanmax(sog))
        close = abs(lo - lo_p) <= SOG_TOLERANCE_MPS and abs(hi - hi_p) <= SOG_TOLERANCE_MPS
        return close and succeeded(s), f"{lo:.2f}-{hi:.2f} m/s ({lo - lo_p:+.2f} / {hi - hi_p:+.2f}){_incomplete(s)}"

    return _transit_claim(ctx, f"Speed over ground in {name} varies between {lo_p} and {hi_p} m/s",
                          f"{lo_p}-{hi_p} m/s (Fig. 20)", ("fig20",),
                          f"a complete transit with both ends within {SOG_TOLERANCE_MPS} m/s of the paper's", judge)


def claim_rudder(ctx: FigureContext) -> Claim:
    name = ctx.profile.transit_scenario
    low, high = RUDDER_CHANGES_PER_MIN

    def judge(transits: TransitData) -> Judgement:
        s = transits.summary(name)
        per_min = float(s["rudder_changes_per_min"])
        text = (f"{per_min:.2f} changes/min ({s['rudder_changes']} in {s['duration_s']:.0f} s), mean |rudder| "
                f"{float(s['mean_abs_rudder_deg']):.1f} deg{' (borderline)' if low < per_min <= high else ''}"
                f"{_incomplete(s)}")
        return succeeded(s) and per_min <= high, text

    return _transit_claim(ctx, f"Rudder-command frequency is human-like in {name}",
                          "similar to a human-controlled maneuver (Fig. 19; no number given)", ("fig19",),
                          f"a complete transit with at most {high:g} command changes per minute (typical pilot "
                          f"practice, our assumption: fewer than ~{low:g}-{high:g}; above {low:g} is borderline)",
                          judge)


CLAIMS: tuple[Callable[[FigureContext], Claim], ...] = (
    claim_adoption, claim_convergence, claim_min_distance, claim_drift, claim_unseen, claim_throughput, claim_sog,
    claim_rudder)


def compute_claims(ctx: FigureContext) -> list[Claim]:
    return [fn(ctx) for fn in CLAIMS]
