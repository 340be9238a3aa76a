"""The control law, vectorised over N vessels: LOS guidance with curve anticipation, PD(+I), rudder levels."""

from __future__ import annotations

import math

import numpy as np

from algorithms.autopilot.config import _SCALE, GAIN_NAMES, LEVELS, AutopilotConfig, Gains
from algorithms.settings import ConfigError
from channels.geometry import wrap_angle
from navsim.env.batch import LearnerEnvInfo
from navsim.env.spec import AMIDSHIPS, OBS_DIM
from navsim.timing import CONTROL_INTERVAL_S


# ------------------------------------------------------------------ the control law (vectorised)
def unscale(observations: np.ndarray) -> np.ndarray:
    """The paper's seven observation columns (N, 7) in SI units (m, rad, rad/s, m/s), undoing the Table 2
    factors; an extended observation's further columns are not used."""
    return paper_columns(observations).astype(np.float64) * _SCALE


def paper_columns(observations: np.ndarray) -> np.ndarray:
    """(N, 7): the paper's observation columns of a batch (or of one observation) of either observation set."""
    obs = np.asarray(observations)
    return (obs[None] if obs.ndim == 1 else obs)[:, :OBS_DIM]


def next_line_cross_track(cross_m: np.ndarray, dist_to_waypoint_m: np.ndarray,
                          next_diff_rad: np.ndarray) -> np.ndarray:
    """Signed cross-track error (m, + = right) relative to the *next* segment's line, from the observation.

    In the current segment's frame (along-track a, cross-track l to the right) the end way-point is the
    origin and the ship sits at ``(s, e)`` with ``s = -sqrt(d^2 - e^2)`` (before the way-point). The next
    segment leaves the way-point in direction ``(cos t, sin t)`` (t = its heading change, + = starboard),
    so the ship's cross-track error relative to that line is ``-s sin t + e cos t``.
    """
    s = -np.sqrt(np.maximum(dist_to_waypoint_m ** 2 - cross_m ** 2, 0.0))
    return -s * np.sin(next_diff_rad) + cross_m * np.cos(next_diff_rad)


def guidance(obs_si: np.ndarray, look_ahead_m: np.ndarray, anticipation_m: np.ndarray,
             mode: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """LOS course error (rad), the LOS angle on the current segment, and the anticipation mask."""
    cross, cog_error, dwp, next_diff = obs_si[:, 0], obs_si[:, 1], obs_si[:, 5], obs_si[:, 6]
    los = np.arctan2(-cross, look_ahead_m)
    error = cog_error + los
    anticipating = (dwp < anticipation_m) & (next_diff != 0.0)
    if mode == "line":
        next_cross = next_line_cross_track(cross, dwp, next_diff)
        next_error = wrap_angle(cog_error + next_diff) + np.arctan2(-next_cross, look_ahead_m)
    else:
        next_error = error + next_diff
    return np.where(anticipating, next_error, error), los, anticipating


def nearest_level(command_fraction: np.ndarray, previous: np.ndarray, hysteresis: float) -> np.ndarray:
    """Index of the rudder level nearest to ``command_fraction``; keep ``previous`` unless the nearest
    level is closer by more than ``hysteresis`` (all as fractions of the maximum angle)."""
    distance = np.abs(np.asarray(command_fraction, dtype=np.float64)[:, None] - LEVELS[None, :])
    nearest = np.argmin(distance, axis=1)
    rows = np.arange(len(nearest))
    keep = distance[rows, previous] <= distance[rows, nearest] + hysteresis
    return np.where(keep, previous, nearest).astype(np.int64)


class TrackKeepingController:
    """The control law for a batch of N vessels, each with its own gains and its own state.

    ``gains``: a :class:`Gains` (shared) or an (N, 5) array in :data:`GAIN_NAMES` order.
    """

    def __init__(self, config: AutopilotConfig, gains: Gains | np.ndarray, n: int,
                 max_rudder_rad: float | None = None):
        self.config = config
        self.n = int(n)
        # the rudder levels are fractions of the vessel's maximum angle (the default vessel's when not given)
        self.max_rudder_rad = LearnerEnvInfo().max_rudder_angle_rad if max_rudder_rad is None else max_rudder_rad
        g = gains.as_array() if isinstance(gains, Gains) else np.asarray(gains, dtype=np.float64)
        self.gains = np.broadcast_to(g, (self.n, len(GAIN_NAMES))).copy()
        self.integral = np.zeros(self.n)  # rad*s of LOS angle on the current leg
        self.previous = np.full(self.n, AMIDSHIPS, dtype=np.int64)  # last discrete level
        self.last_dwp = np.full(self.n, np.nan)

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Start new episodes for the rows in ``mask`` (all rows without one)."""
        m = np.ones(self.n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        self.integral[m] = 0.0
        self.previous[m] = AMIDSHIPS
        self.last_dwp[m] = np.nan

    def _infer_resets(self, obs_si: np.ndarray) -> None:
        new_leg = obs_si[:, 5] - self.last_dwp > self.config.reset_jump_m  # NaN (fresh row) compares False
        self.integral[new_leg] = 0.0
        self.previous[new_leg & (obs_si[:, 2] == 0.0)] = AMIDSHIPS
        self.last_dwp = obs_si[:, 5].copy()

    def rudder_command(self, observations: np.ndarray, interval_s: float) -> np.ndarray:
        """Commanded rudder angle (rad, clipped to +- the maximum angle) for each vessel; advances the integral by
        ``interval_s`` (the time until the next call)."""
        obs_si = unscale(observations)
        if len(obs_si) != self.n:
            raise ConfigError(f"controller built for {self.n} vessels got {len(obs_si)} observations")
        self._infer_resets(obs_si)
        look_ahead, kp, kd, ki, anticipation = self.gains.T
        error, los, anticipating = guidance(obs_si, look_ahead, anticipation, self.config.anticipation_mode)
        limit = math.radians(self.config.integral_limit_deg)
        trim = np.clip(ki * self.integral, -limit, limit)
        delta = kp * error - kd * obs_si[:, 2] + trim
        # anti-windup: integrate only on the current leg's line and while the trim is not saturated
        grow = ~anticipating & (np.abs(ki * (self.integral + los * interval_s)) <= limit)
        self.integral = np.where(grow, self.integral + los * interval_s, self.integral)
        return np.clip(delta, -self.max_rudder_rad, self.max_rudder_rad)

    def discrete_action(self, observations: np.ndarray) -> np.ndarray:
        """Action indices into RUDDER_LEVELS (each held for the 10 s control interval)."""
        delta = self.rudder_command(observations, CONTROL_INTERVAL_S)
        self.previous = nearest_level(delta / self.max_rudder_rad, self.previous, self.config.hysteresis)
        return self.previous.copy()


