"""``channels list/check/show`` and ``scenarios`` through click's test runner; the channel plot."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.figure import Figure
from matplotlib.quiver import Quiver

from channels.loader import DATA_DIR, load_channel
from channels.scenarios import get_scenario
from cli.channels import channels, scenarios
from navsim.fields import KNOT_MPS
from paper_figures.channel_plot import channel_figure, current_arrow_points, plot_channel, scenario_overlays

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


def test_list(runner: CliRunner) -> None:
    result = runner.invoke(channels, ["list"])
    assert result.exit_code == 0, result.output
    for name in ("porto-sudeste", "straight", "s-curve"):
        assert name in result.output


def test_check_builtin_and_file(runner: CliRunner) -> None:
    result = runner.invoke(channels, ["check", "porto-sudeste"])
    assert result.exit_code == 0, result.output
    out = result.output
    assert "length 15855.8 m" in out and "minimum width 206.0 m" in out and "way-points: 26" in out
    assert "heading 058.0 deg" in out and "heading 085.0 deg" in out and "heading 030.0 deg" in out
    assert "27.0 deg to starboard, radius 1600.0 m" in out and "55.0 deg to port, radius 1600.0 m" in out
    by_file = runner.invoke(channels, ["check", str(DATA_DIR / "straight.toml"), "--beam-m", "48"])
    assert by_file.exit_code == 0 and "length 5000.0 m" in by_file.output


def test_check_broken_file_exits_2_with_one_line(runner: CliRunner, tmp_path: Path) -> None:
    broken = tmp_path / "broken.toml"
    broken.write_text((DATA_DIR / "straight.toml").read_text().replace("min_depth_m = 19.0", "min_depth_m = -1.0"))
    result = runner.invoke(channels, ["check", str(broken)])
    assert result.exit_code == 2
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "geometry.min_depth_m" in lines[0]
    narrow = runner.invoke(channels, ["check", "straight", "--beam-m", "300"])
    assert narrow.exit_code == 2 and "beam" in narrow.stderr


def test_show_writes_png_and_geojson(runner: CliRunner, tmp_path: Path) -> None:
    png, geojson = tmp_path / "ps.png", tmp_path / "ps.geojson"
    result = runner.invoke(
        channels, ["show", "porto-sudeste", "--scenario", "E08", "-o", str(png), "--geojson", str(geojson)]
    )
    assert result.exit_code == 0, result.output
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == PNG_MAGIC
    assert json.loads(geojson.read_text())["type"] == "FeatureCollection"


def test_show_default_output_and_bad_scenario(runner: CliRunner, tmp_path: Path) -> None:
    with runner.isolated_filesystem(temp_dir=tmp_path):
        result = runner.invoke(channels, ["show", "s-curve"])
        assert result.exit_code == 0, result.output
        assert Path("s-curve.png").read_bytes()[:8] == PNG_MAGIC
    bad = runner.invoke(channels, ["show", "s-curve", "--scenario", "E99", "-o", str(tmp_path / "x.png")])
    assert bad.exit_code == 2 and "known scenarios" in bad.stderr


def test_show_with_a_scenario_draws_the_synthetic_fields(runner: CliRunner, tmp_path: Path) -> None:
    png = tmp_path / "x.png"
    result = runner.invoke(channels, ["show", "porto-sudeste", "--scenario", "E08", "-o", str(png)])
    assert result.exit_code == 0, result.output
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == PNG_MAGIC
    channel, e08 = load_channel("porto-sudeste"), get_scenario("E08")
    ax = channel_figure(channel, scenario=e08).axes[0]
    quivers = [c for c in ax.collections if isinstance(c, Quiver)]
    assert len(quivers) == 1 and len(quivers[0].U) == len(current_arrow_points(channel)[0]) > 50
    assert "SYNTHETIC" in ax.get_title() and "E08" in ax.get_title()
    assert ax.get_aspect() == 1.0 and ax.get_xlabel() == "x east (m)" and ax.get_ylabel() == "y north (m)"
    assert any("wind from 000 deg" in t.get_text() for t in ax.texts)
    # The arrows are the simulator's field: 0.8 kn at the main curve, setting towards ~255 deg (ebb).
    sampler, wind = scenario_overlays(channel, e08)
    s_ref = channel.tidal_current.reference_station_m
    x, y = (np.interp(s_ref, channel.stations_m, channel.centerline[:, i]) for i in (0, 1))
    east, north = sampler(np.array([x]), np.array([y]))[0]
    assert np.hypot(east, north) == pytest.approx(0.8 * KNOT_MPS, rel=1e-3)
    assert np.degrees(np.arctan2(east, north)) % 360 == pytest.approx(255.0, abs=0.5)
    assert wind == pytest.approx((0.0, -20.0 * KNOT_MPS), abs=1e-9)


def test_show_takes_a_scenario_file(runner: CliRunner, tmp_path: Path) -> None:
    one = tmp_path / "one.toml"
    one.write_text('[[scenario]]\nname = "u1"\ntide = "flood"\ncurrent_speed_kn = 0.6\nwind_speed_kn = 15\n'
                   'wind_from_deg = 225\n')
    result = runner.invoke(channels, ["show", "porto-sudeste", "--scenario", str(one), "-o", str(tmp_path / "a.png")])
    assert result.exit_code == 0, result.output
    two = tmp_path / "two.toml"
    two.write_text(one.read_text() + one.read_text().replace('"u1"', '"u2"'))
    result = runner.invoke(channels, ["show", "porto-sudeste", "--scenario", "u2", "--scenario-file", str(two),
                                      "-o", str(tmp_path / "b.png")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "b.png").read_bytes()[:8] == PNG_MAGIC
    several = runner.invoke(channels, ["show", "porto-sudeste", "--scenario", str(two), "-o", str(tmp_path / "c.png")])
    assert several.exit_code == 2 and "holds 2 scenarios" in several.stderr
    alone = runner.invoke(channels, ["show", "porto-sudeste", "--scenario-file", str(two)])
    assert alone.exit_code == 2 and "--scenario" in alone.output


def test_show_a_scenario_current_on_a_channel_without_tidal_pattern_exits_2(runner: CliRunner, tmp_path: Path) -> None:
    # the straight test channel has no [tidal_current] (the s-curve has had one since the generalisation suite)
    result = runner.invoke(channels, ["show", "straight", "--scenario", "E08", "-o", str(tmp_path / "x.png")])
    assert result.exit_code == 2 and "tidal_current" in result.stderr
    assert not (tmp_path / "x.png").exists()
    calm = runner.invoke(channels, ["show", "straight", "--scenario", "calm", "-o", str(tmp_path / "calm.png")])
    assert calm.exit_code == 0, calm.output


def test_scenarios_table_and_json(runner: CliRunner, tmp_path: Path) -> None:
    table = runner.invoke(scenarios, [])
    assert table.exit_code == 0
    assert "E08WM20+" in table.output and "calm" in table.output
    listed = json.loads(runner.invoke(scenarios, ["--json"]).output)
    e10 = next(s for s in listed if s["name"] == "E10")
    assert e10 == {**e10, "tide": "ebb", "current_speed_kn": 1.0, "wind_speed_kn": 20.0, "wind_from_deg": 0.0}
    user = tmp_path / "u.toml"
    user.write_text(
        '[[scenario]]\nname = "u1"\ntide = "flood"\ncurrent_speed_kn = 0.3\nwind_speed_kn = 5\nwind_from_deg = 90\n'
    )
    with_file = json.loads(runner.invoke(scenarios, ["--json", "--file", str(user)]).output)
    assert with_file[-1]["name"] == "u1"
    user.write_text('[[scenario]]\nname = "u1"\n')
    assert runner.invoke(scenarios, ["--file", str(user)]).exit_code == 2


def test_plot_channel_draws_current_and_wind() -> None:
    channel = load_channel("porto-sudeste")
    calls = []

    def sampler(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        calls.append(len(x))
        return np.column_stack([np.full_like(x, 0.3), np.full_like(y, -0.1)])

    ax = Figure().add_subplot()
    plot_channel(ax, channel, scenario=get_scenario("E08"), current_sampler=sampler, wind_vector=(0.0, -10.3))
    assert calls and calls[0] > 50
    assert len(ax.collections) >= 1  # the quiver
    assert ax.get_xlabel() == "x east (m)" and ax.get_ylabel() == "y north (m)"
    assert ax.get_aspect() == 1.0
    assert len(ax.patches) >= channel.n_segments  # the partitions

    def bad_sampler(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.zeros((len(x), 3))

    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        plot_channel(Figure().add_subplot(), channel, current_sampler=bad_sampler)
