"""What ``navsim figures`` trains: the ``quick``, ``session``, ``paper-core`` and ``paper`` profiles, as data, and
their time estimate.

A :class:`Profile` lists, per learner, the seeds, the budget in experiences and the ``settings`` handed to
:func:`algorithms.runner.resolve_config`; run directories are ``<runs>/<algo>-s<seed>``. What each profile holds
and why: see docs/design_notes.md, "The figure profiles".
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from algorithms.common.schedules import PAPER_EPSILON_DECAY_STEPS
from algorithms.registry import get_learner_class
from algorithms.shared_settings import PAPER_BUDGET_EXPERIENCES, PAPER_TARGET_UPDATE_EXPERIENCES
from navsim.timing import EVAL_DT_S
from paper_figures.tuning import chosen_settings

#: The Table 4 wind variants of E08 (paper Fig. 21) and the other unseen scenarios (Fig. 22).
WIND_VARIANTS = ("E08WM20-", "E08WM20+", "E08WD250", "E08WD290")
OTHER_UNSEEN = ("F05", "E10", "E05", "E06")


@dataclass(frozen=True)
class AlgoPlan:
    """One learner of a profile: its seeds, budget (None: the learner's ``default_steps``) and settings."""

    algo: str
    seeds: tuple[int, ...]
    steps: int | None = None
    settings: dict[str, str] = field(default_factory=dict)

    def budget(self) -> int:
        """Experiences per run: ``steps``, else the learner's ``default_steps``, else the run default (6e6)."""
        if self.steps is not None:
            return int(self.steps)
        default = getattr(get_learner_class(self.algo), "default_steps", None)
        if default is not None:
            return int(default)
        from algorithms.run_config import RunConfig

        return int(RunConfig().steps)


@dataclass(frozen=True)
class Profile:
    """A set of runs and the evaluations drawn from them."""

    name: str
    description: str
    algos: tuple[AlgoPlan, ...]
    #: run settings shared by every learner of the profile (``resolve_config`` settings)
    run_settings: dict[str, str] = field(default_factory=dict)
    #: the learner whose first seed is evaluated for Figs. 16-23
    evaluation_algo: str = "apex-dqn"
    transit_scenario: str = "E08"
    wind_variants: tuple[str, ...] = WIND_VARIANTS
    other_scenarios: tuple[str, ...] = OTHER_UNSEEN
    #: Fig. 11 panels: the flood and the ebb scenario whose current is drawn
    flood_scenario: str = "F08"
    ebb_scenario: str = "E08"
    eval_dt: float = EVAL_DT_S  # paper IV-C: Delta T_eval

    def plan_for(self, algo: str) -> AlgoPlan:
        for plan in self.algos:
            if plan.algo == algo:
                return plan
        raise KeyError(f"profile {self.name!r} has no learner {algo!r}; it has {', '.join(self.algo_names)}")

    @property
    def algo_names(self) -> tuple[str, ...]:
        return tuple(p.algo for p in self.algos)

    @property
    def unseen_scenarios(self) -> tuple[str, ...]:
        """The eight scenarios not seen in training (Fig. 23 order: F05, E10, E05, E06, then Table 4)."""
        return self.other_scenarios + self.wind_variants

    @property
    def evaluation_scenarios(self) -> tuple[str, ...]:
        return (self.transit_scenario, *self.unseen_scenarios)

    def settings_for(self, plan: AlgoPlan) -> dict[str, str]:
        return {**self.run_settings, **plan.settings}


def schedules_for(budget: int) -> dict[str, str]:
    """Ape-X's (and the SB3 DQN peer's) budget-bound settings for a run of ``budget`` experiences: epsilon's decay
    (2e6 of the paper's 6e6, Fig. 12) and the target period (8e5 collected experiences of 6e6, IV-C) shortened in
    proportion, so a shorter run makes the paper's 7 target copies and explores over the same share."""
    share = budget / PAPER_BUDGET_EXPERIENCES
    return {"epsilon_decay_steps": str(round(PAPER_EPSILON_DECAY_STEPS * share)),
            "target_update_every": str(round(PAPER_TARGET_UPDATE_EXPERIENCES * share)),
            "target_update_unit": "experiences"}


#: the paper's own schedules (the learners' defaults), stated in the profiles that run the paper's budget
PAPER_SCHEDULES = schedules_for(PAPER_BUDGET_EXPERIENCES)
#: the comparison's seeds at the paper's budget: 5, the fewest for which an exact permutation test of 5 runs
#: against 5 can reach p < 0.05 (the smallest two-sided p is 2/252) and the seed range covers the median with
#: 94 % (paper_figures/seed_stats.py)
PAPER_SEEDS = (0, 1, 2, 3, 4)

PAPER = Profile(
    name="paper",
    description="paper IV-D at 6e6 experiences on E04/E08/F04/F08 with 5 seeds (the paper ran 3 trials) of Ape-X "
                "DQN, PPO and the outside peers SB3 DQN and SB3 PPO at the same budget; baselines beyond the "
                "paper (FQI, tabular Q-learning, autopilot) at their default budgets, 3 seeds each (a day or more "
                "on 2 cores)",
    algos=(
        AlgoPlan("apex-dqn", PAPER_SEEDS, PAPER_BUDGET_EXPERIENCES,
                 {**PAPER_SCHEDULES, **chosen_settings("apex-dqn", "paper")}),
        AlgoPlan("ppo", PAPER_SEEDS, PAPER_BUDGET_EXPERIENCES, chosen_settings("ppo", "paper")),
        AlgoPlan("sb3-dqn", PAPER_SEEDS, PAPER_BUDGET_EXPERIENCES, PAPER_SCHEDULES),
        AlgoPlan("sb3-ppo", PAPER_SEEDS, PAPER_BUDGET_EXPERIENCES),
        AlgoPlan("fqi", (0, 1, 2)),
        AlgoPlan("q-learning", (0, 1, 2)),
        AlgoPlan("autopilot", (0, 1, 2)),
    ),
)

QUICK = Profile(
    name="quick",
    description="smoke test of the whole pipeline: tiny budgets with 8 vessels, E10 evaluation every 2 "
                "iterations; numbers say nothing about the paper's claims",
    algos=(
        AlgoPlan("apex-dqn", (0, 1), 6_000, {"mode": "sync", "learning_starts": "1000", "n_actors": "2"}),
        AlgoPlan("ppo", (0, 1), 6_000),
        AlgoPlan("fqi", (0,), 4_000, {"round_steps": "2000", "n_regression_iterations": "5", "n_estimators": "10",
                                      "n_jobs": "1"}),
        AlgoPlan("q-learning", (0, 1), 6_000),
        AlgoPlan("autopilot", (0,), 4_000, {"population": "2", "search_max_steps": "200"}),
    ),
    run_settings={"n_vessels": "8", "eval_every_iterations": "2", "checkpoint_every_iterations": "5"},
)

#: The outside peers' budget in paper-core: the largest that fits its 150 min beside 5 + 5 paper-budget runs
PAPER_CORE_PEER_BUDGET = {"sb3-dqn": 2_000_000, "sb3-ppo": 500_000}
PAPER_CORE = Profile(
    name="paper-core",
    description="the committed results: the paper's IV-D comparison at its budget, Ape-X DQN and PPO 5 seeds x "
                "6e6 experiences each (epsilon over 2e6, a target copy every 8e5 experiences, as the paper), "
                "the outside peers SB3 DQN (2e6) and SB3 PPO (5e5) 3 seeds each (the largest budgets that fit "
                "150 min on 2 cores), one seed each of FQI (6e4 experiences, 2 collection rounds of 3e4, 20 "
                "regressions), tabular Q-learning (6e6) and the autopilot (1e6)",
    algos=(
        AlgoPlan("apex-dqn", PAPER_SEEDS, PAPER_BUDGET_EXPERIENCES,
                 {**PAPER_SCHEDULES, **chosen_settings("apex-dqn", "paper-core")}),
        AlgoPlan("ppo", PAPER_SEEDS, PAPER_BUDGET_EXPERIENCES, chosen_settings("ppo", "paper-core")),
        AlgoPlan("sb3-dqn", (0, 1, 2), PAPER_CORE_PEER_BUDGET["sb3-dqn"], PAPER_SCHEDULES),
        AlgoPlan("sb3-ppo", (0, 1, 2), PAPER_CORE_PEER_BUDGET["sb3-ppo"]),
        AlgoPlan("fqi", (0,), 60_000, {"round_steps": "30000", "n_regression_iterations": "20"}),
        AlgoPlan("q-learning", (0,), PAPER_BUDGET_EXPERIENCES, {"eval_every_iterations": "200"}),
        AlgoPlan("autopilot", (0,)),
    ),
)

#: The session profile's budget: a sixth of the paper's 6e6 experiences per run.
SESSION_BUDGET = 1_000_000
#: epsilon over the first third of the budget and a target copy every 8e5 / 6 experiences, as the paper's schedules
SESSION_SCHEDULES = schedules_for(SESSION_BUDGET)
#: The peers train longer than Ape-X so that their curves cover both Ape-X's experience budget and its wall time
#: (SB3 DQN collects about 3x faster here than Ape-X; SB3 PPO more slowly, so its budget is the same).
SESSION_PEER_BUDGET = {"sb3-dqn": 4 * SESSION_BUDGET, "sb3-ppo": SESSION_BUDGET}
SESSION = Profile(
    name="session",
    description="the quick check: Ape-X DQN, PPO and the outside peers SB3 DQN and SB3 PPO, "
                "3 seeds x 1e6 experiences (a sixth of the paper's budget; epsilon and the target period a sixth of "
                "the paper's; SB3 DQN "
                "to 4e6 so its curve covers Ape-X's wall time), on E04/E08/F04/F08; one seed each of FQI (6e4 "
                "experiences), tabular Q-learning (1e6) and the autopilot (1e6)",
    algos=(
        AlgoPlan("apex-dqn", (0, 1, 2), SESSION_BUDGET,
                 {**SESSION_SCHEDULES, **chosen_settings("apex-dqn", "session")}),
        AlgoPlan("ppo", (0, 1, 2), SESSION_BUDGET, chosen_settings("ppo", "session")),
        AlgoPlan("sb3-dqn", (0, 1, 2), SESSION_PEER_BUDGET["sb3-dqn"], SESSION_SCHEDULES),
        AlgoPlan("sb3-ppo", (0, 1, 2), SESSION_PEER_BUDGET["sb3-ppo"]),
        AlgoPlan("fqi", (0,), 60_000, {"round_steps": "30000", "n_regression_iterations": "20"}),
        AlgoPlan("q-learning", (0,), SESSION_BUDGET, {"eval_every_iterations": "200"}),
        AlgoPlan("autopilot", (0,)),
    ),
)

PROFILES: dict[str, Profile] = {p.name: p for p in (QUICK, SESSION, PAPER, PAPER_CORE)}
#: Where ``navsim figures`` writes the figures of the paper-scale profiles (the committed outputs).
OUTPUT_DIR = Path("paper_figures") / "output"


# ------------------------------------------------------------------ time estimate
@dataclass(frozen=True)
class Throughput:
    """Measured training speed of one learner under a profile: experiences per second, wall clock."""

    experiences_per_s: float
    source: str
    #: whether the measured run evaluated in E10 as often as the profile does (else :data:`EVAL_S` is added)
    eval_included: bool = True


#: Measured on this project's 2-core development machine (host "vm"), E10 evaluation at dt = 0.1 s every
#: 10 iterations included where the run had it; from the run directories named (metrics.csv, last row).
#: Used only when no existing run has exactly the settings the profile resolves today (see
#: paper_figures.figure_runs.estimates, which prefers such a run's measured speed).
MEASURED_CORES = 2
#: the SB3 peers' speeds, measured in the session profile's runs and used for the paper profile too
SB3_DQN_SPEED = Throughput(3 * 4_000_768 / 746.4, "runs/figures-session/sb3-dqn-s0..2: 4,000,768 experiences in "
                                                  "233-279 s each")
SB3_PPO_SPEED = Throughput(3 * 1_000_448 / 881.0, "runs/figures-session/sb3-ppo-s0..2: 1,000,448 experiences in "
                                                  "284-300 s each")
THROUGHPUT: dict[tuple[str, str], Throughput] = {
    # measured 2026-12-25 by the paper-core tuning runs (issue 31; current code, 6e6 experiences, evaluations
    # included; the machine shared with tests part of the time)
    ("paper-core", "apex-dqn"): Throughput(6_000_640 / 495.4, "runs/figures-paper-core/tuning/apex-dqn-c1-s100: "
                                           "6,000,640 experiences in 495 s (replay ratio 8)"),
    ("paper-core", "ppo"): Throughput(6_000_640 / 887.9, "runs/figures-paper-core/tuning/ppo-c0-s100: 6,000,640 "
                                      "experiences in 888 s (10 epochs)"),
    ("paper-core", "fqi"): Throughput(60_416 / 166.1, "runs/figures-session/fqi-s0: 60,416 experiences in 166 s "
                                      "(the same settings)"),
    ("paper", "fqi"): Throughput(60_416 / 580.1, "runs/fqi-paper4-s0: 60,416 experiences in 580 s (rounds of "
                                                 "30,000; the regressions grow with the data set, so rough)"),
    ("paper", "q-learning"): Throughput(6_000_640 / 271.2, "runs/qlearning-paper4-s0: 6,000,640 experiences in 271 s "
                                        "(evaluation every 200 iterations)", eval_included=False),
    ("paper", "autopilot"): Throughput(1_000_800 / 168.5, "runs/autopilot-s0: 1,000,800 experiences in 169 s"),
    ("paper", "sb3-dqn"): SB3_DQN_SPEED,
    ("paper", "sb3-ppo"): SB3_PPO_SPEED,
    ("session", "apex-dqn"): Throughput(3 * 1_000_448 / 346.8, "runs/figures-session/apex-dqn-s0..2: 1,000,448 "
                                        "experiences in 110-119 s each (replay ratio 4)"),
    ("session", "ppo"): Throughput(3 * 1_000_448 / 640.5, "runs/figures-session/ppo-s0..2: 1,000,448 experiences in "
                                   "201-231 s each"),
    ("session", "sb3-dqn"): SB3_DQN_SPEED,
    ("session", "sb3-ppo"): SB3_PPO_SPEED,
    ("session", "fqi"): Throughput(60_416 / 166.1, "runs/figures-session/fqi-s0: 60,416 experiences in 166 s"),
    ("session", "q-learning"): Throughput(1_000_448 / 19.9, "runs/figures-session/q-learning-s0: 1,000,448 "
                                          "experiences in 20 s (evaluation every 200 iterations)"),
    ("session", "autopilot"): Throughput(1_000_582 / 68.2, "runs/figures-session/autopilot-s0: 1,000,582 experiences "
                                         "in 68 s"),
    ("quick", "apex-dqn"): Throughput(2_000.0, "quick profile, measured (sync mode)"),
    ("quick", "ppo"): Throughput(2_000.0, "quick profile, measured"),
    ("quick", "fqi"): Throughput(1_200.0, "quick profile, measured"),
    ("quick", "q-learning"): Throughput(2_800.0, "quick profile, measured"),
    ("quick", "autopilot"): Throughput(2_000.0, "quick profile, measured"),
}
#: Extra time per E10 evaluation (dt = 0.1 s, one vessel) for runs whose throughput was measured without
#: the paper's every-10-iterations evaluation (Q-learning above); about 0.6 s for a full transit here.
EVAL_S = 0.6
#: Drawing every figure, s (quick profile: about 8 s here; full-channel transits take longer to draw).
DRAW_S = 30.0
#: Evaluating one seed's 9 transits of Figs. 16-23 at dt = 0.1 s, s (the transit claims judge every seed)
TRANSITS_S_PER_SEED = 20.0


@dataclass(frozen=True)
class RunEstimate:
    algo: str
    seed: int
    remaining_steps: int
    seconds: float
    source: str


def estimate_run(profile: Profile, plan: AlgoPlan, seed: int, done_steps: int = 0, done_wall_s: float = 0.0,
                 measured: tuple[float, str] | None = None) -> RunEstimate:
    """Seconds left for one run: from its own progress when it has some, else from ``measured``
    (experiences/s, where from) when given, else from :data:`THROUGHPUT`."""
    budget = plan.budget()
    remaining = max(0, budget - int(done_steps))
    if done_steps > 0 and done_wall_s > 0:
        progress = f"its own progress ({done_steps:,} experiences in {done_wall_s:.0f} s)"
        return RunEstimate(plan.algo, seed, remaining, remaining * done_wall_s / done_steps, progress)
    if measured is not None:
        return RunEstimate(plan.algo, seed, remaining, remaining / measured[0], measured[1])
    known = THROUGHPUT.get((profile.name, plan.algo))
    if known is None and profile.name == "paper":  # the same learners and settings as paper-core
        known = THROUGHPUT.get(("paper-core", plan.algo))
    if known is None and profile.name in ("paper", "paper-core"):
        known = THROUGHPUT.get(("paper", plan.algo))
    if known is None:
        return RunEstimate(plan.algo, seed, remaining, math.nan, "no measured throughput")
    seconds = remaining / known.experiences_per_s
    if not known.eval_included:
        settings = profile.settings_for(plan)
        every = int(settings.get("eval_every_iterations", 10))
        per_iteration = int(settings.get("steps_per_iteration", 1000))
        seconds += remaining / per_iteration / every * EVAL_S
    return RunEstimate(plan.algo, seed, remaining, seconds, known.source)


def format_duration(seconds: float) -> str:
    """``1 h 05 min``, ``12 min``, ``40 s``."""
    if not math.isfinite(seconds):
        return "unknown"
    if seconds < 90:
        return f"{seconds:.0f} s"
    minutes = int(round(seconds / 60))
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min" if hours else f"{minutes} min"


def estimate_lines(profile: Profile, estimates: Iterable[RunEstimate]) -> list[str]:
    """Human-readable estimate: per learner, then the total, with where the numbers come from."""
    estimates = list(estimates)
    lines = []
    cores = os.cpu_count() or 1
    by_algo: dict[str, list[RunEstimate]] = {}
    for e in estimates:
        by_algo.setdefault(e.algo, []).append(e)
    total = 0.0
    for algo, items in by_algo.items():
        seconds = sum(e.seconds for e in items)
        total += seconds
        steps = sum(e.remaining_steps for e in items)
        lines.append(f"  {algo:<11} {len(items)} run(s), {steps:,} experiences to train: {format_duration(seconds)}"
                     f"  [{items[0].source}]")
    seeds = len(profile.plan_for(profile.evaluation_algo).seeds)
    rest = DRAW_S + seeds * TRANSITS_S_PER_SEED
    lines.append(f"  the transits of {seeds} seed(s) and drawing: about {format_duration(rest)}")
    total += rest
    note = "" if cores == MEASURED_CORES else (f" (throughputs measured on a {MEASURED_CORES}-core machine; this one "
                                               f"has {cores} cores)")
    lines.append(f"estimated total on this machine: {format_duration(total)}{note}")
    return lines


def default_runs_dir(profile: Profile) -> Path:
    """``runs/figures-<profile>``."""
    return Path("runs") / f"figures-{profile.name}"


#: the profiles whose figures are the committed outputs
PAPER_SCALE = ("session", "paper-core", "paper")


def default_out_dir(profile: Profile) -> Path:
    """:data:`OUTPUT_DIR` (``paper_figures/output``, the committed outputs) for the paper-scale profiles
    (:data:`PAPER_SCALE`); ``runs/figures-<profile>/figures`` for ``quick``, so a smoke test never
    overwrites them."""
    return OUTPUT_DIR if profile.name in PAPER_SCALE else default_runs_dir(profile) / "figures"
