"""Fast-time study campaigns: many randomised full-channel transits per condition, in batched simulations.

A campaign (:class:`channels.campaign.CampaignSpec`) is a grid of conditions times N randomised runs each,
sailed in chunks of whole conditions, each chunk ONE batched simulation (PIANC Report 121, 2014). Stations (m)
along the centreline from the entrance; lateral offsets (m) from the centreline, + to starboard. The modules in
order of use and the outputs (``runs.csv``, ``conditions.csv``, ``tracks.npz``, ``envelope.npz``, ``report.md``):
see docs/design_notes.md, "Campaigns".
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
