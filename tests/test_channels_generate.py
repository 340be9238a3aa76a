"""Generated channels (issue 16, item 1): seeded, valid, within their ranges, feasibility-checked."""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from channels.generate import GeneratorError, GeneratorSettings, generate_channels, is_navigable, tight_bends
from channels.loader import channel_from_document, load_channel
from cli.main import cli

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SETTINGS = GeneratorSettings()


def test_same_seed_same_channels_and_a_larger_count_only_adds():
    a, rejected_a = generate_channels(3, 6)
    b, rejected_b = generate_channels(3, 6)
    assert [c.toml for c in a] == [c.toml for c in b] and rejected_a == rejected_b
    more, _ = generate_channels(3, 9)
    assert [c.toml for c in more[:6]] == [c.toml for c in a]
    other, _ = generate_channels(4, 6)
    assert {c.toml for c in other}.isdisjoint({c.toml for c in a})


def test_every_channel_is_valid_and_within_the_ranges():
    made, _ = generate_channels(0, 25, navigable_only=False)
    for c in made:
        channel = channel_from_document(tomllib.loads(c.toml))
        assert channel.provenance == "synthetic" and channel.tidal_current is not None
        legs = len(c.pis) - 1
        assert SETTINGS.n_legs[0] <= legs <= SETTINGS.n_legs[1]
        lengths = np.hypot(*np.diff(c.pis, axis=0).T)
        assert np.all(lengths >= SETTINGS.leg_length_m[0] - 1e-6)
        assert all(SETTINGS.deflection_deg[0] <= abs(d) <= SETTINGS.deflection_deg[1] for d in c.deflections_deg)
        lo, hi = (r * SETTINGS.ship_length_m for r in SETTINGS.radius_ship_lengths)
        assert all(lo <= r <= hi for r in c.radii_m)
        assert SETTINGS.width_beams[0] <= c.width_m / SETTINGS.ship_beam_m <= SETTINGS.width_beams[1]
        assert channel.min_width_m == pytest.approx(c.width_m, rel=1e-3)
        # the tide's reference station is on a bend: the centerline there is curved
        station = channel.tidal_current.reference_station_m
        assert 0.0 < station < channel.length_m
    both_sides = {math.copysign(1, d) for c in made for d in c.deflections_deg}
    assert both_sides == {-1.0, 1.0}


def test_feasibility_rule_and_rejection_count():
    s = GeneratorSettings(turning_radius_m=1000.0, ship_beam_m=50.0, clearance_beams=0.5)
    # spare = W/2 - B (half beam + half beam clearance) = 100 - 50 = 50 m
    assert is_navigable([950.0], 200.0, s) and not is_navigable([949.0], 200.0, s)
    assert not is_navigable([5000.0], 99.0, s)  # narrower than the hull plus its clearances
    assert is_navigable([10.0], 200.0, GeneratorSettings(turning_radius_m=0.0))
    assert tight_bends([2000.0, 949.0, 950.0, 900.0], 200.0, s) == [1, 3]  # the same rule, bend by bend
    assert tight_bends([10.0], 200.0, GeneratorSettings(turning_radius_m=0.0)) == []
    tight = GeneratorSettings(turning_radius_m=2500.0)
    everything, _ = generate_channels(1, 30, tight, navigable_only=False)
    expected_rejections = sum(not c.navigable for c in everything)
    assert 0 < expected_rejections < 30
    navigable, rejected = generate_channels(1, 30 - expected_rejections, tight)
    assert all(c.navigable for c in navigable)
    assert [c.index for c in navigable] == [c.index for c in everything if c.navigable]
    last = navigable[-1].index  # candidates drawn: 0..last; the rejected ones are the others among them
    assert rejected == sum(not c.navigable for c in everything[:last + 1])


@pytest.mark.parametrize("kwargs, message", [
    ({"n_legs": (1, 3)}, "at least 2 legs"),
    ({"deflection_deg": (10.0, 180.0)}, "below 180"),
    ({"width_beams": (5.0, 3.0)}, "low <= high"),
    ({"ship_beam_m": 0.0}, "ship_beam_m"),
])
def test_bad_settings_are_named_errors(kwargs, message):
    with pytest.raises(GeneratorError, match=message):
        generate_channels(0, 2, GeneratorSettings(**kwargs))


def test_impossible_ranges_say_so():
    with pytest.raises(GeneratorError, match="navigable channels"):
        generate_channels(0, 3, GeneratorSettings(turning_radius_m=1e6), max_candidates=20)


def test_cli_writes_files_that_channels_check_accepts(tmp_path):
    out = tmp_path / "gen"
    result = CliRunner().invoke(cli, ["channels", "generate", "--seed", "5", "--count", "3", "--out", str(out)])
    assert result.exit_code == 0, result.output
    files = sorted(out.glob("*.toml"))
    assert len(files) == 3
    summary = json.loads((out / "generated.json").read_text())
    assert summary["seed"] == 5 and len(summary["channels"]) == 3
    # the Suezmax at 17.5 deg, 4 m/s, 19 m: about 1.54 km in the restricted-water model (1.07 km in the paper's,
    # whose shallow-water factors stop at h/T 1.2)
    assert 1300.0 < summary["turning_radius_m"] < 1800.0
    for f in files:
        check = CliRunner().invoke(cli, ["channels", "check", str(f)])
        assert check.exit_code == 0, check.output
        assert load_channel(f).name == f.stem
    again = CliRunner().invoke(cli, ["channels", "generate", "--seed", "5", "--count", "3", "--out",
                                     str(tmp_path / "again")])
    assert again.exit_code == 0
    assert [f.read_text() for f in files] == [f.read_text() for f in sorted((tmp_path / "again").glob("*.toml"))]


def test_cli_bad_count_is_one_line_error(tmp_path):
    result = CliRunner().invoke(cli, ["channels", "generate", "--count", "0", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2 and "count must be a positive integer" in result.output
