"""Synthetic flood/ebb current pattern and uniform fields (navsim.fields.tidal)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import navsim.fields.tidal as tidal
from navsim.errors import SimulationInputError
from navsim.fields.grid import KNOT_MPS, FieldSet
from navsim.fields.tidal import (
    centerline_stations,
    direction_at_station,
    project_onto_polyline,
    synthetic_tidal_current,
    uniform_current,
    uniform_wind,
)

# Porto Sudeste PI polyline (our reconstruction, channels/data/porto_sudeste.toml), legs 058°, 085°, 030° (paper IV-A).
PORTO_SUDESTE_PI = np.array([[0.0, 0.0], [4876.3, 3047.0], [11600.6, 3635.3], [13350.6, 6666.4]])
STRAIGHT = np.array([[0.0, 0.0], [10000.0, 0.0]])  # due east along y = 0: nodes lie on it every 50 m

PARAMS = dict(
    reference_speed_kn=0.7,
    towards_deg=75.0,
    reference_station_m=5000.0,
    decay_length_m=2500.0,
    min_speed_ratio=0.4,
)


def _speed(grid, x, y) -> np.ndarray:
    return np.hypot(*np.moveaxis(grid.sample(np.asarray(x, float), np.asarray(y, float)), -1, 0))


def _profile(s: np.ndarray, u_ref: float, s_ref: float, length: float, r: float) -> np.ndarray:
    return u_ref * (r + (1 - r) * np.exp(-(((s - s_ref) / length) ** 2)))


def test_reference_station_speed_is_the_scenario_speed() -> None:
    grid = synthetic_tidal_current(STRAIGHT, tide="flood", current_scale=1.2, **PARAMS)
    # (5000, 0) is both the reference station and a grid node.
    value, _ = FieldSet([grid]).sample_numpy(np.array([0]), np.array([5000.0]), np.array([0.0]))
    assert math.hypot(*value[0]) == pytest.approx(1.2 * 0.7 * KNOT_MPS, rel=0, abs=1e-12)
    assert math.degrees(math.atan2(value[0, 0], value[0, 1])) == pytest.approx(75.0, abs=1e-9)


def test_reference_speed_on_a_real_centerline_within_interpolation_error() -> None:
    s_ref = 12000.0  # on leg 2 of the Porto Sudeste polyline, not on a node
    params = {**PARAMS, "reference_station_m": s_ref, "reference_speed_kn": 1.0}
    grid = synthetic_tidal_current(PORTO_SUDESTE_PI, tide="flood", **params)
    stations = centerline_stations(PORTO_SUDESTE_PI)
    k = np.searchsorted(stations, s_ref) - 1
    a, b = PORTO_SUDESTE_PI[k], PORTO_SUDESTE_PI[k + 1]
    p = a + (b - a) * (s_ref - stations[k]) / (stations[k + 1] - stations[k])
    # Near the peak the bell's curvature over one 50 m cell is ~ (50/2500)^2: a relative error < 1e-3.
    assert _speed(grid, p[0], p[1]) == pytest.approx(KNOT_MPS, rel=1e-3)


def test_speed_profile_along_centerline_follows_formula_and_decays() -> None:
    grid = synthetic_tidal_current(STRAIGHT, tide="flood", **PARAMS)
    x = np.arange(0.0, 10001.0, 50.0)
    speed = _speed(grid, x, 0 * x)
    expected = _profile(x, 0.7 * KNOT_MPS, 5000.0, 2500.0, 0.4)
    np.testing.assert_allclose(speed, expected, rtol=0, atol=1e-12)
    right = speed[x >= 5000.0]
    left = speed[x <= 5000.0]
    assert np.all(np.diff(right) < 0) and np.all(np.diff(left) > 0)
    assert speed[0] < 0.45 * 0.7 * KNOT_MPS and speed[0] >= 0.4 * 0.7 * KNOT_MPS


def test_fade_outside_the_channel() -> None:
    grid = synthetic_tidal_current(STRAIGHT, tide="flood", **PARAMS)
    y = np.array([0.0, 100.0, 150.0, -150.0, 650.0, -650.0, 1150.0, 1900.0])
    speed = _speed(grid, np.full(y.shape, 5000.0), y)
    u = 0.7 * KNOT_MPS
    np.testing.assert_allclose(speed, u * np.array([1, 1, 1, 1, 0.75, 0.75, 0.5, 0.5]), rtol=0, atol=1e-12)


def test_ebb_is_reversed_flood() -> None:
    table = [(0.0, 60.0), (6000.0, 75.0), (14000.0, 40.0)]
    params = {**PARAMS, "towards_deg": table, "reference_station_m": 12420.0}
    flood = synthetic_tidal_current(PORTO_SUDESTE_PI, tide="flood", **params)
    ebb = synthetic_tidal_current(PORTO_SUDESTE_PI, tide="ebb", **params)
    np.testing.assert_array_equal(ebb.values, -flood.values)
    assert (ebb.x0, ebb.y0, ebb.nx, ebb.ny) == (flood.x0, flood.y0, flood.nx, flood.ny)


def test_explicit_ebb_direction() -> None:
    ebb = synthetic_tidal_current(STRAIGHT, tide="ebb", ebb_towards_deg=240.0, **PARAMS)
    east, north = ebb.sample(np.array(5000.0), np.array(0.0))
    assert math.degrees(math.atan2(east, north)) % 360 == pytest.approx(240.0, abs=1e-9)
    assert math.hypot(east, north) == pytest.approx(0.7 * KNOT_MPS, abs=1e-12)


def test_direction_turns_with_station() -> None:
    params = {**PARAMS, "towards_deg": [(2000.0, 60.0), (8000.0, 90.0)]}
    grid = synthetic_tidal_current(STRAIGHT, tide="flood", **params)
    x = np.array([0.0, 2000.0, 3500.0, 5000.0, 8000.0, 10000.0])
    v = grid.sample(x, 0 * x)
    deg = np.degrees(np.arctan2(v[:, 0], v[:, 1]))
    np.testing.assert_allclose(deg, [60.0, 60.0, 67.5, 75.0, 90.0, 90.0], atol=1e-9)


def test_direction_table_takes_the_shorter_turn() -> None:
    deg = direction_at_station([(0.0, 350.0), (1000.0, 10.0)], np.array([0.0, 500.0, 750.0, 2000.0]))
    np.testing.assert_allclose(deg, [350.0, 0.0, 5.0, 10.0], atol=1e-12)
    assert direction_at_station(75.0, np.array([1.0, 2.0])).tolist() == [75.0, 75.0]


def test_cross_current_differs_between_legs() -> None:
    """Uniform 075° flood on the 058°/085°/030° legs: incidence from the geometry (our hand calculation)."""
    params = {**PARAMS, "reference_station_m": 12420.0, "towards_deg": 75.0}
    legs = {"flood": [(0.96, 0.29), (0.98, -0.17), (0.71, 0.71)]}
    for tide, sign in (("flood", 1.0), ("ebb", -1.0)):
        grid = synthetic_tidal_current(PORTO_SUDESTE_PI, tide=tide, **params)
        crosses = []
        for k, (along_ref, cross_ref) in enumerate(legs["flood"]):
            a, b = PORTO_SUDESTE_PI[k], PORTO_SUDESTE_PI[k + 1]
            mid = 0.5 * (a + b)
            heading = math.atan2(*(b - a))  # clockwise from north
            fwd = np.array([math.sin(heading), math.cos(heading)])
            stbd = np.array([math.cos(heading), -math.sin(heading)])
            v = grid.sample(np.array(mid[0]), np.array(mid[1]))
            speed = float(np.hypot(*v))
            assert v @ fwd / speed == pytest.approx(sign * along_ref, abs=0.01)
            assert v @ stbd / speed == pytest.approx(sign * cross_ref, abs=0.01)
            crosses.append(v @ stbd)
        assert len({np.sign(c) for c in crosses}) == 2  # set to starboard on legs 1 and 3, to port on leg 2
        assert abs(crosses[2]) > 2 * abs(crosses[1])


def test_uniform_wind_and_current() -> None:
    wind = uniform_wind(20.0, 0.0, name="N 20")
    assert (wind.nx, wind.ny, wind.name) == (1, 1, "N 20")
    np.testing.assert_allclose(wind.values[0, 0], [0.0, -20.0 * KNOT_MPS], atol=1e-12)
    west = uniform_wind(20.0, 270.0)
    np.testing.assert_allclose(west.sample(np.array(1e5), np.array(-1e5)), [20.0 * KNOT_MPS, 0.0], atol=1e-12)
    cur = uniform_current(1.0, 90.0)
    np.testing.assert_allclose(cur.values[0, 0], [KNOT_MPS, 0.0], atol=1e-12)
    assert cur.name and wind.name != west.name


def test_grid_extent_and_node_alignment() -> None:
    grid = synthetic_tidal_current(
        PORTO_SUDESTE_PI, tide="flood", resolution_m=100.0, margin_m=1000.0, **PARAMS
    )
    xmin, xmax, ymin, ymax = grid.extent
    assert xmin <= -1000.0 and xmax >= 13350.6 + 1000.0 and ymin <= -1000.0 and ymax >= 6666.4 + 1000.0
    assert xmin > -1100.0 and xmax < 13350.6 + 1100.0
    assert grid.dx == grid.dy == 100.0
    assert grid.x0 % 100.0 == 0.0 and grid.y0 % 100.0 == 0.0
    assert "synthetic" in grid.name


def test_node_cap_gives_a_clear_error() -> None:
    with pytest.raises(SimulationInputError, match="max_nodes"):
        synthetic_tidal_current(PORTO_SUDESTE_PI, tide="flood", resolution_m=5.0, **PARAMS)
    with pytest.raises(SimulationInputError, match="max_nodes=1000"):
        synthetic_tidal_current(STRAIGHT, tide="flood", max_nodes=1000, **PARAMS)


@pytest.mark.parametrize(
    "change, match",
    [
        ({"tide": "slack"}, "tide"),
        ({"min_speed_ratio": 1.5}, "min_speed_ratio"),
        ({"decay_length_m": 0.0}, "decay_length_m"),
        ({"reference_speed_kn": -1.0}, "reference_speed_kn"),
        ({"resolution_m": float("nan")}, "resolution_m"),
        ({"towards_deg": [(100.0, 60.0), (50.0, 70.0)]}, "strictly increasing"),
        ({"towards_deg": [(0.0, 60.0, 1.0)]}, "pairs"),
        ({"centerline_xy": np.zeros((1, 2))}, "shape"),
        ({"centerline_xy": np.zeros((3, 2))}, "zero length"),
    ],
)
def test_bad_parameters(change: dict, match: str) -> None:
    kwargs = {"centerline_xy": STRAIGHT, "tide": "flood", **PARAMS, **change}
    with pytest.raises(SimulationInputError, match=match):
        synthetic_tidal_current(**kwargs)


def test_project_onto_polyline_in_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    line = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]])
    pts = np.array([[50.0, 10.0], [150.0, 50.0], [-30.0, -40.0], [100.0, 250.0], [90.0, 5.0]])
    station, dist = project_onto_polyline(pts, line)
    np.testing.assert_allclose(station, [50.0, 150.0, 0.0, 200.0, 90.0])
    np.testing.assert_allclose(dist, [10.0, 50.0, 50.0, 150.0, 5.0])
    rng = np.random.default_rng(7)
    many = rng.uniform(-200.0, 300.0, (1000, 2))
    full = project_onto_polyline(many, line)
    monkeypatch.setattr(tidal, "_CHUNK_WORK", 7)
    chunked = project_onto_polyline(many, line)
    np.testing.assert_array_equal(full[0], chunked[0])
    np.testing.assert_array_equal(full[1], chunked[1])
    assert centerline_stations(line).tolist() == [0.0, 100.0, 200.0]
