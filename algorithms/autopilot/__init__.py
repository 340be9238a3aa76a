"""A track-keeping autopilot, the classical baseline of fast-time ship simulation (issue 11, paper Section I).

Line-of-sight guidance with curve anticipation and a PD(+I) rudder law on the 7-value observation, discrete
(the paper's rudder levels, held 10 s) or continuous (angle as a fraction of the maximum); gains tuned by a
cross-entropy search. Angles in rad, + = clockwise / starboard. The control law, its state and its tuning:
see docs/autopilot.md.
"""

from algorithms.autopilot.config import GAIN_NAMES, LEVELS, AutopilotConfig, Gains
from algorithms.autopilot.law import (
    TrackKeepingController,
    guidance,
    nearest_level,
    next_line_cross_track,
    unscale,
)
from algorithms.autopilot.learner import Autopilot
from algorithms.autopilot.search import CrossEntropySearch, GainSpace, transit_objective
from navsim.env.spec import AMIDSHIPS

__all__ = ["AMIDSHIPS", "GAIN_NAMES", "LEVELS", "Autopilot", "AutopilotConfig", "CrossEntropySearch", "GainSpace",
           "Gains", "TrackKeepingController", "guidance", "nearest_level", "next_line_cross_track",
           "transit_objective", "unscale"]
