"""The campaign file format documented in docs/campaign_file.md is the one channels/campaign.py reads."""

from __future__ import annotations

import re
from pathlib import Path

import tomllib

from channels.campaign import CAMPAIGN_DT_S, parse_campaign

DOC = Path(__file__).resolve().parents[1] / "docs" / "campaign_file.md"


def test_documented_campaign_example_parses_with_every_key_known() -> None:
    """The example lists every table and key (unknown keys are refused by the parser); its grid is 3 conditions."""
    block = re.search(r"```toml\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    assert block is not None, "docs/campaign_file.md lost its TOML example"
    spec = parse_campaign(tomllib.loads(block.group(1)), str(DOC))
    assert len(spec.conditions) == 3
    assert spec.dt_s == CAMPAIGN_DT_S == 1.0
    assert spec.vessels_per_case == 100
