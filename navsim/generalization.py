"""Generalisation benchmark: pilots on channels they have never seen (the frozen suite of
:mod:`navsim.benchmark_suite`: channels/data/benchmark, its channels and conditions committed before any result).

Full channel, dt = 0.1 s (paper IV-C). Each transit counts as a success by :func:`navsim.evaluation.
transit_success` (the channel end reached without collision, grounding or a non-finite state, and above the bottom
all the way), and as a safe success when its minimum hull-to-margin distance is also at least half a beam (the
paper's criterion, IV-D).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from channels.scenarios import Scenario
from navsim.benchmark_suite import FrozenSuite, SuiteChannel, load_suite
from navsim.env.spec import SAFE_DISTANCE_BEAMS
from navsim.evaluation import evaluate_policy
from navsim.physics.confined import RESTRICTED_TERMS, PhysicsTerms
from navsim.timing import EVAL_DT_S

__all__ = ["FrozenSuite", "SuiteChannel", "Transit", "load_suite", "run_suite", "summarize", "transit_rows"]

#: The paper's safe distance to the margins, in beams (IV-D)
SAFE_MARGIN_BEAMS = SAFE_DISTANCE_BEAMS

Policy = Callable[[np.ndarray], np.ndarray]


@dataclass
class Transit:
    pilot: str
    suite: str
    channel: str
    scenario: str
    #: the transit's success (navsim.evaluation.transit_success; the name is the stored column's)
    reached_end: bool
    collided: bool
    min_margin_m: float
    commands_per_min: float
    sharpest_bend_deg: float
    min_radius_m: float
    width_m: float
    #: the physics sailed (navsim.evaluation.physics_name)
    physics: str = "restricted"
    #: the channel's kind in the suite (trench, quay, pier, built-in) and its dredged depth over the draft
    channel_kind: str = ""
    depth_to_draft: float = float("nan")
    #: the suite's manifest SHA-256 (navsim.benchmark_suite.FrozenSuite.digest)
    suite_sha256: str = ""


def run_suite(pilot: str, policy: Policy, channels: Sequence[SuiteChannel], *, suites: dict[str, Sequence[Scenario]],
              reset: Callable[[], None] | None = None, vessel: str = "suezmax", dt: float = EVAL_DT_S,
              suite_sha256: str = "",
              action_mode: str = "discrete", action_interval_s: float | None = None,
              observation: str = "paper", rudder_set: str = "paper", physics: PhysicsTerms = RESTRICTED_TERMS,
              grounding: bool = True) -> list[Transit]:
    """Every channel x every condition of every suite (name -> conditions), one batch per channel and suite
    (``suite_sha256``: the frozen suite's digest, recorded in each transit; ``observation`` and
    ``rudder_set``: the pilot's observation and rudder sets; ``physics`` and ``grounding``: the restricted-water
    terms and the grounding rule, named in each transit)."""
    transits = []
    extra = {} if action_interval_s is None else {"action_interval_s": action_interval_s}
    for suite, scenarios in suites.items():
        for item in channels:
            if reset is not None:
                reset()
            result = evaluate_policy(policy, item.channel, list(scenarios), dt=dt, vessel=vessel, record=False,
                                     action_mode=action_mode, observation=observation,
                                     rudder_set=rudder_set, physics=physics, grounding=grounding, **extra)
            for s in result.summaries:
                transits.append(Transit(pilot, suite, item.channel.name, s.scenario, s.success, bool(s.collided),
                                        float(s.min_margin_distance_m), float(s.rudder_changes_per_min),
                                        item.sharpest_bend_deg, item.min_radius_m, item.width_m,
                                        result.physics["name"], item.kind, item.depth_to_draft, suite_sha256))
    return transits


def summarize(transits: Sequence[Transit], beam_m: float) -> list[dict]:
    """One row per (pilot, suite): n_transits, success_rate, safe_success_rate, median_min_margin_m,
    commands_per_min (mean), physics (the physics' name, or the names joined by ' + ' when they differ)."""
    rows = []
    keys = sorted({(t.pilot, t.suite) for t in transits}, key=lambda k: (k[0], k[1] != "in_range"))
    for pilot, suite in keys:
        mine = [t for t in transits if t.pilot == pilot and t.suite == suite]
        ok = np.array([t.reached_end for t in mine])
        margin = np.array([t.min_margin_m for t in mine])
        rows.append({"pilot": pilot, "suite": suite, "n_transits": len(mine),
                     "success_rate": float(ok.mean()),
                     "safe_success_rate": float((ok & (margin >= SAFE_MARGIN_BEAMS * beam_m)).mean()),
                     "median_min_margin_m": float(np.median(margin)),
                     "commands_per_min": float(np.mean([t.commands_per_min for t in mine])),
                     "physics": " + ".join(dict.fromkeys(t.physics for t in mine))})
    return rows


def transit_rows(transits: Sequence[Transit]) -> list[dict]:
    return [asdict(t) for t in transits]
