"""navsim.fields.scenario.build_scenario_fields on Porto Sudeste: ids, current at the reference point, wind.

Conventions: x east, y north (m); field values are velocities (east, north) in m/s; the current is given
by where it sets *towards*, the wind by where it blows *from* (a N wind has a negative north component).
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from channels.errors import NavsimError
from channels.loader import load_channel
from channels.model import Channel
from channels.scenarios import get_scenario
from navsim.fields import KNOT_MPS
from navsim.fields.scenario import ScenarioFields, build_scenario_fields

NAMES = ["E04", "E08", "F04", "F08", "calm"]
TABLE4 = ["E08WM20-", "E08WM20+", "E08WD250", "E08WD290"]
WIND_20KN = 20.0 * KNOT_MPS  # 10.289 m/s


@cache
def porto() -> Channel:
    return load_channel("porto-sudeste")


@cache
def fields(names: tuple[str, ...] = tuple(NAMES + TABLE4)) -> ScenarioFields:
    return build_scenario_fields(porto(), [get_scenario(n) for n in names])


def reference_point(channel: Channel) -> tuple[float, float]:
    """The centerline point at the tidal reference station (the main curve), m."""
    assert channel.tidal_current is not None
    s = channel.tidal_current.reference_station_m
    return (float(np.interp(s, channel.stations_m, channel.centerline[:, 0])),
            float(np.interp(s, channel.stations_m, channel.centerline[:, 1])))


def sample(sf: ScenarioFields, name: str, x, y, which: int = 0) -> np.ndarray:
    """Current (which=0) or wind (which=1) of scenario ``name`` at points (x, y): (..., 2) m/s."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    field_id = sf.ids[name][which]
    return sf.fields.sample_numpy(np.full(x.shape, field_id), x, y)[0]


def test_one_current_and_one_wind_field_per_scenario_in_order() -> None:
    sf = fields()
    assert list(sf.ids) == NAMES + TABLE4
    assert [s.name for s in sf.scenarios] == NAMES + TABLE4
    assert len(sf.fields) == 2 * len(sf.ids)
    for k, name in enumerate(sf.ids):
        assert sf.ids[name] == (2 * k, 2 * k + 1)
        assert sf.fields.grids[2 * k].name == f"{name}:current"
        assert sf.fields.grids[2 * k + 1].name == f"{name}:wind"
    current, wind = sf.ids_for(["F08", "E04", "F08", "calm"])
    assert current.dtype == np.int32 and wind.dtype == np.int32
    assert current.tolist() == [6, 0, 6, 8] and wind.tolist() == [7, 1, 7, 9]
    twice = build_scenario_fields(porto(), [get_scenario("E08"), get_scenario("calm"), get_scenario("E08")])
    assert twice.ids == {"E08": (0, 1), "calm": (2, 3)} and len(twice.fields) == 4


def test_ids_for_an_unknown_name_raises_naming_it() -> None:
    with pytest.raises(NavsimError, match=r"'E99'.*E04, E08"):
        fields().ids_for(["E08", "E99"])


@pytest.mark.parametrize("name", ["E04", "E08", "F04", "F08"] + TABLE4)
def test_current_speed_at_the_reference_point_is_the_scenario_speed(name: str) -> None:
    sf = fields()
    x, y = reference_point(porto())
    speed = float(np.hypot(*sample(sf, name, x, y)))
    expected = get_scenario(name).current_speed_kn * KNOT_MPS
    # Bilinear error bound: the four surrounding nodes' deviation from the scenario speed.
    grid = sf.fields.grids[sf.ids[name][0]]
    i, j = int((x - grid.x0) // grid.dx), int((y - grid.y0) // grid.dy)
    nodes = np.hypot(*grid.values[j : j + 2, i : i + 2].reshape(-1, 2).T)
    bound = float(np.max(np.abs(nodes - expected)))
    assert bound < 0.01 * expected  # the pattern is smooth at 50 m resolution
    assert speed == pytest.approx(expected, abs=bound + 1e-12)
    assert speed == pytest.approx(expected, rel=1e-3)


def test_current_weaker_away_from_the_main_curve() -> None:
    sf = fields()
    ch = porto()
    x0, y0 = ch.centerline[0]
    at_entrance = float(np.hypot(*sample(sf, "E08", x0, y0)))
    assert at_entrance == pytest.approx(0.4 * 0.8 * KNOT_MPS, rel=0.01)  # min_speed_ratio 0.4, far from it


def test_flood_and_ebb_are_opposite() -> None:
    sf = fields()
    ch = porto()
    x, y = ch.centerline[::5].T
    for ebb, flood in (("E04", "F04"), ("E08", "F08")):
        np.testing.assert_allclose(sample(sf, flood, x, y), -sample(sf, ebb, x, y), atol=1e-12)
    # Flood sets towards 075 deg at the main curve (east-north-east), ebb towards 255.
    east, north = sample(sf, "F08", *reference_point(ch))
    assert math.degrees(math.atan2(east, north)) == pytest.approx(75.0, abs=0.5)
    # A doubled speed doubles the field everywhere (same pattern).
    np.testing.assert_allclose(sample(sf, "E08", x, y), 2.0 * sample(sf, "E04", x, y), atol=1e-12)


def test_wind_vectors() -> None:
    sf = fields()
    points = np.array([0.0, 5000.0, 13000.0]), np.array([0.0, 3000.0, 6600.0])
    expected = {
        "E04": (0.0, -WIND_20KN),  # 20 kn from N blows towards the south
        "E08": (0.0, -WIND_20KN),
        "F04": (WIND_20KN, 0.0),  # 20 kn from W blows towards the east
        "F08": (WIND_20KN, 0.0),
        "E08WM20-": (0.0, -0.8 * WIND_20KN),  # Table 4: 16 kn from N
        "E08WM20+": (0.0, -1.2 * WIND_20KN),  # 24 kn from N
        "E08WD250": (WIND_20KN * math.sin(math.radians(70)), WIND_20KN * math.cos(math.radians(70))),
        "E08WD290": (WIND_20KN * math.sin(math.radians(110)), WIND_20KN * math.cos(math.radians(110))),
        "calm": (0.0, 0.0),
    }
    assert WIND_20KN == pytest.approx(10.29, abs=0.005)
    for name, vector in expected.items():
        values = sample(sf, name, *points, which=1)
        np.testing.assert_allclose(values, np.broadcast_to(vector, values.shape), atol=1e-9, err_msg=name)


def test_table4_variants_keep_the_e08_current() -> None:
    sf = fields()
    x, y = porto().centerline[::7].T
    for name in TABLE4:
        np.testing.assert_array_equal(sample(sf, name, x, y), sample(sf, "E08", x, y))


def test_calm_has_no_current() -> None:
    sf = fields()
    ch = porto()
    x, y = np.vstack([ch.centerline, ch.left_margin, ch.right_margin]).T
    assert np.all(sample(sf, "calm", x, y) == 0.0)
    assert np.all(sample(sf, "calm", x, y, which=1) == 0.0)


def test_user_scenario_file_with_current_scale(tmp_path: Path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text('[[scenario]]\nname = "F05x2"\ntide = "flood"\ncurrent_speed_kn = 0.5\ncurrent_scale = 2.0\n'
                    'wind_speed_kn = 10\nwind_from_deg = 90\n')
    sf = build_scenario_fields(porto(), [get_scenario(str(path))])
    x, y = reference_point(porto())
    assert float(np.hypot(*sample(sf, "F05x2", x, y))) == pytest.approx(1.0 * KNOT_MPS, rel=1e-3)
    np.testing.assert_allclose(sample(sf, "F05x2", x, y, which=1), (-10.0 * KNOT_MPS, 0.0), atol=1e-9)
