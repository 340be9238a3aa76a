"""The results table: each claim of the paper, the paper's value, ours (computed from the runs and the
transits) and the run that produced it; written to ``README.md`` beside the figures.

A verdict is one of ``agrees``, ``DIFFERS`` or ``not available`` (inputs missing), with the rule that
decides it stated in the claim's row. Nothing of "ours" is typed in: every number comes from the loaded
metrics and the evaluation files.
"""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from algorithms.shared_settings import PAPER_BUDGET_EXPERIENCES
from navsim.files import atomic_write_text
from paper_figures.context import FigureContext, FigureOutput, MissingInputError
from paper_figures.fig_training import ADOPTION_FRACTION, adoption_steps, aggregate
from paper_figures.fig_transit import PAPER_DRIFT_LIMIT_DEG, PAPER_MIN_DISTANCE_M, PAPER_SOG_RANGE_MPS
from paper_figures.style import algo_label

AGREES, DIFFERS, MISSING = "agrees", "DIFFERS", "not available"
#: paper IV-D: 6e6 experiences in less than 1 h 30 min on 48 cores
PAPER_BUDGET, PAPER_HOURS, PAPER_CORES = PAPER_BUDGET_EXPERIENCES, 1.5, 48
#: SOG agreement rule: both ends of our range within this of the paper's
SOG_TOLERANCE_MPS = 0.3
#: human-like rudder: typical pilot practice (our assumption, unverified), "fewer than ~2-4 commands per minute"
RUDDER_CHANGES_PER_MIN = (2.0, 4.0)
#: convergence: experiences until the mean reward curve first reaches this share of its final level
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


def claim_adoption(ctx: FigureContext) -> Claim:
    pair = ("apex-dqn", "ppo")
    figures = ("fig15",)
    title = "Ape-X DQN reaches 95 % of the channel in E10 (periodic greedy evaluation) before PPO"
    paper = "Ape-X first (Fig. 15)"
    if not all(ctx.runs.get(a) for a in pair):
        return Claim(title, paper, "Ape-X or PPO runs missing", MISSING, "", figures)
    steps = adoption_steps(ctx, list(pair))
    parts, first = [], {}
    for algo in pair:
        runs = ctx.runs_of(algo)
        column = runs[0].eval_column
        best = max((float(np.nanmax(r.metrics[column])) if np.isfinite(r.metrics.get(column, [np.nan])).any()
                    else math.nan for r in runs), default=math.nan)
        hits = [v for v in steps[algo].values() if v is not None]
        first[algo] = min(hits) if hits else math.inf
        per_seed = "; ".join(f"s{s}: {_fmt_steps(v)}" for s, v in steps[algo].items())
        parts.append(f"{algo_label(algo)}: {len(hits)} of {len(runs)} seeds reached {ADOPTION_FRACTION:.0%} "
                     f"({per_seed}); best evaluation {best:.2f}")
    apex, ppo = first["apex-dqn"], first["ppo"]
    if math.isinf(apex) and math.isinf(ppo):
        verdict = f"{DIFFERS}: neither reached {ADOPTION_FRACTION:.0%} within the budget"
    elif apex < ppo:
        verdict = f"{AGREES}: Ape-X first at {_fmt_steps(apex)} experiences (PPO: {_fmt_steps(ppo)})"
    else:
        verdict = f"{DIFFERS}: PPO first at {_fmt_steps(ppo)} experiences (Ape-X: {_fmt_steps(apex)})"
    runs = ctx.runs_of("apex-dqn") + ctx.runs_of("ppo")
    return Claim(title, paper, ". ".join(parts), verdict, _runs_text(runs), figures)


def claim_convergence(ctx: FigureContext) -> Claim:
    title = "PPO converges more slowly than Ape-X DQN (average accumulated reward)"
    paper = "PPO displayed a slower convergence (Fig. 13)"
    figures = ("fig13",)
    if not (ctx.runs.get("apex-dqn") and ctx.runs.get("ppo")):
        return Claim(title, paper, "Ape-X or PPO runs missing", MISSING, "", figures)
    reach = {}
    parts = []
    for algo in ("apex-dqn", "ppo"):
        agg = aggregate(ctx.runs_of(algo), "reward_mean_100")
        mean = agg["mean"]
        if not len(mean):
            return Claim(title, paper, f"{algo_label(algo)} logged no episode", MISSING, "", figures)
        tail = mean[int(0.9 * len(mean)):]
        final = float(np.nanmean(tail))
        start = float(mean[0])
        level = start + CONVERGENCE_SHARE * (final - start)
        hits = np.flatnonzero(mean >= level) if final >= start else np.flatnonzero(mean <= level)
        reach[algo] = float(agg["env_steps"][hits[0]]) if len(hits) else math.inf
        parts.append(f"{algo_label(algo)}: final mean reward {final:.2f}, {CONVERGENCE_SHARE:.0%} of the rise from "
                     f"{start:.2f} reached at {_fmt_steps(reach[algo])} experiences")
    rule = f"(rule: experiences until the seed-mean curve covers {CONVERGENCE_SHARE:.0%} of its rise)"
    if reach["apex-dqn"] < reach["ppo"]:
        verdict = f"{AGREES}: Ape-X converges first {rule}"
    else:
        verdict = f"{DIFFERS}: PPO converges first or as fast {rule}"
    return Claim(title, paper, "; ".join(parts), verdict, _runs_text(ctx.runs_of("apex-dqn") + ctx.runs_of("ppo")),
                 figures)


def _transit(ctx: FigureContext):
    transits = ctx.transits
    if transits is None:
        raise MissingInputError("no transits")
    return transits


def _incomplete(summary: dict) -> str:
    if summary["reason"] == "channel_end":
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
    if s["reason"] != "channel_end":
        verdict = f"{DIFFERS}: the transit ended in {s['reason'].replace('_', ' ')}"
    elif low >= 0.5 * beam:
        verdict = (f"{AGREES} with the acceptance criterion (>= 0.5 beam = {0.5 * beam:.0f} m); the value differs "
                   f"from the paper's by {low - PAPER_MIN_DISTANCE_M:+.1f} m")
    else:
        verdict = f"{DIFFERS}: below 0.5 beam ({0.5 * beam:.0f} m)"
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
    verdict = AGREES if drift < PAPER_DRIFT_LIMIT_DEG and s["reason"] == "channel_end" else DIFFERS
    if drift >= PAPER_DRIFT_LIMIT_DEG:
        verdict += f": {drift:.2f} deg >= {PAPER_DRIFT_LIMIT_DEG:g} deg"
    elif s["reason"] != "channel_end":
        verdict += ": below the limit, but over an incomplete transit"
    return Claim(title, paper, ours, verdict, transits.policy_label, figures)


def claim_unseen(ctx: FigureContext) -> Claim:
    names = ctx.profile.unseen_scenarios
    title = f"All {len(names)} unseen scenarios reach the channel end"
    paper = f"all {len(names)} succeed (Figs. 21-23)"
    figures = ("fig21", "fig22", "fig23")
    try:
        transits = _transit(ctx)
    except MissingInputError:
        return Claim(title, paper, "transits not evaluated", MISSING, "", figures)
    failed = [(n, transits.summary(n)) for n in names if transits.summary(n)["reason"] != "channel_end"]
    ours = f"{len(names) - len(failed)} of {len(names)} reach the end"
    if failed:
        ours += "; " + ", ".join(f"{n}: {s['reason'].replace('_', ' ')} at {s['fraction_reached']:.0%}"
                                 for n, s in failed)
    verdict = AGREES if not failed else f"{DIFFERS}: {len(failed)} of {len(names)} did not reach the end"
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
        f" on {cores} cores (paper: {PAPER_CORES})"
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
    verdict = f"{AGREES} {rule}" if close and s["reason"] == "channel_end" else \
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
    if s["reason"] != "channel_end":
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


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _last_finite(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(finite[-1]) if len(finite) else math.nan


def _num(value: float, spec: str) -> str:
    return format(value, spec) if math.isfinite(value) else "n/a"


def _training_rows(ctx: FigureContext) -> list[str]:
    rows = ["| learner | run | experiences | wall time (s) | final reward (100-ep. mean) | last E10 evaluation | "
            "settings differing from the profile today |", "|---|---|---|---|---|---|---|"]
    for algo, runs in ctx.runs.items():
        for r in runs:
            reward = _last_finite(r.metrics.get("reward_mean_100", np.zeros(0)))
            evaluation = _last_finite(r.metrics.get(r.eval_column, np.zeros(0)))
            drift = "; ".join(r.config_drift) or "none"
            rows.append(f"| {algo_label(algo)} | `{r.run_dir}` | {r.env_steps:,} | {_num(r.wall_s, ',.0f')} | "
                        f"{_num(reward, '.2f')} | {_num(evaluation, '.2f')} | {_cell(drift)} |")
    return rows


def write_readme(ctx: FigureContext, outputs: Sequence[FigureOutput], specs: Sequence, path: Path) -> Path:
    """The results table and the figure gallery; figures are linked relative to ``path``."""
    claims = compute_claims(ctx)
    profile = ctx.profile
    lines = [
        "# Paper figures and results: reproduction of the Ape-X DQN channel-navigation paper",
        "",
        f"Written by `navsim figures --profile {profile.name}` on {time.strftime('%Y-%m-%d %H:%M')} "
        f"({platform.node()}, {os.cpu_count()} CPU cores, Python {platform.python_version()}). "
        f"Profile `{profile.name}`: {profile.description}.",
        "",
        "Every figure is drawn from the data file beside it (CSV or NPZ, computed by the command from the runs and "
        "evaluations listed here); nothing in this table is typed in. The channel is an approximate reconstruction "
        "and the currents are a synthetic pattern, not the paper's hydrodynamic model.",
        "",
        "## Claims of the paper",
        "",
        "| claim | paper | ours | verdict | produced by | figures |",
        "|---|---|---|---|---|---|",
    ]
    names = {o.key: o.png.name for o in outputs}
    for c in claims:
        figs = ", ".join(f"[{k}]({names[k]})" if k in names else k for k in c.figures)
        lines.append(f"| {_cell(c.claim)} | {_cell(c.paper)} | {_cell(c.ours)} | **{_cell(c.verdict)}** | "
                     f"{_cell(c.run)} | {figs} |")
    differing = [c for c in claims if c.verdict.startswith(DIFFERS)]
    missing = [c for c in claims if c.verdict.startswith(MISSING)]
    lines += ["", f"{len(claims) - len(differing) - len(missing)} of {len(claims)} claims agree, {len(differing)} "
              f"differ, {len(missing)} could not be computed."]
    if differing:
        lines.append("Differing: " + "; ".join(c.claim for c in differing) + ".")
    lines += ["", "## Runs", ""] + _training_rows(ctx)
    if ctx.transits is not None:
        t = ctx.transits
        lines += ["", "## Transits (Figs. 16-23)", "",
                  f"Policy {t.policy_label} from `{t.run_dir}`, full channel at dt = {t.dt:g} s; files "
                  f"`evaluation.csv`, `evaluation.npz`, `evaluation.json`.", "",
                  "| scenario | outcome | fraction | min margin (m) | at t (s) | max drift (deg) | "
                  "rudder changes/min |",
                  "|---|---|---|---|---|---|---|"]
        for name, s in zip(t.scenarios, t.summaries, strict=True):
            lines.append(f"| {name} | {s['reason'].replace('_', ' ')} | {s['fraction_reached']:.3f} | "
                         f"{s['min_margin_distance_m']:.1f} | {s['min_margin_at_t_s']:.0f} | "
                         f"{s['max_drift_deg']:.2f} | {s['rudder_changes_per_min']:.2f} |")
    lines += ["", "## Figures", ""]
    by_key = {o.key: o for o in outputs}
    for spec in specs:
        out = by_key.get(spec.key)
        if out is None:
            continue
        tag = "paper" if spec.paper else "beyond the paper"
        lines += [f"### {spec.key}: {spec.subject} ({tag})", "", out.caption, "",
                  f"![{spec.key}]({out.png.name})", "", f"Data: [`{out.data.name}`]({out.data.name})", ""]
    atomic_write_text(path, "\n".join(lines).rstrip() + "\n")
    return path
