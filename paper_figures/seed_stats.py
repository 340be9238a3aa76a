"""Seed statistics and the verdict rules of the paper's claims, fixed before the paper-budget runs (issue 31).

Ranking claims ("A converges / reaches 95 % before B"):

* A claim has several **readings**, reasonable readings of the paper's wording: the paper's own (behaviour-policy
  training reward, Fig. 13; the periodic greedy E10 evaluation, Fig. 15) and a greedy one (the periodic greedy
  evaluation over the training scenarios, ``select_fraction``). Each turns one run into one number (experiences
  until something happens; ``inf`` when it never does within the run: a censored value, slower than any finite one).
* Per learner a reading reports every seed's value, the seed **median** and a distribution-free interval of the
  median from the order statistics (:func:`median_interval`), with its exact coverage: with 5 seeds the seed range
  [min, max] covers the median with probability 1 - 2 / 2^5 = 93.75 %; with 3 seeds only 75 %. No interval is called
  95 % unless its coverage is at least that.
* Learners are compared by an **exact permutation test** of the Mann-Whitney rank statistic (mid-ranks, so ties and
  ``inf`` need no arithmetic), two-sided, over every split of the pooled runs (:func:`permutation_p`): 252 splits for
  5 runs against 5, whose smallest p is 2/252 = 0.008; 20 for 3 against 3, whose smallest p is 0.10 (a 3-seed
  comparison can never reach p < 0.05).
* A claim's readings are tested together at family level 0.05 with Holm's step-down correction. The claim **agrees**
  when every reading puts A first (A's mean rank lower) and at least one reading is significant after the
  correction; it **DIFFERS** when every reading puts B first (or level) and at least one is significant; otherwise
  it is **inconclusive**: the readings point different ways, or none is significant. Every reading's numbers and
  its own direction and p are shown whatever the verdict.

Transit claims (the final policy of every seed of the evaluation learner, Figs. 16-23): each seed meets the claim's
threshold or not; the claim **agrees** when every seed meets it, **DIFFERS** when no seed does, and is **partly**
met otherwise, with the count and every seed's margin. A seed whose transit could not be judged is "not assessed"
and never counts as meeting it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

AGREES, DIFFERS, INCONCLUSIVE, PARTLY = "agrees", "DIFFERS", "inconclusive", "partly"
NOT_ASSESSED = "not assessed"
#: the family-wise level of a ranking claim's readings (Holm) and the coverage an interval must reach to be
#: called 95 %
ALPHA = 0.05
CONFIDENCE = 0.95
#: exact enumeration up to this many splits; beyond it the test is refused (it never is at 5 + 5 or 6 + 6)
MAX_SPLITS = 200_000


# ------------------------------------------------------------------ the median and its interval
def _binomial_cdf_half(k: int, n: int) -> float:
    """P(Bin(n, 1/2) <= k)."""
    return sum(math.comb(n, i) for i in range(0, k + 1)) / 2.0**n


@dataclass(frozen=True)
class MedianInterval:
    """The seed median and the order-statistic interval [x_(k), x_(n+1-k)] with its exact coverage."""

    median: float
    low: float
    high: float
    coverage: float
    n: int


def median_interval(values: Sequence[float], confidence: float = CONFIDENCE) -> MedianInterval:
    """The median of ``values`` and the narrowest order-statistic interval whose coverage of the population median
    is at least ``confidence`` (distribution-free: 1 - 2 P(Bin(n, 1/2) <= k - 1)); where even the range falls short
    (n <= 5 at 95 %) the range [min, max] and its lower coverage. ``inf`` values sort last."""
    data = np.sort(np.asarray([float(v) for v in values], dtype=np.float64))
    n = int(data.size)
    if n == 0:
        return MedianInterval(math.nan, math.nan, math.nan, math.nan, 0)
    if n % 2:
        median = float(data[n // 2])
    else:
        lo, hi = float(data[n // 2 - 1]), float(data[n // 2])
        median = hi if math.isinf(lo) or math.isinf(hi) else 0.5 * (lo + hi)
    best_k = 1
    for k in range(1, n // 2 + 1):
        if 1.0 - 2.0 * _binomial_cdf_half(k - 1, n) >= confidence:
            best_k = k
    coverage = 1.0 - 2.0 * _binomial_cdf_half(best_k - 1, n) if n > 1 else 0.0
    return MedianInterval(median, float(data[best_k - 1]), float(data[n - best_k]), coverage, n)


# ------------------------------------------------------------------ the exact permutation test
def mid_ranks(values: Sequence[float]) -> np.ndarray:
    """Ranks 1..n of ``values`` with ties (``inf`` among them) given their mean rank."""
    data = np.asarray([float(v) for v in values], dtype=np.float64)
    order = np.argsort(data, kind="stable")
    ranks = np.empty(len(data), dtype=np.float64)
    sorted_values = data[order]
    start = 0
    while start < len(data):
        stop = start
        while stop + 1 < len(data) and sorted_values[stop + 1] == sorted_values[start]:
            stop += 1
        ranks[order[start:stop + 1]] = 0.5 * (start + stop) + 1.0
        start = stop + 1
    return ranks


def permutation_p(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided exact p of the rank-sum difference between ``a`` and ``b``: the share of all splits of the pooled
    values into groups of their sizes whose |mean rank of the first - mean rank of the second| is at least the
    observed one. NaN when either group is empty."""
    na, nb = len(a), len(b)
    if na == 0 or nb == 0:
        return math.nan
    n_splits = math.comb(na + nb, na)
    if n_splits > MAX_SPLITS:
        raise ValueError(f"{n_splits:,} splits of {na} + {nb} runs: more than the exact test enumerates")
    ranks = mid_ranks([*a, *b])
    total = float(ranks.sum())

    def gap(first_sum: float) -> float:
        return abs(first_sum / na - (total - first_sum) / nb)

    observed = gap(float(ranks[:na].sum()))
    extreme = sum(gap(float(ranks[list(idx)].sum())) >= observed - 1e-9
                  for idx in itertools.combinations(range(na + nb), na))
    return extreme / n_splits


def holm_significant(p_values: Sequence[float], alpha: float = ALPHA) -> list[bool]:
    """Holm's step-down test of a family: which hypotheses are rejected at family-wise level ``alpha`` (NaN never)."""
    order = sorted(range(len(p_values)), key=lambda i: (math.isnan(p_values[i]), p_values[i]))
    rejected = [False] * len(p_values)
    m = len(p_values)
    for step, i in enumerate(order):
        p = p_values[i]
        if math.isnan(p) or p > alpha / (m - step):
            break
        rejected[i] = True
    return rejected


# ------------------------------------------------------------------ readings and the ranking verdict
@dataclass(frozen=True)
class Rule:
    """One reading of a ranking claim: a per-run number, lower is earlier (better)."""

    name: str
    description: str
    per_run: Callable[[object], float]
    unit: str = "experiences"
    #: "paper" (the paper's own measure) or "greedy" (the greedy policy's periodic evaluation)
    kind: str = "paper"


@dataclass(frozen=True)
class RuleResult:
    rule: Rule
    values_a: tuple[float, ...]
    values_b: tuple[float, ...]
    a: MedianInterval
    b: MedianInterval
    p: float

    @property
    def direction(self) -> int:
        """-1: A first (A's mean rank lower), +1: B first, 0: level."""
        ranks = mid_ranks([*self.values_a, *self.values_b])
        na = len(self.values_a)
        gap = float(np.mean(ranks[:na]) - np.mean(ranks[na:]))
        return 0 if abs(gap) < 1e-9 else (-1 if gap < 0 else 1)

    @property
    def a_first(self) -> bool:
        return self.direction < 0


def apply_rule(rule: Rule, runs_a: Sequence[object], runs_b: Sequence[object]) -> RuleResult:
    values_a = tuple(float(rule.per_run(r)) for r in runs_a)
    values_b = tuple(float(rule.per_run(r)) for r in runs_b)
    return RuleResult(rule, values_a, values_b, median_interval(values_a), median_interval(values_b),
                      permutation_p(values_a, values_b))


def ranking_verdict(results: Sequence[RuleResult], alpha: float = ALPHA) -> tuple[str, list[bool]]:
    """(AGREES, DIFFERS or INCONCLUSIVE for the claim "A first", each reading's Holm significance)."""
    if not results:
        return INCONCLUSIVE, []
    significant = holm_significant([r.p for r in results], alpha)
    directions = {r.direction for r in results}
    if not any(significant):
        return INCONCLUSIVE, significant
    if directions == {-1}:
        return AGREES, significant
    if directions <= {0, 1}:
        return DIFFERS, significant
    return INCONCLUSIVE, significant


# ------------------------------------------------------------------ transit claims over seeds
def seeds_verdict(meets: Sequence[bool | None]) -> str:
    """AGREES when every seed meets the claim, DIFFERS when none does, PARTLY otherwise; NOT_ASSESSED when no seed
    could be judged. A seed not judged (None) never counts as meeting it."""
    if not meets or all(m is None for m in meets):
        return NOT_ASSESSED
    met = sum(m is True for m in meets)
    if met == len(meets):
        return AGREES
    return DIFFERS if met == 0 else PARTLY


# ------------------------------------------------------------------ formatting and curve readings
def fmt_value(value: float, unit: str) -> str:
    if not math.isfinite(value):
        return "never"
    if unit == "s":
        return f"{value:,.0f} s"
    if unit == "experiences":
        return f"{value:,.0f}"
    return f"{value:.2f}"


def fmt_median_interval(stats: MedianInterval, unit: str) -> str:
    """``median [low-high, a 93.8 % interval of the median]``; one seed: its value alone."""
    if stats.n <= 1:
        return f"{fmt_value(stats.median, unit)} (one seed)"
    return (f"{fmt_value(stats.median, unit)} [{fmt_value(stats.low, unit)}-{fmt_value(stats.high, unit)}, a "
            f"{100 * stats.coverage:.1f} % interval of the median]")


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
