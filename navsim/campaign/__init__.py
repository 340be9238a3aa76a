"""Fast-time study campaigns: many randomised full-channel transits per condition, in batched simulations.

What port engineers run a fast-time simulator for (PIANC Report 121, 2014, *Harbour Approach Channels Design
Guidelines*): the statistics of many transits under varied conditions, to judge a channel layout or an
operating limit. A campaign (:class:`channels.campaign.CampaignSpec`) is a grid of conditions (tide, current
speed and scale, wind speed and direction) times N randomised runs each (start lateral offset, heading and
speed, wind direction spread, pilot reaction delay). The runs are sailed in chunks of whole conditions; each
chunk is ONE batched simulation.

Modules, in the order a campaign uses them:

- :mod:`~navsim.campaign.plan`: run plans (the randomised draws), condition scenarios and the chunking;
- :mod:`~navsim.campaign.policy`: :class:`DelayedPolicy`, the pilot's reaction delay (whole 10 s steps);
- :mod:`~navsim.campaign.frame`: :class:`StationFrame` (station, offset) and the hull corner offsets;
- :mod:`~navsim.campaign.simulate`: the batched environment of a chunk and sailing it;
- :mod:`~navsim.campaign.statistics`: per-run and per-condition statistics, swept-path envelopes;
- :mod:`~navsim.campaign.storage`: the resume manifest, chunk files and the CSV/Parquet/NPZ outputs;
- :mod:`~navsim.campaign.run`: :func:`run_campaign`, the loop under the run-directory lock.

Outputs (``OUT/``): ``runs.csv`` (and ``runs.parquet`` when pyarrow is installed), one row per run
(:data:`RUN_COLUMNS`); ``conditions.csv``, one row per condition; ``tracks.npz`` (the runs' tracks,
float32, every ``output.track_every_s``); ``envelope.npz`` (the swept-path extents per run and station
bin and their percentiles per condition); ``report.md`` and its PNG figures, drawn by the ``report=`` hook
(:func:`paper_figures.campaign_report.write_report` from the CLI).

Conventions: stations (m) along the channel centreline from the entrance; lateral offsets (m) from the
centreline, + to starboard (right, looking towards the channel end), as the cross-track error.
"""

from navsim.campaign.frame import PROJECTION_SPACING_M, StationFrame, hull_corner_offsets
from navsim.campaign.plan import (
    RunPlan,
    check_runnable,
    chunk_conditions,
    condition_scenario,
    plan_runs,
    reaction_delay_steps,
)
from navsim.campaign.policy import AMIDSHIPS, DelayedPolicy
from navsim.campaign.run import CampaignResult, ReportWriter, run_campaign, sailing_vessel
from navsim.campaign.simulate import CHECKS_PER_ACTION, build_campaign_env
from navsim.campaign.statistics import (
    CONDITION_COLUMNS,
    RUN_COLUMNS,
    TRACK_COLUMNS,
    condition_summaries,
    envelope_percentiles,
    wilson_interval,
)
from navsim.campaign.storage import (
    MANIFEST_VERSION,
    CampaignVesselError,
    campaign_key,
    write_csv,
    write_parquet,
)

__all__ = [
    "AMIDSHIPS", "CHECKS_PER_ACTION", "CONDITION_COLUMNS", "MANIFEST_VERSION", "PROJECTION_SPACING_M",
    "RUN_COLUMNS", "TRACK_COLUMNS", "CampaignResult", "CampaignVesselError", "DelayedPolicy", "ReportWriter",
    "RunPlan", "StationFrame",
    "build_campaign_env", "campaign_key", "check_runnable", "chunk_conditions", "condition_scenario",
    "condition_summaries", "envelope_percentiles", "hull_corner_offsets", "plan_runs", "reaction_delay_steps",
    "run_campaign", "sailing_vessel", "wilson_interval", "write_csv", "write_parquet",
]
