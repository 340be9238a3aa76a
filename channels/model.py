"""The :class:`Channel` dataclass and its derived host-side geometry (numpy + shapely).

Frame: local metric, x east, y north, metres. Headings are nautical: radians clockwise from north,
in [0, 2 pi), so a heading ``h`` points along ``(sin h, cos h)``. Turn angles are signed with
**positive = turn to starboard** (clockwise seen from above), wrapped to (-pi, pi].

A channel is a centerline and two margin polylines (buoy lines), all ordered from the entrance to the
channel end; "left" is the port side looking towards the end. Way-points are laid along the centerline
every ``waypoint_spacing_m`` from the entrance, the channel end being the last one; the chords between
consecutive way-points are the *path segments* the vessel tracks (paper sec. III-B).

Every geometric check raises :class:`~channels.errors.ChannelFileError` with a message of the form
``"<file or name>: <field>: <problem>"``; nothing is repaired.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from channels.errors import ChannelFileError

#: Accepted values of :attr:`Channel.provenance`.
PROVENANCES = ("approximate", "chart", "synthetic")

#: Slack allowed by the "inside the channel polygon" checks, m (absorbs rounding of file coordinates).
GEOMETRY_TOLERANCE_M = 0.01

#: Leg detection: a run of centerline segments whose headings stay within this of the run's first heading.
LEG_HEADING_TOLERANCE_DEG = 0.5
#: Leg detection: shortest run reported as a straight leg, m; shorter runs belong to bends.
LEG_MIN_LENGTH_M = 100.0
#: Leg detection: end segments of a run deviating more than this from its longest segment go to the bends.
LEG_TRIM_TOLERANCE_DEG = 0.02

#: A way-point remainder shorter than this is not a separate last segment (the end replaces it), m.
_WAYPOINT_REMAINDER_M = 1e-6

#: Largest coordinate magnitude accepted, m (local frame; far beyond any channel, small enough that squared
#: distances cannot overflow).
MAX_COORDINATE_M = 1e9
#: Most way-points a channel may have (``waypoint_spacing_m`` too small for the channel length otherwise).
MAX_WAYPOINTS = 10_000

#: Builds the error for (field name, problem); the channel's label is bound in.
FailFn = Callable[[str, str], ChannelFileError]


def wrap_angle(angle_rad: np.ndarray | float) -> np.ndarray:
    """Angle(s) wrapped to (-pi, pi], rad."""
    return np.pi - np.mod(np.pi - np.asarray(angle_rad, dtype=np.float64), 2.0 * np.pi)


def nautical_heading(dx: np.ndarray | float, dy: np.ndarray | float) -> np.ndarray:
    """Nautical heading of the vector (dx east, dy north), rad clockwise from north in [0, 2 pi)."""
    heading = np.mod(np.arctan2(dx, dy), 2.0 * np.pi)
    return np.where(heading >= 2.0 * np.pi, 0.0, heading)  # mod of a tiny negative angle rounds to 2 pi


@dataclass(frozen=True)
class Frame:
    """Where the local frame sits in a projected CRS (optional ``[frame]`` of a channel file).

    The local frame is the CRS's axes translated to the origin (no rotation): ``easting = x +
    origin_easting_m``, ``northing = y + origin_northing_m``. ``origin_lat_deg``/``origin_lon_deg``
    (WGS 84 degrees, south and west negative) are informative.
    """

    crs: str
    origin_easting_m: float | None = None
    origin_northing_m: float | None = None
    origin_lat_deg: float | None = None
    origin_lon_deg: float | None = None


DirectionSpec = float | tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class TidalCurrentParams:
    """Parameters of the synthetic flood/ebb current pattern (stored here, the fields are made elsewhere).

    Directions are nautical degrees the current sets *towards*. Each is either one number or a tuple of
    ``(station_m, deg)`` pairs with strictly increasing stations (the direction turns with the bay along
    the centerline; the field generator, ``navsim.fields.tidal``, interpolates between pairs along the
    shorter turn and holds the end values).
    The scenario's current speed applies at ``reference_station_m`` (the main curve); far from it the
    speed tends to ``min_speed_ratio`` times that speed over ``decay_length_m`` (m). The field grid has
    ``grid_resolution_m`` spacing and extends ``grid_margin_m`` beyond the channel's bounding box.
    """

    flood_towards_deg: DirectionSpec
    ebb_towards_deg: DirectionSpec
    reference_station_m: float
    decay_length_m: float
    min_speed_ratio: float
    grid_resolution_m: float = 50.0
    grid_margin_m: float = 1000.0


@dataclass(frozen=True)
class Leg:
    """A straight stretch of the centerline (for reporting). Stations and lengths in m, heading in deg."""

    index: int
    start_station_m: float
    end_station_m: float
    heading_deg: float
    start_xy: tuple[float, float]
    end_xy: tuple[float, float]

    @property
    def length_m(self) -> float:
        return self.end_station_m - self.start_station_m


@dataclass(frozen=True)
class Bend:
    """A curved stretch between legs (for reporting).

    ``deflection_deg`` is signed, positive = turn to starboard. ``radius_m`` is a least-squares circle fit
    over the stretch's vertices (0 for a sharp corner at a single vertex); ``centre_xy`` is None there.
    """

    index: int
    start_station_m: float
    end_station_m: float
    deflection_deg: float
    radius_m: float
    centre_xy: tuple[float, float] | None

    @property
    def arc_length_m(self) -> float:
        return self.end_station_m - self.start_station_m

    @property
    def apex_station_m(self) -> float:
        """Mid-station of the bend, m (the apex of a circular arc)."""
        return 0.5 * (self.start_station_m + self.end_station_m)


@dataclass(frozen=True, eq=False)
class MarginIndex:
    """Margin segments within ``reach_m`` of each path segment, in CSR layout.

    Margin segment ``j`` of the left margin runs from ``left_margin[j]`` to ``left_margin[j + 1]``. The
    left-margin segments near path segment ``i`` are ``left_indices[left_offsets[i]:left_offsets[i + 1]]``
    (int32, ascending); the same for the right margin. A point within ``reach_m - w`` of path segment ``i``,
    where ``w`` is the largest distance from it to the nearest point of a margin, finds that nearest point
    among the listed segments.
    """

    reach_m: float
    left_offsets: np.ndarray
    left_indices: np.ndarray
    right_offsets: np.ndarray
    right_indices: np.ndarray

    def left_for(self, segment: int) -> np.ndarray:
        """Indices of the left-margin segments near path segment ``segment``."""
        return self.left_indices[self.left_offsets[segment] : self.left_offsets[segment + 1]]

    def right_for(self, segment: int) -> np.ndarray:
        """Indices of the right-margin segments near path segment ``segment``."""
        return self.right_indices[self.right_offsets[segment] : self.right_offsets[segment + 1]]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distances (A, B) between segments p0[a]-p1[a] (A, 2) and q0[b]-q1[b] (B, 2), m."""
    p0, p1 = p0[:, None, :], p1[:, None, :]
    q0, q1 = q0[None, :, :], q1[None, :, :]

    def point_to_segment(pt: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        ab = b - a
        denom = np.maximum(np.sum(ab * ab, axis=-1), 1e-300)
        t = np.clip(np.sum((pt - a) * ab, axis=-1) / denom, 0.0, 1.0)
        return np.linalg.norm(pt - (a + t[..., None] * ab), axis=-1)

    def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    d = np.minimum.reduce(
        [
            point_to_segment(p0, q0, q1),
            point_to_segment(p1, q0, q1),
            point_to_segment(q0, p0, p1),
            point_to_segment(q1, p0, p1),
        ]
    )
    r, s = p1 - p0, q1 - q0
    d1, d2 = cross(r, q0 - p0), cross(r, q1 - p0)
    d3, d4 = cross(s, p0 - q0), cross(s, p1 - q0)
    proper = (d1 * d2 < 0) & (d3 * d4 < 0)
    return np.where(proper, 0.0, d)


def fit_circle(points: np.ndarray) -> tuple[float, float, float]:
    """Least-squares (Kasa) circle through ``points`` (N >= 3, 2): ``(centre_x, centre_y, radius)`` in m."""
    mean = points.mean(axis=0)
    local = points - mean
    a = np.column_stack([2.0 * local, np.ones(len(local))])
    b = np.sum(local * local, axis=1)
    (cx, cy, c), *_ = np.linalg.lstsq(a, b, rcond=None)
    return float(cx + mean[0]), float(cy + mean[1]), float(math.sqrt(max(c + cx * cx + cy * cy, 0.0)))


@dataclass(frozen=True, eq=False)
class Channel:
    """A navigation channel: metadata, polylines (x east, y north, m) and derived geometry.

    Input fields are validated at construction; derived fields (``init=False``) are computed then and
    are read-only numpy arrays. ``path`` is the file it came from (None when built in code).
    """

    name: str
    title: str
    source: str
    provenance: str
    centerline: np.ndarray
    left_margin: np.ndarray
    right_margin: np.ndarray
    min_depth_m: float
    waypoint_spacing_m: float = 650.0
    notes: str = ""
    frame: Frame | None = None
    tidal_current: TidalCurrentParams | None = None
    path: Path | None = None

    #: Cumulative centerline length at each centerline vertex (K,), m.
    stations_m: np.ndarray = field(init=False, repr=False)
    #: Total centerline length, m.
    length_m: float = field(init=False)
    #: Way-points (M, 2), m: every ``waypoint_spacing_m`` from the entrance, the channel end last.
    waypoints: np.ndarray = field(init=False, repr=False)
    #: Centerline station of each way-point (M,), m.
    waypoint_stations_m: np.ndarray = field(init=False, repr=False)
    #: Chord length of each path segment (M - 1,), m (the last may be shorter than the spacing).
    segment_lengths_m: np.ndarray = field(init=False, repr=False)
    #: Nautical heading of each path segment (M - 1,), rad in [0, 2 pi).
    segment_headings_rad: np.ndarray = field(init=False, repr=False)
    #: Heading of the next segment minus this one's (M - 1,), rad in (-pi, pi], + = starboard; 0 for the last.
    next_segment_diff_rad: np.ndarray = field(init=False, repr=False)
    #: Channel polygon: left margin then the reversed right margin.
    polygon: Polygon = field(init=False, repr=False)
    #: Smallest distance between the two margins, m.
    min_width_m: float = field(init=False)
    #: Straight legs and bends detected on the centerline (reporting).
    legs: tuple[Leg, ...] = field(init=False, repr=False)
    bends: tuple[Bend, ...] = field(init=False, repr=False)
    #: Margin segments near each path segment, with the default reach (see :meth:`build_margin_index`).
    margin_index: MarginIndex = field(init=False, repr=False)

    # ------------------------------------------------------------------ construction
    def __post_init__(self) -> None:
        label = str(self.path) if self.path is not None else (self.name or "<channel>")

        def fail(field_name: str, problem: str) -> ChannelFileError:
            return ChannelFileError(f"{label}: {field_name}: {problem}")

        if not isinstance(self.name, str) or not self.name.strip():
            raise fail("name", "must be a non-empty string")
        if self.provenance not in PROVENANCES:
            raise fail("provenance", f"must be one of {', '.join(PROVENANCES)}, got {self.provenance!r}")
        for key in ("min_depth_m", "waypoint_spacing_m"):
            value = getattr(self, key)
            is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not (is_number and math.isfinite(value) and value > 0):
                raise fail(f"geometry.{key}", f"must be a finite number > 0, got {value!r}")

        polylines = {}
        for key in ("centerline", "left_margin", "right_margin"):
            polylines[key] = _checked_polyline(getattr(self, key), f"geometry.{key}", fail)
            object.__setattr__(self, key, _readonly(polylines[key]))
        center, left, right = polylines["centerline"], polylines["left_margin"], polylines["right_margin"]

        left_line, right_line, center_line = LineString(left), LineString(right), LineString(center)
        for key, line in (("centerline", center_line), ("left_margin", left_line), ("right_margin", right_line)):
            if not line.is_simple:
                raise fail(f"geometry.{key}", "polyline intersects itself")
        if left_line.intersects(right_line):
            where = shapely.get_coordinates(left_line.intersection(right_line))[0]
            raise fail(
                "geometry.left_margin/right_margin",
                f"the margins cross or touch each other near ({where[0]:.1f}, {where[1]:.1f})",
            )
        polygon = Polygon(np.vstack([left, right[::-1]]))
        if not polygon.is_valid:
            raise fail(
                "geometry.left_margin/right_margin",
                f"left margin + reversed right margin is not a valid polygon ({shapely.is_valid_reason(polygon)});"
                " are both ordered from the entrance to the end?",
            )
        if polygon.exterior.is_ccw:
            raise fail(
                "geometry.left_margin/right_margin",
                "the left margin lies to starboard of the right one (left = port side looking towards the end)",
            )
        tolerant_polygon = polygon.buffer(GEOMETRY_TOLERANCE_M)
        if not tolerant_polygon.covers(center_line):
            outside = shapely.get_coordinates(center_line.difference(tolerant_polygon))[0]
            station = center_line.project(Point(outside))
            raise fail(
                "geometry.centerline",
                f"leaves the channel polygon near ({outside[0]:.1f}, {outside[1]:.1f}), station {station:.1f} m",
            )

        steps = np.linalg.norm(np.diff(center, axis=0), axis=1)
        stations = np.concatenate([[0.0], np.cumsum(steps)])
        length = float(stations[-1])
        spacing = float(self.waypoint_spacing_m)
        if spacing > length:
            raise fail(
                "geometry.waypoint_spacing_m",
                f"{spacing:g} m is longer than the channel ({length:.1f} m)",
            )
        if length / spacing > MAX_WAYPOINTS:
            raise fail(
                "geometry.waypoint_spacing_m",
                f"{spacing:g} m gives more than {MAX_WAYPOINTS} way-points on the {length:.1f} m channel",
            )
        wp_stations = _waypoint_stations(length, spacing)
        waypoints = np.column_stack(
            [np.interp(wp_stations, stations, center[:, 0]), np.interp(wp_stations, stations, center[:, 1])]
        )
        for i in range(len(waypoints) - 1):
            chord = LineString(waypoints[i : i + 2])
            if not tolerant_polygon.covers(chord):
                raise fail(
                    "geometry.waypoint_spacing_m",
                    f"path segment {i} (way-points {i}->{i + 1}, stations {wp_stations[i]:.1f}-"
                    f"{wp_stations[i + 1]:.1f} m) leaves the channel polygon; use a shorter spacing",
                )
        deltas = np.diff(waypoints, axis=0)
        headings = nautical_heading(deltas[:, 0], deltas[:, 1])
        next_diff = np.zeros_like(headings)
        next_diff[:-1] = wrap_angle(headings[1:] - headings[:-1])

        object.__setattr__(self, "stations_m", _readonly(stations))
        object.__setattr__(self, "length_m", length)
        object.__setattr__(self, "waypoint_stations_m", _readonly(wp_stations))
        object.__setattr__(self, "waypoints", _readonly(waypoints))
        object.__setattr__(self, "segment_lengths_m", _readonly(np.linalg.norm(deltas, axis=1)))
        object.__setattr__(self, "segment_headings_rad", _readonly(headings))
        object.__setattr__(self, "next_segment_diff_rad", _readonly(next_diff))
        object.__setattr__(self, "polygon", polygon)
        object.__setattr__(self, "min_width_m", float(left_line.distance(right_line)))
        legs, bends = _legs_and_bends(center, stations)
        object.__setattr__(self, "legs", legs)
        object.__setattr__(self, "bends", bends)
        object.__setattr__(self, "margin_index", self.build_margin_index())

        if self.tidal_current is not None:
            _check_tidal(self.tidal_current, length, fail)
        if self.frame is not None:
            _check_frame(self.frame, fail)

    # ------------------------------------------------------------------ derived views
    @property
    def n_waypoints(self) -> int:
        return int(len(self.waypoints))

    @property
    def n_segments(self) -> int:
        """Number of path segments (way-points minus one)."""
        return int(len(self.waypoints) - 1)

    @property
    def max_margin_offset_m(self) -> float:
        """Largest distance from a margin vertex to the centerline, m (about half the widest width)."""
        center_line = LineString(self.centerline)
        vertices = shapely.points(np.vstack([self.left_margin, self.right_margin]))
        return float(np.max(shapely.distance(center_line, vertices)))

    def build_margin_index(self, reach_m: float | None = None) -> MarginIndex:
        """Margin segments within ``reach_m`` (m) of each path segment chord.

        Default reach: 4 x :attr:`max_margin_offset_m` (about two channel widths), which covers a vessel
        anywhere within one channel width of its path segment, overshoot of the way-point included.
        """
        reach = 4.0 * self.max_margin_offset_m if reach_m is None else float(reach_m)
        if not (math.isfinite(reach) and reach > 0):
            raise ValueError(f"reach_m must be a finite number > 0, got {reach_m!r}")
        wp = self.waypoints

        def csr(margin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            near = segment_distances(wp[:-1], wp[1:], margin[:-1], margin[1:]) <= reach
            offsets = np.concatenate([[0], np.cumsum(near.sum(axis=1))]).astype(np.int64)
            indices = np.nonzero(near)[1].astype(np.int32)
            return _readonly(offsets), _readonly(indices)

        left_offsets, left_indices = csr(self.left_margin)
        right_offsets, right_indices = csr(self.right_margin)
        return MarginIndex(reach, left_offsets, left_indices, right_offsets, right_indices)

    def centerline_tangent_at(self, station_m: float) -> np.ndarray:
        """Unit tangent (east, north) of the centerline at ``station_m`` (m); at a vertex, the mean direction."""
        directions = np.diff(self.centerline, axis=0)
        directions /= np.linalg.norm(directions, axis=1)[:, None]
        k = int(np.clip(np.searchsorted(self.stations_m, station_m, side="right") - 1, 0, len(directions) - 1))
        tangent = directions[k]
        if k > 0 and abs(station_m - self.stations_m[k]) < 1e-9:
            tangent = directions[k - 1] + directions[k]
        return tangent / np.linalg.norm(tangent)

    def partition_polygons(self) -> list[Polygon]:
        """The channel split at every way-point, across the centerline: one polygon per path segment (Fig. 5)."""
        half = 3.0 * self.max_margin_offset_m
        normals = []
        for station in self.waypoint_stations_m:
            tx, ty = self.centerline_tangent_at(float(station))
            normals.append((-ty, tx))
        normals_arr = np.asarray(normals)
        parts = []
        for i in range(self.n_segments):
            a, b = self.waypoints[i], self.waypoints[i + 1]
            na, nb = normals_arr[i], normals_arr[i + 1]
            quad = shapely.make_valid(Polygon([a + half * na, b + half * nb, b - half * nb, a - half * na]))
            parts.append(self.polygon.intersection(quad))
        return parts


def _checked_polyline(value: object, field_name: str, fail: FailFn) -> np.ndarray:
    """``value`` as a float64 (K, 2) array with K >= 2, finite, no repeated consecutive points."""
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise fail(field_name, f"must be a list of [x, y] number pairs ({exc})") from None
    if array.ndim != 2 or array.shape[1] != 2:
        raise fail(field_name, f"must be a list of [x, y] pairs, got shape {array.shape}")
    if len(array) < 2:
        raise fail(field_name, f"needs at least two points, got {len(array)}")
    bad = np.nonzero(~np.all(np.isfinite(array), axis=1))[0]
    if bad.size:
        raise fail(field_name, f"point {bad[0]} is not finite: {array[bad[0]].tolist()}")
    far = np.nonzero(np.any(np.abs(array) > MAX_COORDINATE_M, axis=1))[0]
    if far.size:
        raise fail(field_name, f"point {far[0]} is beyond {MAX_COORDINATE_M:g} m of the origin: "
                               f"{array[far[0]].tolist()}")
    repeated = np.nonzero(np.all(np.diff(array, axis=0) == 0.0, axis=1))[0]
    if repeated.size:
        k = int(repeated[0])
        raise fail(field_name, f"points {k} and {k + 1} coincide (zero-length segment)")
    return array


def _waypoint_stations(length_m: float, spacing_m: float) -> np.ndarray:
    """Stations 0, s, 2s, ... below the end, then the end itself (m)."""
    count = int(math.floor(length_m / spacing_m + 1e-12))
    stations = np.arange(count + 1, dtype=np.float64) * spacing_m
    if length_m - stations[-1] > _WAYPOINT_REMAINDER_M:
        stations = np.append(stations, length_m)
    else:
        stations[-1] = length_m
    return stations


def _legs_and_bends(center: np.ndarray, stations: np.ndarray) -> tuple[tuple[Leg, ...], tuple[Bend, ...]]:
    """Straight legs (runs of near-equal heading, at least LEG_MIN_LENGTH_M long) and the bends between them."""
    deltas = np.diff(center, axis=0)
    headings = nautical_heading(deltas[:, 0], deltas[:, 1])
    lengths = np.diff(stations)
    tol = math.radians(LEG_HEADING_TOLERANCE_DEG)

    runs: list[tuple[int, int]] = []  # [first, last] segment index, inclusive
    start = 0
    for k in range(1, len(headings) + 1):
        if k == len(headings) or abs(wrap_angle(headings[k] - headings[start])) > tol:
            runs.append((start, k - 1))
            start = k
    trim = math.radians(LEG_TRIM_TOLERANCE_DEG)
    straight_runs = []
    for a, b in runs:
        reference = headings[a + int(np.argmax(lengths[a : b + 1]))]
        while a < b and abs(wrap_angle(headings[a] - reference)) > trim:
            a += 1
        while b > a and abs(wrap_angle(headings[b] - reference)) > trim:
            b -= 1
        if lengths[a : b + 1].sum() >= LEG_MIN_LENGTH_M:
            straight_runs.append((a, b))

    legs = []
    for index, (a, b) in enumerate(straight_runs):
        chord = center[b + 1] - center[a]
        legs.append(
            Leg(
                index=index,
                start_station_m=float(stations[a]),
                end_station_m=float(stations[b + 1]),
                heading_deg=float(math.degrees(nautical_heading(chord[0], chord[1]))),
                start_xy=(float(center[a, 0]), float(center[a, 1])),
                end_xy=(float(center[b + 1, 0]), float(center[b + 1, 1])),
            )
        )

    # Curved stretches: the segments between consecutive legs (and before the first / after the last).
    boundaries = [-1] + [x for run in straight_runs for x in run] + [len(headings)]
    turns = wrap_angle(headings[1:] - headings[:-1])  # turn at interior vertex k + 1
    bends = []
    for gap in range(0, len(boundaries), 2):
        first_seg, last_seg = boundaries[gap] + 1, boundaries[gap + 1] - 1  # curved segments, inclusive
        v_first, v_last = first_seg, last_seg + 1  # vertices bounding the stretch
        inner = list(range(max(v_first, 1), min(v_last, len(center) - 2) + 1))
        deflection = float(np.sum(turns[[v - 1 for v in inner]])) if inner else 0.0
        if abs(deflection) <= tol:
            continue
        pts = center[v_first : v_last + 1]
        if len(pts) >= 3:
            cx, cy, radius = fit_circle(pts)
            centre: tuple[float, float] | None = (cx, cy)
        elif len(pts) == 2:
            radius = float(np.linalg.norm(pts[1] - pts[0]) / (2.0 * math.sin(abs(deflection) / 2.0)))
            centre = None
        else:
            radius, centre = 0.0, None
        bends.append(
            Bend(
                index=len(bends),
                start_station_m=float(stations[v_first]),
                end_station_m=float(stations[v_last]),
                deflection_deg=math.degrees(deflection),
                radius_m=radius,
                centre_xy=centre,
            )
        )
    return tuple(legs), tuple(bends)


def _check_direction(spec: DirectionSpec, field_name: str, fail: FailFn) -> None:
    if isinstance(spec, (int, float)):
        pairs: tuple[tuple[float, float], ...] = ((0.0, float(spec)),)
    else:
        pairs = tuple(spec)
        if not pairs:
            raise fail(field_name, "needs at least one [station_m, deg] pair")
    previous = -math.inf
    for k, (station, degrees) in enumerate(pairs):
        if not (math.isfinite(station) and station >= 0):
            raise fail(field_name, f"pair {k}: station must be a finite number >= 0 m, got {station!r}")
        if station <= previous:
            raise fail(field_name, f"pair {k}: stations must increase strictly ({station!r} after {previous!r})")
        if not (math.isfinite(degrees) and 0.0 <= degrees < 360.0):
            raise fail(field_name, f"pair {k}: direction must be in [0, 360) deg, got {degrees!r}")
        previous = station


def _check_tidal(params: TidalCurrentParams, length_m: float, fail: FailFn) -> None:
    _check_direction(params.flood_towards_deg, "tidal_current.flood_towards_deg", fail)
    _check_direction(params.ebb_towards_deg, "tidal_current.ebb_towards_deg", fail)
    s_ref = params.reference_station_m
    if not (math.isfinite(s_ref) and 0.0 <= s_ref <= length_m):
        raise fail("tidal_current.reference_station_m", f"must lie on the channel, 0-{length_m:.1f} m, got {s_ref!r}")
    for key in ("decay_length_m", "grid_resolution_m"):
        value = getattr(params, key)
        if not (math.isfinite(value) and value > 0):
            raise fail(f"tidal_current.{key}", f"must be a finite number > 0, got {value!r}")
    if not (math.isfinite(params.grid_margin_m) and params.grid_margin_m >= 0):
        raise fail("tidal_current.grid_margin_m", f"must be a finite number >= 0, got {params.grid_margin_m!r}")
    if not (math.isfinite(params.min_speed_ratio) and 0.0 <= params.min_speed_ratio <= 1.0):
        raise fail("tidal_current.min_speed_ratio", f"must be in [0, 1], got {params.min_speed_ratio!r}")


def _check_frame(frame: Frame, fail: FailFn) -> None:
    if not isinstance(frame.crs, str) or not frame.crs.strip():
        raise fail("frame.crs", "must be a non-empty string (e.g. 'EPSG:32723')")
    for a, b in (("origin_easting_m", "origin_northing_m"), ("origin_lat_deg", "origin_lon_deg")):
        if (getattr(frame, a) is None) != (getattr(frame, b) is None):
            raise fail(f"frame.{a}/{b}", "give both or neither")
    for key, low, high in (("origin_lat_deg", -90.0, 90.0), ("origin_lon_deg", -180.0, 180.0)):
        value = getattr(frame, key)
        if value is not None and not (math.isfinite(value) and low <= value <= high):
            raise fail(f"frame.{key}", f"must be in [{low:g}, {high:g}] deg, got {value!r}")
    for key in ("origin_easting_m", "origin_northing_m"):
        value = getattr(frame, key)
        if value is not None and not math.isfinite(value):
            raise fail(f"frame.{key}", f"must be finite, got {value!r}")
