"""Derived channel geometry against hand-computed values (straight, S-curve, Porto Sudeste)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

from channels.build_data import route_centerline
from channels.distances import segment_distances
from channels.loader import load_channel
from channels.model import Channel, nautical_heading, wrap_angle

R = 1600.0
ARC = R * math.pi / 2.0  # 90 deg arc of the S-curve, m


@pytest.fixture(scope="module")
def straight() -> Channel:
    return load_channel("straight")


@pytest.fixture(scope="module")
def s_curve() -> Channel:
    return load_channel("s-curve")


@pytest.fixture(scope="module")
def porto() -> Channel:
    return load_channel("porto-sudeste")


def s_curve_point(s: float) -> tuple[float, float]:
    """Exact S-curve centerline: 1950 m N, R 1600 m to starboard, 1300 m E, R 1600 m to port, 1950 m N."""
    s1, s2, s3 = 1950.0, 1950.0 + ARC, 1950.0 + ARC + 1300.0
    if s <= s1:
        return 0.0, s
    if s <= s2:
        h = (s - s1) / R  # heading, rad; centre (1600, 1950) to starboard
        return 1600.0 - R * math.cos(h), 1950.0 + R * math.sin(h)
    if s <= s3:
        return 1600.0 + (s - s2), 3550.0
    if s <= s3 + ARC:
        h = math.pi / 2.0 - (s - s3) / R  # centre (2900, 5150) to port
        return 2900.0 + R * math.cos(h), 5150.0 - R * math.sin(h)
    return 4500.0, 5150.0 + (s - s3 - ARC)


# ---------------------------------------------------------------------------------------------- straight
def test_straight_waypoints_every_650_m_with_the_end_last(straight: Channel) -> None:
    assert straight.length_m == pytest.approx(5000.0, abs=1e-3)
    assert straight.n_waypoints == 9  # 0, 650, ..., 4550, then the end at 5000
    assert straight.n_segments == 8
    expected_stations = [0, 650, 1300, 1950, 2600, 3250, 3900, 4550, 5000]
    np.testing.assert_allclose(straight.waypoint_stations_m, expected_stations, atol=1e-3)
    diagonal = math.sqrt(0.5)
    np.testing.assert_allclose(straight.waypoints[3], [1950 * diagonal, 1950 * diagonal], atol=1e-3)
    np.testing.assert_allclose(straight.waypoints[-1], [3535.534, 3535.534], atol=1e-3)
    np.testing.assert_allclose(straight.segment_lengths_m[:-1], 650.0, atol=1e-3)
    assert straight.segment_lengths_m[-1] == pytest.approx(450.0, abs=1e-3)


def test_straight_headings_and_zero_turns(straight: Channel) -> None:
    np.testing.assert_allclose(np.degrees(straight.segment_headings_rad), 45.0, atol=1e-4)
    np.testing.assert_array_equal(straight.next_segment_diff_rad[-1], 0.0)
    np.testing.assert_allclose(straight.next_segment_diff_rad, 0.0, atol=1e-6)
    assert straight.min_width_m == pytest.approx(206.0, abs=1e-3)
    assert len(straight.legs) == 1 and not straight.bends
    assert straight.legs[0].heading_deg == pytest.approx(45.0, abs=1e-4)


# ---------------------------------------------------------------------------------------------- S-curve
def test_s_curve_waypoints_on_the_exact_curve(s_curve: Channel) -> None:
    total = 1950.0 + ARC + 1300.0 + ARC + 1950.0
    assert s_curve.length_m == pytest.approx(total, abs=0.1)  # polyline arcs are ~0.03 m shorter
    assert s_curve.n_waypoints == 17  # 16 x 650 m = 10400 > 10226.5: 0..15 x 650, then the end
    assert s_curve.segment_lengths_m[-1] == pytest.approx(total - 15 * 650.0, abs=0.1)
    for k, station in enumerate(s_curve.waypoint_stations_m):
        expected = s_curve_point(min(k * 650.0, total))
        np.testing.assert_allclose(s_curve.waypoints[k], expected, atol=0.2, err_msg=f"way-point {k}")
        assert station == pytest.approx(min(k * 650.0, s_curve.length_m), abs=1e-6)


def test_s_curve_segment_headings_and_next_segment_angles(s_curve: Channel) -> None:
    headings = np.degrees(s_curve.segment_headings_rad)
    diffs = np.degrees(s_curve.next_segment_diff_rad)
    # Segments 0-2 run north on the first straight; 13-15 north on the last.
    np.testing.assert_allclose(headings[[0, 1, 2, 13, 14, 15]], 0.0, atol=1e-3)
    # Segment 3 is the first chord on arc 1 (stations 1950-2600): heading = half its arc angle.
    half_chord_angle = math.degrees(650.0 / R / 2.0)  # 11.64 deg
    assert headings[3] == pytest.approx(half_chord_angle, abs=0.01)
    assert diffs[2] == pytest.approx(half_chord_angle, abs=0.01)
    # Chords wholly on arc 1 differ by the arc angle of 650 m at R = 1600 m: +23.28 deg (starboard) ...
    np.testing.assert_allclose(diffs[[3, 4]], math.degrees(650.0 / R), atol=0.01)
    # ... and on arc 2 by the same angle to port.
    np.testing.assert_allclose(diffs[[9, 10]], -math.degrees(650.0 / R), atol=0.01)
    # Every angle equals the difference of the exact chords, and the last one is zero.
    exact = np.array([s_curve_point(min(k * 650.0, s_curve.length_m)) for k in range(17)])
    exact_headings = nautical_heading(*np.diff(exact, axis=0).T)
    np.testing.assert_allclose(s_curve.segment_headings_rad, exact_headings, atol=1e-3)
    np.testing.assert_allclose(s_curve.next_segment_diff_rad[:-1], wrap_angle(np.diff(exact_headings)), atol=1e-3)
    assert s_curve.next_segment_diff_rad[-1] == 0.0


def test_s_curve_legs_and_bends(s_curve: Channel) -> None:
    assert [round(leg.heading_deg, 3) % 360 for leg in s_curve.legs] == [0.0, 90.0, 0.0]
    np.testing.assert_allclose([leg.length_m for leg in s_curve.legs], [1950.0, 1300.0, 1950.0], atol=0.05)
    assert len(s_curve.bends) == 2
    first, second = s_curve.bends
    assert first.deflection_deg == pytest.approx(90.0, abs=1e-3)
    assert second.deflection_deg == pytest.approx(-90.0, abs=1e-3)
    for bend, centre in ((first, (1600.0, 1950.0)), (second, (2900.0, 5150.0))):
        assert bend.radius_m == pytest.approx(R, abs=0.5)
        np.testing.assert_allclose(bend.centre_xy, centre, atol=0.5)
        assert bend.arc_length_m == pytest.approx(ARC, abs=0.1)
    assert s_curve.min_width_m == pytest.approx(250.0, abs=0.1)


# ---------------------------------------------------------------------------------------------- Porto Sudeste
def test_porto_sudeste_paper_quantities(porto: Channel) -> None:
    assert porto.length_m == pytest.approx(15856.0, abs=1.0)  # our reconstruction: 15 856 m with arcs
    assert porto.min_width_m == pytest.approx(206.0, abs=0.1)  # paper IV-A
    assert porto.min_depth_m == 19.0
    assert porto.provenance == "approximate"
    assert "not for navigation" in porto.notes.lower() and "not chart data" in porto.notes.lower()
    assert [round(leg.heading_deg, 1) for leg in porto.legs] == [58.0, 85.0, 30.0]
    assert [round(b.deflection_deg, 1) for b in porto.bends] == [27.0, -55.0]
    for bend in porto.bends:
        assert bend.radius_m == pytest.approx(1600.0, abs=1.0)
    main_curve = porto.bends[1]
    assert main_curve.apex_station_m == pytest.approx(12420.0, abs=5.0)
    assert main_curve.start_station_m == pytest.approx(11653.0, abs=1.0)
    assert main_curve.radius_m / 274.0 == pytest.approx(5.8, abs=0.05)  # R / Loa of the Suezmax
    assert porto.min_width_m / 48.0 == pytest.approx(4.3, abs=0.05)  # width / beam


def test_porto_sudeste_waypoints(porto: Channel) -> None:
    assert porto.n_waypoints == 26 and porto.n_segments == 25
    assert porto.segment_lengths_m[-1] == pytest.approx(porto.length_m - 24 * 650.0, abs=1e-6)
    np.testing.assert_allclose(porto.segment_lengths_m[:8], 650.0, atol=1e-3)  # first leg, straight chords
    # Way-point 1 lies 650 m along 058 deg.
    np.testing.assert_allclose(
        porto.waypoints[1], [650 * math.sin(math.radians(58)), 650 * math.cos(math.radians(58))], atol=0.01
    )
    # Our earlier hand-made way-point table (rounded, and up to ~2 m off exact 650 m spacing) for a few way-points.
    table = {0: (0.0, 0.0), 9: (4995.0, 3034.9), 18: (10815.8, 3567.3), 21: (12247.7, 4756.1), 25: (13350.6, 6666.4)}
    for k, xy in table.items():
        np.testing.assert_allclose(porto.waypoints[k], xy, atol=2.5, err_msg=f"way-point {k}")
    diffs = np.degrees(porto.next_segment_diff_rad)
    assert np.all(diffs[7:10] >= 0) and diffs[7:10].sum() == pytest.approx(27.0, abs=0.5)  # bend 1, starboard
    assert np.all(diffs[16:21] <= 1e-9) and diffs[16:21].sum() == pytest.approx(-55.0, abs=0.5)  # main curve
    assert diffs[-1] == 0.0


def test_tidal_parameters_are_stored(porto: Channel) -> None:
    tidal = porto.tidal_current
    assert tidal is not None
    assert tidal.reference_station_m == 12420.0
    assert tidal.decay_length_m == 2500.0 and tidal.min_speed_ratio == 0.4
    assert tidal.grid_resolution_m == 50.0
    assert dict(tidal.flood_towards_deg)[12420.0] == 75.0
    assert dict(tidal.ebb_towards_deg)[12420.0] == 255.0
    assert porto.frame is not None and porto.frame.crs == "EPSG:32723"


# ---------------------------------------------------------------------------------------------- derived arrays
def test_derived_arrays_are_read_only(porto: Channel) -> None:
    for array in (porto.centerline, porto.waypoints, porto.segment_headings_rad, porto.margin_index.left_indices):
        with pytest.raises(ValueError):
            array[0] = 0


def test_margin_index_covers_the_nearest_margin_segment(porto: Channel) -> None:
    index = porto.margin_index
    assert index.left_offsets.shape == (porto.n_segments + 1,) and index.left_offsets.dtype == np.int64
    assert index.left_indices.dtype == np.int32
    n_left, n_right = len(porto.left_margin) - 1, len(porto.right_margin) - 1
    assert index.left_indices.max() < n_left and index.right_indices.max() < n_right
    assert np.all(np.diff(index.left_offsets) >= 1) and np.all(np.diff(index.right_offsets) >= 1)
    assert index.left_offsets[-1] < n_left * porto.n_segments  # the index prunes
    rng = np.random.default_rng(0)
    for _ in range(400):
        i = int(rng.integers(porto.n_segments))
        a, b = porto.waypoints[i], porto.waypoints[i + 1]
        point = a + rng.uniform(-0.2, 1.2) * (b - a)
        point = point + rng.uniform(-100.0, 100.0) * np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
        if not porto.polygon.contains(shapely.points(point)):
            continue
        for margin, allowed in ((porto.left_margin, index.left_for(i)), (porto.right_margin, index.right_for(i))):
            d = segment_distances(point[None], point[None], margin[:-1], margin[1:])[0]
            assert int(np.argmin(d)) in set(allowed.tolist())


def test_margin_index_reach_is_adjustable(porto: Channel) -> None:
    small = porto.build_margin_index(reach_m=150.0)
    assert small.reach_m == 150.0
    assert small.left_offsets[-1] < porto.margin_index.left_offsets[-1]
    with pytest.raises(ValueError):
        porto.build_margin_index(reach_m=-1.0)


def test_segment_distances_against_shapely() -> None:
    rng = np.random.default_rng(1)
    p0, p1, q0, q1 = (rng.uniform(-10, 10, size=(6, 2)) for _ in range(4))
    d = segment_distances(p0, p1, q0, q1)
    for a in range(6):
        for b in range(6):
            expected = LineString([p0[a], p1[a]]).distance(LineString([q0[b], q1[b]]))
            assert d[a, b] == pytest.approx(expected, abs=1e-9)


def test_partitions_tile_the_channel(porto: Channel, s_curve: Channel) -> None:
    for channel in (porto, s_curve):
        parts = channel.partition_polygons()
        assert len(parts) == channel.n_segments
        assert sum(p.area for p in parts) == pytest.approx(channel.polygon.area, rel=1e-3)
        assert shapely.union_all(parts).area == pytest.approx(channel.polygon.area, rel=1e-3)


def test_generator_arcs_have_the_requested_radius() -> None:
    vertices, headings = route_centerline(((0.0, 0.0), (0.0, 3550.0), (4500.0, 3550.0)), (1600.0,), 25.0)
    arc = vertices[1:-1]
    np.testing.assert_allclose(np.hypot(arc[:, 0] - 1600.0, arc[:, 1] - 1950.0), 1600.0, atol=1e-9)
    assert math.degrees(headings[-1]) == pytest.approx(90.0)
    with pytest.raises(ValueError, match="overlap"):
        route_centerline(((0.0, 0.0), (0.0, 1000.0), (4500.0, 1000.0)), (1600.0,))
