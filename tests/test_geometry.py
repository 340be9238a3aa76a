"""Device geometry (navsim.geometry) against hand-computed values, shapely and the numpy twins.

The Taichi functions run through :func:`navsim.geometry.probe_geometry` (float32 and float64 packings)
on the built-in ``straight`` channel (5 km towards 045 deg, 206 m wide) and ``s-curve`` (1950 m N, a
90 deg R 1600 m turn to starboard, 1300 m E, a 90 deg R 1600 m turn to port, 1950 m N; 250 m wide).
Hull: Loa 275 m x Beam 47.85 m (the paper's Suezmax). Frames: x east, y north, m; headings nautical.
"""

import math
from functools import cache

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from channels.loader import load_channel
from channels.model import Channel, nautical_heading, wrap_angle
from navsim.geometry import ChannelGeometry, geometry_funcs, hull_corners, probe_geometry
from navsim.runtime import ti

LOA, BEAM = 275.0, 47.85  # m
SPACING = 650.0  # way-point spacing, m
PRECISIONS = ("float32", "float64")
#: Tolerance (m) of kernel results against float64 hand/shapely values, per precision.
TOL = {"float32": 0.05, "float64": 1e-6}
#: probe_geometry output columns.
CROSS, ALONG, DIST_END, LEFT, RIGHT, COLLIDED, PROGRESS = range(7)

R = 1600.0  # S-curve bend radius, m
ARC = R * math.pi / 2.0  # one S-curve arc, m
BEND_CENTRES = {1: (1600.0, 1950.0), 2: (2900.0, 5150.0)}  # S-curve bend 1 (starboard), bend 2 (port)
BEND_APEX_STATIONS = {1: 1950.0 + ARC / 2.0, 2: 1950.0 + ARC + 1300.0 + ARC / 2.0}


@cache
def channel(name: str) -> Channel:
    return load_channel(name)


@cache
def geometry(name: str, precision: str) -> ChannelGeometry:
    return ChannelGeometry(channel(name), precision)


def probe(name: str, precision: str, segments, poses) -> np.ndarray:
    """Kernel results (N, 7) in float64 for poses (N, 3) = x, y, psi on path segments (N,)."""
    poses = np.atleast_2d(np.asarray(poses, dtype=np.float64))
    segments = np.broadcast_to(np.asarray(segments, dtype=np.int32), (len(poses),))
    return probe_geometry(geometry(name, precision), segments, poses, LOA, BEAM).astype(np.float64)


def corners(x: float, y: float, psi: float) -> np.ndarray:
    """Hull corners (bow-stbd, bow-port, stern-port, stern-stbd) by hand: body x forward, y starboard."""
    fwd = np.array([math.sin(psi), math.cos(psi)])
    stbd = np.array([math.cos(psi), -math.sin(psi)])
    return np.array([np.array([x, y]) + bx * fwd + by * stbd
                     for bx, by in ((LOA / 2, BEAM / 2), (LOA / 2, -BEAM / 2), (-LOA / 2, -BEAM / 2),
                                    (-LOA / 2, BEAM / 2))])


def pose_with_corner_at(corner: np.ndarray, psi: float, side: int) -> tuple[float, float, float]:
    """Pose (x, y, psi) whose bow corner on ``side`` (+1 starboard, -1 port) lies at ``corner``."""
    fwd = np.array([math.sin(psi), math.cos(psi)])
    stbd = np.array([math.cos(psi), -math.sin(psi)])
    centre = corner - 0.5 * LOA * fwd - side * 0.5 * BEAM * stbd
    return float(centre[0]), float(centre[1]), psi


def segment_of(ch: Channel, x: float, y: float) -> int:
    """The path segment whose centerline stations contain the projection of (x, y)."""
    station = LineString(ch.centerline).project(Point(x, y))
    return int(np.clip(np.searchsorted(ch.waypoint_stations_m, station, side="right") - 1, 0, ch.n_segments - 1))


def s_curve_point(s: float) -> np.ndarray:
    """The exact S-curve centerline at station s (m)."""
    s1, s2, s3 = 1950.0, 1950.0 + ARC, 1950.0 + ARC + 1300.0
    if s <= s1:
        return np.array([0.0, s])
    if s <= s2:
        h = (s - s1) / R
        return np.array([1600.0 - R * math.cos(h), 1950.0 + R * math.sin(h)])
    if s <= s3:
        return np.array([1600.0 + (s - s2), 3550.0])
    if s <= s3 + ARC:
        h = math.pi / 2.0 - (s - s3) / R
        return np.array([2900.0 + R * math.cos(h), 5150.0 - R * math.sin(h)])
    return np.array([4500.0, 5150.0 + (s - s3 - ARC)])


# ---------------------------------------------------------------------------------------------- frame
@pytest.mark.parametrize("precision", PRECISIONS)
def test_straight_frame_hand_values(precision: str) -> None:
    """Point at station s, offset c to starboard, on 045 deg: cross = c, along = s - 650 k, progress s/5000."""
    h = math.radians(45.0)
    u, n = np.array([math.sin(h), math.cos(h)]), np.array([math.cos(h), -math.sin(h)])
    rows, expected = [], []
    for k in range(8):
        seg_len = 450.0 if k == 7 else SPACING
        for along in (-30.0, 0.0, 0.25 * seg_len, 0.9 * seg_len, seg_len + 40.0):
            for cross in (-90.0, -20.0, 0.0, 35.0, 80.0):
                p = (k * SPACING + along) * u + cross * n
                rows.append((k, p[0], p[1], h))
                progress = (k * SPACING + min(max(along, 0.0), seg_len)) / 5000.0
                expected.append((cross, along, math.hypot(seg_len - along, cross), progress))
    rows_a, expected_a = np.array(rows), np.array(expected)
    out = probe("straight", precision, rows_a[:, 0].astype(int), rows_a[:, 1:])
    tol = max(TOL[precision], 2e-3)  # the file's coordinates are rounded to 1 mm
    np.testing.assert_allclose(out[:, [CROSS, ALONG, DIST_END]], expected_a[:, :3], atol=tol)
    np.testing.assert_allclose(out[:, PROGRESS], expected_a[:, 3], atol=1e-6)
    # Left of the path (north-west of a north-east track) is negative.
    left = probe("straight", precision, 0, [(-50.0, 50.0, h)])[0]
    assert left[CROSS] == pytest.approx(-50.0 * math.sqrt(2.0), abs=1e-3)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_s_curve_frame_hand_values(precision: str) -> None:
    """On each chord between exact way-points: cross, along, distance to the end way-point, progress."""
    ch = channel("s-curve")
    stations = [min(k * SPACING, ch.length_m) for k in range(ch.n_waypoints)]
    wps = np.array([s_curve_point(s) for s in stations])
    rows, expected = [], []
    for k in range(ch.n_segments):
        a, b = wps[k], wps[k + 1]
        seg_len = float(np.hypot(*(b - a)))
        u = (b - a) / seg_len
        n = np.array([u[1], -u[0]])  # starboard normal
        for frac in (0.1, 0.5, 0.95):
            for cross in (-70.0, 0.0, 45.0):
                p = a + frac * seg_len * u + cross * n
                rows.append((k, p[0], p[1]))
                expected.append((cross, frac * seg_len, math.hypot((1 - frac) * seg_len, cross),
                                 (stations[k] + frac * seg_len) / ch.length_m))
    rows_a, expected_a = np.array(rows), np.array(expected)
    poses = np.column_stack([rows_a[:, 1:], np.zeros(len(rows_a))])
    out = probe("s-curve", precision, rows_a[:, 0].astype(int), poses)
    # The file samples the arcs every <= 25 m, so its way-points sit within ~0.05 m of the exact curve.
    np.testing.assert_allclose(out[:, [CROSS, ALONG, DIST_END]], expected_a[:, :3], atol=0.15)
    np.testing.assert_allclose(out[:, PROGRESS], expected_a[:, 3], atol=2e-5)
    # Segment 7 runs due east along y = 3550 from x = 1600 + (4550 - 1950 - ARC): north of it is left.
    east = probe("s-curve", precision, 7, [(2000.0, 3600.0, math.pi / 2)])[0]
    assert east[CROSS] == pytest.approx(-50.0, abs=0.1)
    assert east[ALONG] == pytest.approx(2000.0 - (1600.0 + 4550.0 - 1950.0 - ARC), abs=0.1)
    # The end way-point: progress 1, no distance left.
    end = probe("s-curve", precision, ch.n_segments - 1, [(4500.0, 7100.0, 0.0)])[0]
    assert end[PROGRESS] == pytest.approx(1.0, abs=1e-6) and end[DIST_END] == pytest.approx(0.0, abs=0.1)


@cache
def _segment_table_kernel(precision: str):
    funcs = geometry_funcs(precision)

    @ti.kernel
    def table(gf: ti.types.ndarray(), gi: ti.types.ndarray(), out: ti.types.ndarray()):
        for k in range(out.shape[0]):
            out[k, 0] = funcs.segment_heading(gf, gi, 0, k)
            out[k, 1] = funcs.segment_length(gf, gi, 0, k)
            out[k, 2] = funcs.next_segment_diff(gf, gi, 0, k)

    return table


def kernel_segment_table(name: str, precision: str) -> np.ndarray:
    """(heading rad, length m, next-segment difference rad) per path segment, read through the ti.funcs."""
    geo = geometry(name, precision)
    out = np.zeros((geo.n_segments, 3), dtype=np.float32 if precision == "float32" else np.float64)
    _segment_table_kernel(precision)(geo.geo_f, geo.geo_i, out)
    return out.astype(np.float64)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_context_angle_at_each_waypoint(precision: str) -> None:
    """next_segment_diff_rad: heading of segment k+1 minus k (+ = starboard), zero at the channel end."""
    straight = channel("straight")
    assert straight.next_segment_diff_rad.tolist() == pytest.approx([0.0] * 8, abs=1e-7)
    np.testing.assert_allclose(straight.segment_headings_rad, math.pi / 4, atol=1e-7)

    ch = channel("s-curve")
    wps = np.array([s_curve_point(min(k * SPACING, ch.length_m)) for k in range(ch.n_waypoints)])
    headings = nautical_heading(*np.diff(wps, axis=0).T)
    expected = np.append(wrap_angle(np.diff(headings)), 0.0)
    np.testing.assert_allclose(ch.next_segment_diff_rad, expected, atol=2e-4)
    # Hand values: entering arc 1 the chord turns half its arc angle, 650 / (2 R); inside an arc a full 650 / R.
    assert ch.next_segment_diff_rad[2] == pytest.approx(SPACING / (2 * R), abs=2e-4)
    assert ch.next_segment_diff_rad[3] == pytest.approx(SPACING / R, abs=2e-4)
    assert ch.next_segment_diff_rad[9] == pytest.approx(-SPACING / R, abs=2e-4)
    assert ch.next_segment_diff_rad[-1] == 0.0
    assert ch.next_segment_diff_rad[-2] == pytest.approx(0.0, abs=1e-7)  # the last leg is straight

    for name, c in (("straight", straight), ("s-curve", ch)):
        table = kernel_segment_table(name, precision)
        atol = 1e-6 if precision == "float32" else 1e-12
        np.testing.assert_allclose(table[:, 0], c.segment_headings_rad, atol=atol * 10)
        np.testing.assert_allclose(table[:, 1], c.segment_lengths_m, rtol=1e-6)
        np.testing.assert_allclose(table[:, 2], c.next_segment_diff_rad, atol=atol * 10)
        assert table[-1, 2] == 0.0


# ---------------------------------------------------------------------------------------------- collision
#: Straight reaches: (channel, path segment, start of the reach (x, y) m, heading deg, station on it m, half width m).
STRAIGHT_REACHES = {
    "straight": ("straight", 3, (0.0, 0.0), 45.0, 2200.0, 103.0),
    "s-curve-middle-leg": ("s-curve", 7, (1600.0, 3550.0), 90.0, 4875.0 - (1950.0 + ARC), 125.0),
}


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("reach", list(STRAIGHT_REACHES))
@pytest.mark.parametrize("side", [1, -1], ids=["right-margin", "left-margin"])
@pytest.mark.parametrize("corner_in", [0.5, -0.5], ids=["0.5m-inside", "0.5m-outside"])
def test_collision_when_a_corner_crosses_a_straight_margin(precision: str, reach: str, side: int,
                                                          corner_in: float) -> None:
    """Bow yawed 5 deg towards a margin on a straight reach: the bow corner decides the collision."""
    name, k, start, heading_deg, along, half_width = STRAIGHT_REACHES[reach]
    h, yaw = math.radians(heading_deg), math.radians(5.0)
    outermost = 0.5 * LOA * math.sin(yaw) + 0.5 * BEAM * math.cos(yaw)  # cross of the bow corner - centre's, m
    innermost = -outermost  # the opposite stern corner
    offset = side * (half_width - corner_in - outermost)  # centre's cross-track, m (+ = starboard)
    u, n = np.array([math.sin(h), math.cos(h)]), np.array([math.cos(h), -math.sin(h)])
    x, y = np.array(start) + along * u + offset * n
    out = probe(name, precision, k, [(x, y, h + side * yaw)])[0]
    near, far = (RIGHT, LEFT) if side == 1 else (LEFT, RIGHT)
    tol = max(TOL[precision], 2e-3)  # the file's coordinates are rounded to 1 mm
    assert out[CROSS] == pytest.approx(offset, abs=tol)
    assert out[far] == pytest.approx(half_width + side * offset + innermost, abs=tol)
    if corner_in > 0:
        assert out[COLLIDED] == 0.0
        assert out[near] == pytest.approx(corner_in, abs=tol)
    else:
        assert out[COLLIDED] == 1.0
        assert out[near] == 0.0


def _bend_chord(bend: int, bank: str) -> tuple[Channel, np.ndarray, np.ndarray, np.ndarray, str]:
    """The S-curve margin chord at a bend apex: (channel, its start, end, unit normal out of the channel, margin)."""
    ch = channel("s-curve")
    centre = np.array(BEND_CENTRES[bend])
    starboard_turn = bend == 1
    inner_margin = "right" if starboard_turn else "left"
    margin_name = inner_margin if bank == "inner" else ("left" if inner_margin == "right" else "right")
    margin = ch.right_margin if margin_name == "right" else ch.left_margin
    apex = s_curve_point(BEND_APEX_STATIONS[bend])
    apex_dir = (apex - centre) / np.hypot(*(apex - centre))
    mids = 0.5 * (margin[:-1] + margin[1:])
    rel = mids - centre
    j = int(np.argmax(rel @ apex_dir / np.hypot(rel[:, 0], rel[:, 1])))
    a, b = margin[j], margin[j + 1]
    radial = (0.5 * (a + b) - centre) / np.hypot(*(0.5 * (a + b) - centre))
    out_normal = radial if bank == "outer" else -radial
    return ch, a, b, out_normal, margin_name


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("bend", [1, 2], ids=["bend1-starboard", "bend2-port"])
@pytest.mark.parametrize("bank", ["outer", "inner"])
@pytest.mark.parametrize("corner_in", [0.5, -0.5], ids=["0.5m-inside", "0.5m-outside"])
def test_collision_when_a_corner_crosses_a_bend_margin(precision: str, bend: int, bank: str, corner_in: float) -> None:
    """In a bend, the bow corner 0.5 m inside / outside the middle of a margin chord, bow yawed 10 deg to it."""
    ch, a, b, out_normal, margin_name = _bend_chord(bend, bank)
    side = 1 if margin_name == "right" else -1  # the hull side facing that margin
    tangent = nautical_heading(*(b - a))
    psi = float(tangent + side * math.radians(10.0))  # the bow turned towards the margin
    corner = 0.5 * (a + b) - corner_in * out_normal
    x, y, psi = pose_with_corner_at(corner, psi, side)
    hull = corners(x, y, psi)
    others = [c for c in hull if not np.allclose(c, corner)]
    margin_line = LineString(ch.right_margin if margin_name == "right" else ch.left_margin)
    # Set-up check: the three other corners are well inside, the hull is 0.5 m off / across the margin.
    assert len(others) == 3 and min(ch.polygon.exterior.distance(Point(*c)) for c in others) > 20.0
    assert ch.polygon.contains(Polygon(hull)) == (corner_in > 0)
    assert ch.polygon.contains(Point(*corner)) == (corner_in > 0)
    assert Point(*corner).distance(margin_line) == pytest.approx(abs(corner_in), abs=1e-9)
    k = segment_of(ch, x, y)
    out = probe("s-curve", precision, k, [(x, y, psi)])[0]
    near, far = (RIGHT, LEFT) if margin_name == "right" else (LEFT, RIGHT)
    other_margin = ch.left_margin if margin_name == "right" else ch.right_margin
    assert out[far] == pytest.approx(Polygon(hull).distance(LineString(other_margin)), abs=TOL[precision])
    if corner_in > 0:
        assert out[COLLIDED] == 0.0
        assert out[near] == pytest.approx(corner_in, abs=TOL[precision])
    else:
        assert out[COLLIDED] == 1.0
        assert out[near] == 0.0


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("bend", [1, 2], ids=["bend1-starboard", "bend2-port"])
@pytest.mark.parametrize("side_in", [0.5, -0.5], ids=["vertex-0.5m-into-hull", "side-0.5m-clear"])
def test_collision_when_a_margin_vertex_pokes_into_the_hull_side(precision: str, bend: int, side_in: float) -> None:
    """Hull side tangent to the inner bank at a buoy (margin vertex): every corner stays inside the channel."""
    ch = channel("s-curve")
    centre = np.array(BEND_CENTRES[bend])
    margin_name = "right" if bend == 1 else "left"  # inner bank
    margin = ch.right_margin if margin_name == "right" else ch.left_margin
    apex = s_curve_point(BEND_APEX_STATIONS[bend])
    i = int(np.argmin(np.hypot(*(margin - apex).T)))
    vertex = margin[i]
    radial = (vertex - centre) / np.hypot(*(vertex - centre))  # from the bend centre, into the channel
    psi = float(nautical_heading(*(margin[i + 1] - margin[i - 1])))
    side = 1 if margin_name == "right" else -1
    stbd = np.array([math.cos(psi), -math.sin(psi)])
    side_point = vertex - side_in * radial  # midship point of the hull side facing the bank
    x, y = side_point - side * 0.5 * BEAM * stbd
    hull = corners(x, y, psi)
    assert all(ch.polygon.contains(Point(*c)) for c in hull)  # no corner outside: only the vertex can tell
    assert Polygon(hull).contains(Point(*vertex)) == (side_in > 0)  # set-up check
    assert Point(*vertex).distance(Polygon(hull).exterior) == pytest.approx(abs(side_in), abs=1e-9)
    k = segment_of(ch, x, y)
    out = probe("s-curve", precision, k, [(x, y, psi)])[0]
    near = RIGHT if margin_name == "right" else LEFT
    if side_in > 0:
        assert out[COLLIDED] == 1.0
        assert out[near] == 0.0
    else:
        assert out[COLLIDED] == 0.0
        assert out[near] == pytest.approx(-side_in, abs=TOL[precision])


@cache
def shoal_channel() -> Channel:
    """A 400 m wide channel 1000 m due north; a shoal spike of the right bank reaches in to its buoy at (150, 520)."""
    return Channel(name="shoal", title="Shoal spike", source="test", provenance="synthetic",
                   centerline=np.array([[0.0, 0.0], [0.0, 1000.0]]),
                   left_margin=np.array([[-200.0, 0.0], [-200.0, 1000.0]]),
                   right_margin=np.array([[200.0, 0.0], [200.0, 500.0], [150.0, 520.0], [200.0, 540.0],
                                          [200.0, 1000.0]]),
                   min_depth_m=19.0, waypoint_spacing_m=500.0)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize(("bow_corner", "collided", "right_clearance"),
                         [((145.0, 530.0), 0.0, 5.0), ((160.0, 520.0), 1.0, 0.0)],
                         ids=["beside-the-buoy", "into-the-shoal"])
def test_collision_at_a_sharp_margin_vertex(precision: str, bow_corner: tuple[float, float], collided: float,
                                            right_clearance: float) -> None:
    """Heading north with the bow-starboard corner NW of the buoy of a 136 deg shoal spike (the buoy is that
    corner's nearest margin point, so its side comes from both adjacent margin segments: inside), or in the
    shoal. The buoy lies 5 m to starboard of the hull side."""
    ch = shoal_channel()
    geo = ChannelGeometry(ch, precision)
    x, y, psi = pose_with_corner_at(np.array(bow_corner), 0.0, side=1)
    hull = Polygon(corners(x, y, psi))
    assert ch.polygon.contains(hull) == (collided == 0.0)  # set-up check
    k = segment_of(ch, x, y)
    out = probe_geometry(geo, np.array([k]), np.array([(x, y, psi)]), LOA, BEAM).astype(np.float64)[0]
    assert out[COLLIDED] == collided
    assert out[RIGHT] == pytest.approx(right_clearance, abs=TOL[precision])
    assert geo.margin_clearance_numpy(k, x, y, psi, LOA, BEAM)[1:] == pytest.approx((right_clearance, collided))
    assert out[LEFT] == pytest.approx(hull.distance(LineString(ch.left_margin)), abs=TOL[precision])


# ---------------------------------------------------------------------------------------------- random poses
@cache
def random_poses(name: str, n: int, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """(segments (n,), poses (n, 3)): centre within 95 m of the centerline, heading within 12 deg of it."""
    ch = channel(name)
    rng = np.random.default_rng(seed)
    line = LineString(ch.centerline)
    stations = rng.uniform(400.0, ch.length_m - 400.0, n)
    offsets = rng.uniform(-95.0, 95.0, n)
    yaws = np.radians(rng.uniform(-12.0, 12.0, n))
    poses, segments = [], []
    for s, c, yaw in zip(stations, offsets, yaws, strict=True):
        p = np.asarray(line.interpolate(s).coords[0])
        t = ch.centerline_tangent_at(float(s))
        x, y = p + c * np.array([t[1], -t[0]])
        poses.append((x, y, float(nautical_heading(*t)) + yaw))
        segments.append(segment_of(ch, x, y))
    return np.array(segments, dtype=np.int32), np.array(poses)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("name", ["straight", "s-curve", "porto-sudeste"])
def test_clearance_and_collision_against_shapely(name: str, precision: str) -> None:
    """Minimum hull-to-margin distance = shapely Polygon(hull).distance(LineString(margin)); collision =
    the hull is not inside the channel polygon."""
    ch = channel(name)
    segments, poses = random_poses(name, 300)
    out = probe(name, precision, segments, poses)
    left, right = LineString(ch.left_margin), LineString(ch.right_margin)
    inside = 0
    for row, (x, y, psi) in zip(out, poses, strict=True):
        hull = Polygon(corners(x, y, psi))
        if ch.polygon.contains(hull):
            inside += 1
            assert row[COLLIDED] == 0.0
            assert row[LEFT] == pytest.approx(hull.distance(left), abs=TOL[precision])
            assert row[RIGHT] == pytest.approx(hull.distance(right), abs=TOL[precision])
        else:
            assert row[COLLIDED] == 1.0
            crossed = [col for col, line in ((LEFT, left), (RIGHT, right)) if hull.intersects(line)]
            assert crossed and all(row[col] == 0.0 for col in crossed)
    assert 50 < inside < 280  # both outcomes are exercised


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("name", ["straight", "s-curve"])
def test_kernel_matches_numpy_twins(name: str, precision: str) -> None:
    """segment_frame_numpy / margin_clearance_numpy (float64) agree with the kernel; hull_corners with ours."""
    geo = geometry(name, precision)
    segments, poses = random_poses(name, 300)
    segments, poses = segments[:120], poses[:120]
    out = probe(name, precision, segments, poses)
    cross, along, dist_end = geo.segment_frame_numpy(segments, poses[:, 0], poses[:, 1])
    np.testing.assert_allclose(out[:, CROSS], cross, atol=TOL[precision])
    np.testing.assert_allclose(out[:, ALONG], along, atol=TOL[precision])
    np.testing.assert_allclose(out[:, DIST_END], dist_end, atol=TOL[precision])
    for k, (x, y, psi), row in zip(segments, poses, out, strict=True):
        np.testing.assert_allclose(hull_corners(x, y, psi, LOA, BEAM), corners(x, y, psi), atol=1e-9)
        dl, dr, collided = geo.margin_clearance_numpy(int(k), x, y, psi, LOA, BEAM)
        assert (row[LEFT], row[RIGHT]) == pytest.approx((dl, dr), abs=TOL[precision])
        assert bool(row[COLLIDED]) == collided
