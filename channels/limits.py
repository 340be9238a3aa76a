"""The stated bounds on every count, size and step navsim accepts, checked before anything is allocated or run.

One source of truth for each limit (the reasons are in docs/limits.md). It lives in ``channels`` (the leftmost
package) so that every layer checks against the same numbers.
"""

from __future__ import annotations

import math

from channels.errors import NavsimError

#: vessels in one batch environment or simulator (Taichi fields of about 100 floats each: ~0.5 GB at the limit)
MAX_BATCH_VESSELS = 1_048_576
#: randomised runs per campaign condition
MAX_VESSELS_PER_CASE = 100_000
#: transits in one campaign (conditions x vessels per case)
MAX_CAMPAIGN_TRANSITS = 1_000_000
#: channels written by one ``navsim channels generate``
MAX_GENERATED_CHANNELS = 10_000
#: points of one line (a centerline, a margin, an imported GIS line) and of a whole imported file
MAX_LINE_POINTS = 100_000
#: cells of one grid (a current, wind or depth grid, read or built): 4096 x 4096
MAX_GRID_CELLS = 16_777_216
#: bytes of one input file read whole (TOML, GeoJSON, JSON, CSV)
MAX_INPUT_FILE_BYTES = 256 * 1024 * 1024
#: decompressed bytes of one NPZ member (a grid of MAX_GRID_CELLS float64 values, two components)
MAX_NPZ_MEMBER_BYTES = MAX_GRID_CELLS * 8 * 2
#: the smallest RK4 step, s (10,000 substeps per 10 s control interval)
MIN_DT_S = 1e-3
#: seeds are integers in [0, MAX_SEED] (numpy, torch and Taichi all take them)
MAX_SEED = 2**31 - 1


def check_count(value: object, what: str, limit: int, error_cls: type[NavsimError] = NavsimError,
                minimum: int = 1) -> int:
    """``value`` as an int in [minimum, limit]; else ``error_cls`` naming ``what``, the value and the limit."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (
            isinstance(value, float) and not (math.isfinite(value) and value == int(value))):
        raise error_cls(f"{what} must be a whole number, got {value!r}")
    number = int(value)
    if number < minimum:
        raise error_cls(f"{what} must be at least {minimum}, got {number}")
    if number > limit:
        raise error_cls(f"{what} = {number:,} exceeds the limit of {limit:,}")
    return number

# --- physical inputs (issue 27, h3)
#: the fastest approach speed of a maneuver or a captive run, kn: above any displacement ship's service speed
#: (container ships 24-26 kn) and inside the MMG models' range (Froude numbers of displacement hulls)
MAX_SHIP_SPEED_KN = 30.0
#: RK4 substeps of one control interval (interval / dt): 10 s at MIN_DT_S is 10,000; this bounds longer intervals
MAX_SUBSTEPS_PER_INTERVAL = 1_000_000
#: grid spacing of a channel's synthetic current grid and parametric bathymetry grid, m: finer than 1 m resolves
#: nothing a 100-400 m hull feels; coarser than 1 km loses the channel (a 200 m wide trench in one cell)
GRID_RESOLUTION_RANGE_M = (1.0, 1000.0)
#: the largest grid margin beyond a channel, m (a ship that strays 50 km off the channel is no longer in it)
MAX_GRID_MARGIN_M = 50_000.0

# --- h2 bounds
#: members of one NPZ archive (navsim's own have at most about 20)
MAX_NPZ_MEMBERS = 1024
#: decompressed bytes of all members of one NPZ archive together (a two-component grid at MAX_GRID_CELLS, float64)
MAX_NPZ_TOTAL_BYTES = 2 * MAX_NPZ_MEMBER_BYTES
#: the narrowest swept-path station bin of a campaign, m (a 50 km channel then has 50,000 bins per run)
MIN_ENVELOPE_BIN_M = 1.0
#: the longest pilot reaction delay a campaign may draw, s (60 control steps; practice is seconds to a minute)
MAX_REACTION_DELAY_S = 600.0
#: experiences one training iteration collects (a PPO rollout holds them all: ~100 bytes each, ~1 GB at the limit)
MAX_STEPS_PER_ITERATION = 10_000_000

# --- checkpoint inputs (issue 27, exact resume and checkpoint checks)
#: a checkpoint's counters (iterations, experiences, updates, ...): float64 counts exactly up to here, and no run
#: comes near it (the paper's budget is 6e6 experiences)
MAX_CHECKPOINT_COUNTER = 2**53

# --- learner settings (issue 27)
#: transitions of an Ape-X replay memory (the paper's N_buf is 4.8e5; ~100 bytes each, ~1.7 GB at the limit)
MAX_REPLAY_TRANSITIONS = 16_777_216
#: units of one hidden layer and hidden layers of one network (the paper's are 64-32, Section IV-C)
MAX_HIDDEN_UNITS = 4096
MAX_HIDDEN_LAYERS = 16
#: regression trees of one FQI ensemble (the default is 50)
MAX_ENSEMBLE_TREES = 10_000
#: worker processes or shards a learner starts (actor processes, FQI jobs, Ray replay shards)
MAX_WORKER_PROCESSES = 256
#: iterations, steps or epochs a setting may repeat inside one training iteration (n-step returns, FQI regression
#: iterations, PPO epochs, an episode's time limit in actions, the actor queue)
MAX_REPEATS = 100_000


# --- h5 bounds
#: station-bin cells of a campaign's swept-path extents (transits x ceil(channel length / envelope_bin_m)); each
#: holds a port and a starboard offset as float32, 8 bytes: 0.8 GB at the limit, about 1.6 GB at its peak (the
#: chunks' arrays and their concatenation); e.g. 314,000 transits of the 15.9 km Porto Sudeste with 50 m bins
MAX_CAMPAIGN_ENVELOPE_CELLS = 100_000_000
