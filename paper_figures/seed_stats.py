"""Seed statistics and the verdict rule of every ranking claim ("A converges / reaches 95 % before B").

Written before the runs were read (issue: honest reproduction), and stated in the results table:

* Each ranking claim has two or more **rules**, reasonable readings of the paper's wording; each rule turns one
  run into one number (experiences or seconds until something happens; ``inf`` when it never does within the
  run, a censored value that counts as slower than any finite one).
* A rule compares the two learners by their **seed medians**, each with a 95 % percentile-bootstrap confidence
  interval of the median over seeds (seeds resampled with replacement, 9,999 resamples, a fixed seed: the
  percentile method of ``scipy.stats.bootstrap``, done by index so that runs that never got there, ``inf``,
  need no arithmetic). A rule
  **separates** the learners when the two intervals do not overlap.
* The claim **agrees** when every rule puts A first and at least one separates them; it **DIFFERS** when every
  rule puts B first (or level) and at least one separates them; otherwise it is **inconclusive**: the rules
  disagree with each other, or no rule separates the learners beyond their seed spread. An inconclusive verdict
  shows every rule's numbers.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

AGREES, DIFFERS, INCONCLUSIVE = "agrees", "DIFFERS", "inconclusive"
CONFIDENCE = 0.95
N_RESAMPLES = 9_999
BOOTSTRAP_SEED = 0


def median_ci(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """(median, low, high): the seed median and its percentile-bootstrap interval. ``inf`` values (never
    reached) take part as the largest; one value, or equal values, give a zero-width interval."""
    data = np.asarray([float(v) for v in values], dtype=np.float64)
    if data.size == 0:
        return math.nan, math.nan, math.nan
    median = float(np.median(data))
    if data.size == 1 or np.all(data == data[0]):
        return median, median, median
    # resample by index so inf values need no arithmetic: the median of a resample of sorted data
    order = np.sort(data)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    picks = np.sort(rng.integers(0, data.size, size=(N_RESAMPLES, data.size)), axis=1)
    n = data.size
    if n % 2:
        medians = order[picks[:, n // 2]]
    else:
        lo_v, hi_v = order[picks[:, n // 2 - 1]], order[picks[:, n // 2]]
        with np.errstate(invalid="ignore"):
            medians = np.where(np.isinf(lo_v) | np.isinf(hi_v), np.maximum(lo_v, hi_v), 0.5 * (lo_v + hi_v))
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(medians, [alpha, 1.0 - alpha], method="inverted_cdf")
    return median, float(low), float(high)


def iqr(values: Sequence[float]) -> tuple[float, float]:
    """The interquartile range (25th, 75th percentile) over seeds; inf values sort last."""
    data = np.sort(np.asarray([float(v) for v in values], dtype=np.float64))
    if data.size == 0:
        return math.nan, math.nan
    return (float(np.quantile(data, 0.25, method="inverted_cdf")),
            float(np.quantile(data, 0.75, method="inverted_cdf")))


@dataclass(frozen=True)
class Rule:
    """One reading of a ranking claim: a per-run number, lower is earlier (better)."""

    name: str
    description: str
    per_run: Callable[[object], float]
    unit: str = "experiences"


@dataclass(frozen=True)
class RuleResult:
    rule: Rule
    values_a: tuple[float, ...]
    values_b: tuple[float, ...]
    a: tuple[float, float, float]  # median, CI low, CI high
    b: tuple[float, float, float]

    @property
    def a_first(self) -> bool:
        return self.a[0] < self.b[0]

    @property
    def separated(self) -> bool:
        """The two medians' confidence intervals do not overlap."""
        return self.a[2] < self.b[1] or self.b[2] < self.a[1]


def apply_rule(rule: Rule, runs_a: Sequence[object], runs_b: Sequence[object]) -> RuleResult:
    values_a = tuple(float(rule.per_run(r)) for r in runs_a)
    values_b = tuple(float(rule.per_run(r)) for r in runs_b)
    return RuleResult(rule, values_a, values_b, median_ci(values_a), median_ci(values_b))


def ranking_verdict(results: Sequence[RuleResult]) -> str:
    """AGREES, DIFFERS or INCONCLUSIVE for the claim "A first" (module docstring)."""
    if not results:
        return INCONCLUSIVE
    directions = {r.a_first for r in results}
    if len(directions) > 1 or not any(r.separated for r in results):
        return INCONCLUSIVE
    return AGREES if directions == {True} else DIFFERS


def fmt_value(value: float, unit: str) -> str:
    if not math.isfinite(value):
        return "never"
    if unit == "s":
        return f"{value:,.0f} s"
    if unit == "experiences":
        return f"{value:,.0f}"
    return f"{value:.2f}"


def fmt_median_ci(stats: tuple[float, float, float], unit: str) -> str:
    median, low, high = stats
    return f"{fmt_value(median, unit)} [95 % CI {fmt_value(low, unit)}-{fmt_value(high, unit)}]"


def first_time(x: np.ndarray, y: np.ndarray, level: float, *, below: bool = False) -> float:
    """x at the first finite y >= level (``below``: <= level); inf when never."""
    y = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(y) & ((y <= level) if below else (y >= level))
    hits = np.flatnonzero(ok)
    return float(np.asarray(x)[hits[0]]) if len(hits) else math.inf


def sustained_time(x: np.ndarray, y: np.ndarray, level: float) -> float:
    """x at the first evaluation from which every later finite y stays >= level; inf when the last is below."""
    y = np.asarray(y, dtype=np.float64)
    finite = np.flatnonzero(np.isfinite(y))
    if not len(finite) or y[finite[-1]] < level:
        return math.inf
    below = finite[y[finite] < level]
    after = finite[finite > below[-1]] if len(below) else finite
    return float(np.asarray(x)[after[0]])
