"""A track-keeping autopilot, the classical baseline of fast-time ship simulation (issue 11, paper Section I).

Fast-time simulators steer with a "numerical pilot": SHIPMA's track-keeping autopilot responds to track and
course deviations and anticipates curves by a user "anticipation distance" (MARIN/Deltares SHIPMA
capabilities). This module is that controller, built on the learners' interface and constraints: it reads
only the 7-value observation (spec.py, Table 1/2), so it runs on any channel file with no per-channel code,
and in its discrete mode it commands the paper's rudder levels {0, +-20 %, +-50 %} held for 10 s, as the learners do.

The control law, per vessel and per control step (angles in rad, + = clockwise / starboard):

1. **Line-of-sight guidance** on the current path segment (Fossen 2011, *Handbook of Marine Craft
   Hydrodynamics and Motion Control*, §10.3.2): with cross-track error ``e`` (m, + = right of the path) and
   look-ahead distance ``D``, the desired course over ground is the segment heading plus ``atan2(-e, D)``,
   so the course error is ``cog_error + atan2(-e, D)`` (``cog_error`` = segment heading - COG, from the
   observation). Steering on the course *over ground* makes the law correct for drift by wind and current.
2. **Curve anticipation** (SHIPMA's anticipation distance): once the distance to the end way-point is
   below ``A``, the autopilot steers for the next segment. ``anticipation_mode = "line"`` runs the
   line-of-sight law on the next segment's line, whose cross-track error follows from the observation
   alone (distance to the way-point, cross-track error and the next segment's relative heading, see
   :func:`next_line_cross_track`); ``"heading"`` only adds the heading change to the course error.
3. **PD(+I) law**: ``delta = Kp * course_error - Kd * rate_of_turn + Ki * I`` with
   ``I = integral of atan2(-e, D) dt`` (a drift trim on the cross-track error, clamped for anti-windup).
   The derivative of the course error is taken as ``-rate_of_turn`` (observed; no differencing).
4. **Output**: ``continuous``: ``delta`` clipped to the vessel's maximum angle (35 deg for the paper's
   Suezmax); the steering gear of the physics model (2.32 deg/s, the SOLAS II-1/29 minimum; 1 s lag as in
   Fossen's MSS toolbox) rate-limits it.
   ``discrete``: the level of :data:`~navsim.env.spec.RUDDER_LEVELS` nearest to ``delta / maximum angle``,
   with a hysteresis: the previous level is kept unless another one is nearer by more than ``hysteresis``
   (fraction of the maximum angle).

State across steps (the integral and the previous level) lives in :class:`TrackKeepingController`, one
row per batch position. It is reset (a) for the rows of an explicit ``episode_starts`` mask (the gains
search passes it; :meth:`Autopilot.act` accepts it), (b) for every row when the batch size changes, and
(c) inferred from the observation alone, for callers that pass only observations (``evaluate_policy``): a
jump of ``dist_to_waypoint`` by more than ``reset_jump_m`` between two calls means a new path segment
(way-point passed, or a new episode): the integral restarts, so it is a per-leg trim; if the rate of turn
is also exactly 0 (every teleporting start sets r = 0; a ship under way practically never has r == 0.0)
the previous level is reset to amidships too, as the environment does at a start.

Tuning (``navsim train --algo autopilot``): the "trial and error" of the paper's Section I, done by a
cross-entropy search (a diagonal-Gaussian evolution strategy: Rubinstein & Kroese 2004, *The Cross-Entropy
Method*) over the gains (look-ahead, Kp, Kd, anticipation, optionally Ki) in a normalised box. Each
generation sails every candidate through the full training channel once per training scenario (paper IV-D:
E04, E08, F04, F08), in one batched environment (discrete mode, ``run.dt``); every vessel-step of those
episodes is one experience of the run budget, the same accounting as the learners. The objective of a
candidate is the mean over scenarios of ``fraction reached - w_m * shortfall of the margin target -
w_r * rudder changes per minute``. Episodes are deterministic (full channel, fixed start), so a fixed seed
gives the same search.

Continuous mode runs through the environment's continuous action mode (the commanded angle as a fraction
of the vessel's maximum, one order every ``continuous_interval_s``), with the environment's start, geometry,
collision and end rules: :meth:`Autopilot.continuous_policy` for
``evaluate_policy(..., action_mode="continuous")`` and ``navsim evaluate RUN --continuous``.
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
