"""The README's "Study your own channel": GIS margins and CF NetCDF currents (examples/study) to a channel file
whose [current_grids] drive the scenarios, and transits of the shipped pilots on it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import assert_one_line_error
from click.testing import CliRunner

from channels.errors import ChannelFileError
from channels.loader import load_channel
from channels.scenarios import Scenario, get_scenario
from cli.main import cli
from navsim.campaign.plan import check_runnable
from navsim.errors import NavsimError
from navsim.fields.grid import KNOT_MPS
from navsim.fields.scenario import current_field, reference_point

pytest.importorskip("xarray")
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "study"
GRIDS = """
[current_grids]
ebb = "my_ebb.nc"
flood = "my_flood.nc"
reference_station_m = 5500.0
"""


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    """The walk-through's first steps: import the margins, add the model currents."""
    folder = tmp_path_factory.mktemp("study")
    for name in ("my_ebb.nc", "my_flood.nc", "grid.toml"):
        shutil.copy(EXAMPLES / name, folder / name)
    made = invoke("channels", "import", EXAMPLES / "my_channel.geojson", "--out", folder / "my_channel.toml",
                  "--depth-m", 19, "--name", "my-channel")
    assert made.exit_code == 0, made.output
    with open(folder / "my_channel.toml", "a", encoding="utf-8") as f:
        f.write(GRIDS)
    return folder


def test_scenarios_sail_the_model_current_at_their_speed(study):
    channel = load_channel(study / "my_channel.toml")
    _, x, y = reference_point(channel)
    for name, speed_kn in (("E08", 0.8), ("F04", 0.4)):
        grid = current_field(channel, get_scenario(name))
        assert np.hypot(*grid.sample(np.array([x]), np.array([y]))[0]) == pytest.approx(speed_kn * KNOT_MPS, rel=1e-5)
    ebb, flood = (current_field(channel, get_scenario(n)) for n in ("E10", "F10"))
    ue, uf = ebb.sample(np.array([x]), np.array([y]))[0], flood.sample(np.array([x]), np.array([y]))[0]
    assert np.dot(ue, uf) < 0  # the two files set in opposite directions at the reference point
    calm = current_field(channel, get_scenario("calm"))
    assert calm.nx == 1 and not np.any(calm.values)
    checked = invoke("channels", "check", study / "my_channel.toml")
    assert checked.exit_code == 0 and "model currents: ebb my_ebb.nc, flood my_flood.nc" in checked.stdout


def test_the_shipped_pilots_on_the_imported_channel(study, tmp_path):
    # the 60.6 deg bend (radius 1,231 m) is tighter than the pools' rule admits: both pilots are warned of it
    for name in ("general", "general-hard-over"):
        result = invoke("evaluate", "--pilot", name, "--channel", study / "my_channel.toml", "--scenarios", "E08",
                        "--json", "--out", tmp_path / f"eval-{name}")
        assert result.exit_code == 0, result.output
        assert "bend(s) 3 (radius 1231 m) of my-channel are tighter than any it trained on" in result.stderr
    # the hard-over pilot sails it (the paper-set `general` hits the bank there: docs/study_your_channel.md)
    transit = json.loads(result.stdout)["E08"]
    assert transit["fraction_reached"] == 1.0 and not transit["collided"], transit


def test_a_campaign_needs_no_synthetic_pattern_with_model_currents(study):
    from channels.campaign import load_campaign

    spec = load_campaign(study / "grid.toml")
    channel = load_channel(study / "my_channel.toml")
    assert channel.tidal_current is None  # an import has no synthetic pattern: the currents are the model's
    check_runnable(spec, channel)


@pytest.mark.parametrize(("edit", "fragments"), [
    (lambda t: t.replace('reference_station_m = 5500.0\n', ''), ["current_grids.reference_station_m",
                                                                "required without a [tidal_current]"]),
    (lambda t: t.replace('reference_station_m = 5500.0', 'reference_station_m = 99999.0'),
     ["current_grids.reference_station_m", "must be in [0,"]),
    (lambda t: t.replace('ebb = "my_ebb.nc"\nflood = "my_flood.nc"\n', ''), ["name a grid file for ebb, flood"]),
    (lambda t: t.replace('ebb = "my_ebb.nc"', 'ebb = "my_ebb.nc"\nspeed = 3'), ["current_grids", "speed"]),
])
def test_bad_current_grids_tables_get_named_errors(study, tmp_path, edit, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(edit((study / "my_channel.toml").read_text(encoding="utf-8")), encoding="utf-8")
    with pytest.raises(ChannelFileError) as err:
        load_channel(path)
    for fragment in fragments:
        assert fragment in str(err.value)
    assert_one_line_error(invoke("channels", "check", path), *fragments)


def test_a_missing_model_file_is_named_when_a_scenario_needs_it(study, tmp_path):
    path = tmp_path / "moved.toml"
    path.write_text((study / "my_channel.toml").read_text(encoding="utf-8"), encoding="utf-8")
    channel = load_channel(path)  # the files are read when a scenario needs them
    with pytest.raises(NavsimError, match="my_ebb.nc"):
        current_field(channel, Scenario("x", "ebb", 1.0, 0.0, 0.0))
