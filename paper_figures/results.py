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

from algorithms.shared_settings import PAPER_BUDGET_EXPERIENCES
from algorithms.trainer import ADOPTION_FRACTION
from paper_figures.context import FigureContext, MissingInputError
from paper_figures.fig_transit import PAPER_DRIFT_LIMIT_DEG, PAPER_MIN_DISTANCE_M, PAPER_SOG_RANGE_MPS
from paper_figures.seed_stats import (
    AGREES,
    DIFFERS,
    Rule,
    RuleResult,
    apply_rule,
    first_time,
    fmt_median_ci,
    fmt_value,
    median_ci,
    ranking_verdict,
    sustained_time,
)
from paper_figures.style import algo_label
from paper_figures.transits import succeeded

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
        Rule("first", f"experiences until the first periodic evaluation >= {level:.0%} (the paper's wording)",
             lambda r: first_time(*_curve(r, column), level)),
        Rule("sustained", f"experiences from which every later evaluation stays >= {level:.0%} (adoptable for good)",
             lambda r: sustained_time(*_curve(r, column), level)),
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
        Rule("own rise", f"experiences until the run's reward covers {share:.0%} of its own rise (start to the mean "
                         f"of its last 10 %)", own_rise),
        Rule("common level", f"experiences until the run's reward reaches {common:.2f}: {share:.0%} of the way from "
                             f"the median start ({start:.2f}) to the lower learner's median final reward "
                             f"({finals:.2f})", lambda r: first_time(*_curve(r, "reward_mean_100"), common)),
    )


def _rule_text(result: RuleResult, label_a: str, label_b: str) -> str:
    unit = result.rule.unit
    seeds_a = ", ".join(fmt_value(v, unit) for v in result.values_a)
    seeds_b = ", ".join(fmt_value(v, unit) for v in result.values_b)
    return (f"rule '{result.rule.name}' ({result.rule.description}): {label_a} median "
            f"{fmt_median_ci(result.a, unit)} (seeds {seeds_a}); {label_b} {fmt_median_ci(result.b, unit)} "
            f"(seeds {seeds_b}); {'separated' if result.separated else 'CIs overlap'}")


def _ranking_claim(title: str, paper: str, figures: tuple[str, ...], results: list[RuleResult], extra: str,
                   runs) -> Claim:
    label_a, label_b = algo_label("apex-dqn"), algo_label("ppo")
    verdict = ranking_verdict(results)
    firsts = ", ".join(f"'{r.rule.name}': {'Ape-X' if r.a_first else 'PPO'} first" for r in results)
    if verdict == AGREES:
        reason = "every rule puts Ape-X first and at least one separates the seeds"
    elif verdict == DIFFERS:
        reason = "every rule puts PPO first (or level) and at least one separates the seeds"
    elif len({r.a_first for r in results}) > 1:
        reason = "the rules disagree"
    else:
        reason = "no rule separates the learners beyond their seed spread (the CIs overlap)"
    ours = " | ".join(_rule_text(r, label_a, label_b) for r in results) + (f" | {extra}" if extra else "")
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
    title = "PPO converges more slowly than Ape-X DQN (average accumulated reward)"
    paper = "PPO displayed a slower convergence (Fig. 13)"
    figures = ("fig13",)
    if not (ctx.runs.get("apex-dqn") and ctx.runs.get("ppo")):
        return Claim(title, paper, "Ape-X or PPO runs missing", MISSING, "", figures)
    runs_a, runs_b = ctx.runs_of("apex-dqn"), ctx.runs_of("ppo")
    results = [apply_rule(rule, runs_a, runs_b) for rule in convergence_rules(runs_a, runs_b)]
    finals = "; ".join(f"final reward (mean of the last 10 %), {algo_label(a)}: median "
                       f"{fmt_median_ci(median_ci([final_reward(r) for r in ctx.runs_of(a)]), '')}"
                       for a in ("apex-dqn", "ppo"))
    return _ranking_claim(title, paper, figures, results, finals, runs_a + runs_b)


def _transit(ctx: FigureContext):
    transits = ctx.transits
    if transits is None:
        raise MissingInputError("no transits")
    return transits


def _incomplete(summary: dict) -> str:
    if succeeded(summary):
        return ""
    return (f" (the transit did not reach the channel end: {summary['reason'].replace('_', ' ')} at "
            f"{summary['fraction_reached']:.0%} of the channel, so only the part sailed counts)")


def claim_min_distance(ctx: FigureContext) -> Claim:
    name = ctx.profile.transit_scenario
    title = f"Minimum hull-to-margin distance in {name} is acceptable (0.5-1 beam)"
    paper = f"{PAPER_MIN_DISTANCE_M:.0f} m at t = 1200 s in the first curve (Fig. 17)"
    figures = ("fig17", "fig16")
    try:
        transits = _transit(ctx)
    except MissingInputError:
        return Claim(title, paper, "transits not evaluated", MISSING, "", figures)
    s = transits.summary(name)
    beam = float(ctx.vessel.beam_m)
    low, at = float(s["min_margin_distance_m"]), float(s["min_margin_at_t_s"])
    ours = f"{low:.1f} m ({low / beam:.2f} beam) at t = {at:.0f} s{_incomplete(s)}"
    if not succeeded(s):
        verdict = f"{DIFFERS}: the transit ended in {s['reason'].replace('_', ' ')}"
    elif low >= SAFE_MARGIN_BEAMS * beam:
        verdict = (f"{AGREES} with the acceptance criterion (>= {SAFE_MARGIN_BEAMS:g} beam = "
                   f"{SAFE_MARGIN_BEAMS * beam:.0f} m); the value differs from the paper's by "
                   f"{low - PAPER_MIN_DISTANCE_M:+.1f} m")
    else:
        verdict = f"{DIFFERS}: below {SAFE_MARGIN_BEAMS:g} beam ({SAFE_MARGIN_BEAMS * beam:.0f} m)"
    return Claim(title, paper, ours, verdict, transits.policy_label, figures)


def claim_drift(ctx: FigureContext) -> Claim:
    name = ctx.profile.transit_scenario
    title = f"Drift angle below {PAPER_DRIFT_LIMIT_DEG:g} deg in {name}"
    paper = f"< {PAPER_DRIFT_LIMIT_DEG:g} deg (Fig. 18)"
    figures = ("fig18",)
    try:
        transits = _transit(ctx)
    except MissingInputError:
        return Claim(title, paper, "transits not evaluated", MISSING, "", figures)
    s = transits.summary(name)
    drift = float(s["max_drift_deg"])
    ours = f"max |drift| {drift:.2f} deg{_incomplete(s)}"
    verdict = AGREES if drift < PAPER_DRIFT_LIMIT_DEG and succeeded(s) else DIFFERS
    if drift >= PAPER_DRIFT_LIMIT_DEG:
        verdict += f": {drift:.2f} deg >= {PAPER_DRIFT_LIMIT_DEG:g} deg"
    elif not succeeded(s):
        verdict += ": below the limit, but over an incomplete transit"
    return Claim(title, paper, ours, verdict, transits.policy_label, figures)


def claim_unseen(ctx: FigureContext) -> Claim:
    names = ctx.profile.unseen_scenarios
    title = f"All {len(names)} unseen scenarios are sailed to the channel end with a safe distance"
    paper = f"all {len(names)} succeed with a safe distance to the margins (Figs. 21-23)"
    figures = ("fig21", "fig22", "fig23")
    try:
        transits = _transit(ctx)
    except MissingInputError:
        return Claim(title, paper, "transits not evaluated", MISSING, "", figures)
    safe = SAFE_MARGIN_BEAMS * float(ctx.vessel.beam_m)
    parts, both = [], 0
    for name in names:
        s = transits.summary(name)
        end = succeeded(s)
        margin = float(s["min_margin_distance_m"])
        ok = end and margin >= safe
        both += ok
        outcome = "end" if end else f"{s['reason'].replace('_', ' ')} at {s['fraction_reached']:.0%}"
        parts.append(f"{name}: {outcome}, min margin {margin:.1f} m{'' if margin >= safe else ' (< 0.5 beam)'}")
    ours = f"{both} of {len(names)} reach the end keeping >= {SAFE_MARGIN_BEAMS:g} beam ({safe:.0f} m): " + \
        "; ".join(parts)
    rule = f"(rule: each of the {len(names)} reaches the channel end and keeps >= {SAFE_MARGIN_BEAMS:g} beam)"
    verdict = f"{AGREES} {rule}" if both == len(names) else \
        f"{DIFFERS}: {len(names) - both} of {len(names)} do not {rule}"
    return Claim(title, paper, ours, verdict, transits.policy_label, figures)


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
    title = f"Speed over ground in {name} varies between {lo_p} and {hi_p} m/s"
    paper = f"{lo_p}-{hi_p} m/s (Fig. 20)"
    figures = ("fig20",)
    try:
        transits = _transit(ctx)
    except MissingInputError:
        return Claim(title, paper, "transits not evaluated", MISSING, "", figures)
    sog = transits.column(name, "sog_mps")
    s = transits.summary(name)
    lo, hi = float(np.nanmin(sog)), float(np.nanmax(sog))
    ours = f"{lo:.2f}-{hi:.2f} m/s{_incomplete(s)}"
    close = abs(lo - lo_p) <= SOG_TOLERANCE_MPS and abs(hi - hi_p) <= SOG_TOLERANCE_MPS
    rule = f"(rule: both ends within {SOG_TOLERANCE_MPS} m/s)"
    verdict = f"{AGREES} {rule}" if close and succeeded(s) else \
        f"{DIFFERS}: {lo - lo_p:+.2f} / {hi - hi_p:+.2f} m/s at the ends {rule}"
    return Claim(title, paper, ours, verdict, transits.policy_label, figures)


def claim_rudder(ctx: FigureContext) -> Claim:
    name = ctx.profile.transit_scenario
    title = f"Rudder-command frequency is human-like in {name}"
    paper = "similar to a human-controlled maneuver (Fig. 19; no number given)"
    figures = ("fig19",)
    try:
        transits = _transit(ctx)
    except MissingInputError:
        return Claim(title, paper, "transits not evaluated", MISSING, "", figures)
    s = transits.summary(name)
    per_min = float(s["rudder_changes_per_min"])
    interval = 60.0 / per_min if per_min > 0 else math.inf
    ours = (f"{per_min:.2f} command changes/min ({s['rudder_changes']} in {s['duration_s']:.0f} s, one every "
            f"{interval:.0f} s), mean |rudder| {float(s['mean_abs_rudder_deg']):.1f} deg{_incomplete(s)}")
    low, high = RUDDER_CHANGES_PER_MIN
    rule = f"(typical pilot practice, our assumption: fewer than ~{low:g}-{high:g} commands per minute)"
    if not succeeded(s):
        verdict = f"{DIFFERS}: the transit ended in {s['reason'].replace('_', ' ')}, no full maneuver to judge {rule}"
    elif per_min <= low:
        verdict = f"{AGREES} {rule}"
    elif per_min <= high:
        verdict = f"{AGREES}, borderline: {per_min:.2f}/min is inside the {low:g}-{high:g} range {rule}"
    else:
        verdict = f"{DIFFERS}: {per_min:.2f}/min {rule}"
    return Claim(title, paper, ours, verdict, transits.policy_label, figures)


CLAIMS: tuple[Callable[[FigureContext], Claim], ...] = (
    claim_adoption, claim_convergence, claim_min_distance, claim_drift, claim_unseen, claim_throughput, claim_sog,
    claim_rudder)


def compute_claims(ctx: FigureContext) -> list[Claim]:
    return [fn(ctx) for fn in CLAIMS]
