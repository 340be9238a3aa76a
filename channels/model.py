"""The :class:`Channel` dataclass: its inputs, their validation, and the derived geometry it holds.

Frame: local metric, x east, y north, metres; headings and turn angles as in :mod:`channels.geometry`,
which computes every derived field (way-points, headings, legs and bends, margin index, partitions).
The names of that module that other packages use are re-exported here.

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

from channels import geometry
from channels.crs import projected_crs
from channels.errors import ChannelFileError
from channels.geometry import (
    LEG_HEADING_TOLERANCE_DEG,
    LEG_MIN_LENGTH_M,
    LEG_TRIM_TOLERANCE_DEG,
    Bend,
    Leg,
    MarginIndex,
    fit_circle,
    nautical_heading,
    readonly,
    segment_distances,
    wrap_angle,
)
from channels.limits import GRID_RESOLUTION_RANGE_M, MAX_GRID_CELLS, MAX_GRID_MARGIN_M, MAX_LINE_POINTS

__all__ = ["GEOMETRY_TOLERANCE_M", "LEG_HEADING_TOLERANCE_DEG", "LEG_MIN_LENGTH_M", "LEG_TRIM_TOLERANCE_DEG",
           "MAX_COORDINATE_M", "MAX_WAYPOINTS", "PROVENANCES", "Bend", "Channel", "DirectionSpec", "FailFn", "Frame",
           "Leg", "MarginIndex", "TidalCurrentParams", "fit_circle", "nautical_heading", "segment_distances",
           "wrap_angle"]

#: Accepted values of :attr:`Channel.provenance`.
PROVENANCES = ("approximate", "chart", "synthetic")

#: Slack allowed by the "inside the channel polygon" checks, m (absorbs rounding of file coordinates).
GEOMETRY_TOLERANCE_M = 0.01

#: Largest coordinate magnitude accepted, m (local frame; far beyond any channel, small enough that squared
#: distances cannot overflow).
MAX_COORDINATE_M = 1e9
#: Way-point spacing along the path, m (paper III-B: way-points every 650 m)
WAYPOINT_SPACING_M = 650.0
#: Most way-points a channel may have (``waypoint_spacing_m`` too small for the channel length otherwise).
MAX_WAYPOINTS = 10_000

#: Builds the error for (field name, problem); the channel's label is bound in.
FailFn = Callable[[str, str], ChannelFileError]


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


#: the cross-section of a channel file without a [bathymetry] table (assumptions, as Porto Sudeste's): banks
#: rising 1 m per 5 m (1:5) from the dredged depth to an overbank this many metres shallower
DEFAULT_BANK_SLOPE = 5.0
DEFAULT_TRENCH_HEIGHT_M = 8.0
DEPTH_GRID_RESOLUTION_M = 25.0
DEPTH_GRID_MARGIN_M = 1000.0


@dataclass(frozen=True)
class Bathymetry:
    """The depth (m below the chart datum, + down) around a channel: a parametric cross-section or a grid file.

    Parametric: ``dredged_depth_m`` between the margins (default: ``geometry.min_depth_m``), banks of slope
    1:``bank_slope`` (horizontal metres per metre of rise; 0 = vertical walls) outside them up to the
    ``outside_depth_m`` of the surrounding water (0: banks that pierce the surface, i.e. land), sampled on a
    grid of ``grid_resolution_m`` reaching ``grid_margin_m`` beyond the margins. Grid file: ``grid`` (an NPZ,
    CSV or NetCDF file, path relative to the channel file; the same readers as current grids) with the depth
    in ``variable`` on the axes ``coords`` (channel frame, m).
    """

    dredged_depth_m: float | None = None
    outside_depth_m: float | None = None
    bank_slope: float = DEFAULT_BANK_SLOPE
    grid_resolution_m: float = DEPTH_GRID_RESOLUTION_M
    grid_margin_m: float = DEPTH_GRID_MARGIN_M
    grid: str | None = None
    variable: str = "depth"
    coords: tuple[str, str] = ("x", "y")
    notes: str = ""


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
class CurrentGrids:
    """A hydrodynamic model's current per tide (optional ``[current_grids]`` of a channel file), in place of the
    synthetic pattern.

    ``ebb`` and ``flood`` name grid files (NPZ, CSV or NetCDF, paths relative to the channel file; lon/lat or
    another CRS is reprojected through ``[frame]``). A scenario of that tide sails the file's field scaled so that
    its speed at ``reference_station_m`` (default: ``[tidal_current]``'s) is the scenario's current speed:
    the spatial pattern is the model's, the strength the scenario's (as for the synthetic pattern).
    """

    ebb: str | None = None
    flood: str | None = None
    reference_station_m: float | None = None
    variables: tuple[str, str] | None = None
    coords: tuple[str, str] | None = None

    def file_for(self, tide: str) -> str | None:
        return {"ebb": self.ebb, "flood": self.flood}.get(tide)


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
    waypoint_spacing_m: float = WAYPOINT_SPACING_M
    notes: str = ""
    frame: Frame | None = None
    tidal_current: TidalCurrentParams | None = None
    bathymetry: Bathymetry | None = None
    path: Path | None = None
    current_grids: CurrentGrids | None = None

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
    #: Heading of the next segment minus this one's (M - 1,), rad in [-pi, pi), + = starboard; 0 for the last.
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
            object.__setattr__(self, key, readonly(polylines[key]))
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
        _check_orientation(center, left, right, fail)
        tolerant_polygon = polygon.buffer(GEOMETRY_TOLERANCE_M)
        if not tolerant_polygon.covers(center_line):
            outside = shapely.get_coordinates(center_line.difference(tolerant_polygon))[0]
            station = center_line.project(Point(outside))
            raise fail(
                "geometry.centerline",
                f"leaves the channel polygon near ({outside[0]:.1f}, {outside[1]:.1f}), station {station:.1f} m",
            )

        stations = geometry.vertex_stations(center)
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
        wp_stations = geometry.waypoint_stations(length, spacing)
        waypoints = geometry.points_at(center, stations, wp_stations)
        for i in range(len(waypoints) - 1):
            chord = LineString(waypoints[i : i + 2])
            if not tolerant_polygon.covers(chord):
                raise fail(
                    "geometry.waypoint_spacing_m",
                    f"path segment {i} (way-points {i}->{i + 1}, stations {wp_stations[i]:.1f}-"
                    f"{wp_stations[i + 1]:.1f} m) leaves the channel polygon; use a shorter spacing",
                )
        segment_lengths, headings, next_diff = geometry.path_segments(waypoints)

        object.__setattr__(self, "stations_m", readonly(stations))
        object.__setattr__(self, "length_m", length)
        object.__setattr__(self, "waypoint_stations_m", readonly(wp_stations))
        object.__setattr__(self, "waypoints", readonly(waypoints))
        object.__setattr__(self, "segment_lengths_m", readonly(segment_lengths))
        object.__setattr__(self, "segment_headings_rad", readonly(headings))
        object.__setattr__(self, "next_segment_diff_rad", readonly(next_diff))
        object.__setattr__(self, "polygon", polygon)
        object.__setattr__(self, "min_width_m", geometry.polyline_distance(left, right))
        legs, bends = geometry.legs_and_bends(center, stations)
        object.__setattr__(self, "legs", legs)
        object.__setattr__(self, "bends", bends)
        object.__setattr__(self, "margin_index", self.build_margin_index())

        if self.tidal_current is not None:
            _check_tidal(self.tidal_current, length, fail)
            _check_grid_size("tidal_current", self.tidal_current.grid_resolution_m,
                             self.tidal_current.grid_margin_m, center, fail)
        if self.bathymetry is not None:
            _check_bathymetry(self.bathymetry, self.min_depth_m, fail)
            if self.bathymetry.grid is None:  # the parametric cross-section is sampled on this grid
                _check_grid_size("bathymetry", self.bathymetry.grid_resolution_m, self.bathymetry.grid_margin_m,
                                 np.vstack([left, right]), fail)
        if self.frame is not None:
            _check_frame(self.frame, label, fail)
        if self.current_grids is not None:
            _check_current_grids(self.current_grids, self.tidal_current, length, fail)

    # ------------------------------------------------------------------ derived views
    @property
    def depth_spec(self) -> Bathymetry:
        """The channel's bathymetry with every default filled in (a file without one gets the default trench)."""
        b = self.bathymetry or Bathymetry(notes="default cross-section (no [bathymetry] in the channel file)")
        dredged = self.min_depth_m if b.dredged_depth_m is None else b.dredged_depth_m
        outside = max(dredged - DEFAULT_TRENCH_HEIGHT_M, 0.0) if b.outside_depth_m is None else b.outside_depth_m
        return Bathymetry(dredged, outside, b.bank_slope, b.grid_resolution_m, b.grid_margin_m, b.grid, b.variable,
                          b.coords, b.notes)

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
        return geometry.max_margin_offset(self.centerline, self.left_margin, self.right_margin)

    def build_margin_index(self, reach_m: float | None = None) -> MarginIndex:
        """Margin segments within ``reach_m`` (m) of each path segment chord.

        Default reach: 4 x :attr:`max_margin_offset_m` (about two channel widths), which covers a vessel
        anywhere within one channel width of its path segment, overshoot of the way-point included.
        """
        reach = 4.0 * self.max_margin_offset_m if reach_m is None else float(reach_m)
        if not (math.isfinite(reach) and reach > 0):
            raise ValueError(f"reach_m must be a finite number > 0, got {reach_m!r}")
        return geometry.margin_index(self.waypoints, self.left_margin, self.right_margin, reach)

    def centerline_tangent_at(self, station_m: float) -> np.ndarray:
        """Unit tangent (east, north) of the centerline at ``station_m`` (m); at a vertex, the mean direction."""
        return geometry.centerline_tangent(self.centerline, self.stations_m, station_m)

    def partition_polygons(self) -> list[Polygon]:
        """The channel split at every way-point, across the centerline: one polygon per path segment (Fig. 5)."""
        normals = []
        for station in self.waypoint_stations_m:
            tx, ty = self.centerline_tangent_at(float(station))
            normals.append((-ty, tx))
        return geometry.partition_polygons(self.polygon, self.waypoints, np.asarray(normals),
                                           3.0 * self.max_margin_offset_m)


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
    if len(array) > MAX_LINE_POINTS:
        raise fail(field_name, f"{len(array):,} points exceed MAX_LINE_POINTS = {MAX_LINE_POINTS:,}")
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


def _check_orientation(center: np.ndarray, left: np.ndarray, right: np.ndarray, fail: FailFn) -> None:
    """The centerline runs from the entrance (the margins' first points) to the end (their last points).

    The margins' order is fixed by the polygon checks (left = port looking towards the end); a centerline that
    starts nearer the margins' end line than their entrance line, and ends nearer the entrance line, runs
    end -> entrance (its stations, way-points and the tidal reference would be measured from the wrong end)."""
    entrance, end = LineString([left[0], right[0]]), LineString([left[-1], right[-1]])
    first, last = Point(center[0]), Point(center[-1])
    if first.distance(end) < first.distance(entrance) and last.distance(entrance) < last.distance(end):
        raise fail("geometry.centerline", f"runs end -> entrance: its first point ({center[0][0]:.1f}, "
                   f"{center[0][1]:.1f}) is at the margins' end and its last at their entrance; order it from the "
                   "entrance to the end, as the margins are")


def _check_range(value: float, low: float, high: float, field_name: str, unit: str, fail: FailFn) -> None:
    if not (math.isfinite(value) and low <= value <= high):
        raise fail(field_name, f"must be a finite number {'> 0' if low > 0 else '>= 0'}, in [{low:g}, {high:g}] "
                               f"{unit}, got {value!r}")


def _check_grid_size(table: str, resolution_m: float, margin_m: float, points: np.ndarray, fail: FailFn) -> None:
    """The grid spacing (m) and margin (m) of a field grid in range, and its nodes over the channel's bounding box
    plus the margin at most ``MAX_GRID_CELLS`` (counted in floats, before any integer conversion)."""
    _check_range(resolution_m, *GRID_RESOLUTION_RANGE_M, f"{table}.grid_resolution_m", "m", fail)
    _check_range(margin_m, 0.0, MAX_GRID_MARGIN_M, f"{table}.grid_margin_m", "m", fail)
    span = points.max(axis=0) - points.min(axis=0) + 2.0 * margin_m
    nx, ny = (math.floor(float(v) / resolution_m) + 2 for v in span)
    if nx * ny > MAX_GRID_CELLS:
        raise fail(f"{table}.grid_resolution_m", f"{resolution_m:g} m with grid_margin_m {margin_m:g} m gives a "
                   f"{nx:,} x {ny:,} grid, more than MAX_GRID_CELLS = {MAX_GRID_CELLS:,} cells; use a coarser "
                   "resolution or a smaller margin")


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
    if not (math.isfinite(params.decay_length_m) and params.decay_length_m > 0):
        raise fail("tidal_current.decay_length_m", f"must be a finite number > 0, got {params.decay_length_m!r}")
    if not (math.isfinite(params.min_speed_ratio) and 0.0 <= params.min_speed_ratio <= 1.0):
        raise fail("tidal_current.min_speed_ratio", f"must be in [0, 1], got {params.min_speed_ratio!r}")


def _check_bathymetry(b: Bathymetry, min_depth_m: float, fail: FailFn) -> None:
    if b.dredged_depth_m is not None and not (math.isfinite(b.dredged_depth_m) and b.dredged_depth_m > 0):
        raise fail("bathymetry.dredged_depth_m", f"must be a finite number > 0, got {b.dredged_depth_m!r}")
    _check_range(b.grid_resolution_m, *GRID_RESOLUTION_RANGE_M, "bathymetry.grid_resolution_m", "m", fail)
    _check_range(b.grid_margin_m, 0.0, MAX_GRID_MARGIN_M, "bathymetry.grid_margin_m", "m", fail)
    for key in ("outside_depth_m", "bank_slope"):
        value = getattr(b, key)
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise fail(f"bathymetry.{key}", f"must be a finite number >= 0, got {value!r}")
    dredged = min_depth_m if b.dredged_depth_m is None else b.dredged_depth_m
    if b.outside_depth_m is not None and b.outside_depth_m > dredged:
        raise fail("bathymetry.outside_depth_m", f"{b.outside_depth_m:g} m is deeper than the dredged depth "
                   f"{dredged:g} m (a channel is dredged below its surroundings)")
    if b.grid is not None and (not isinstance(b.grid, str) or not b.grid.strip()):
        raise fail("bathymetry.grid", "must be a file name")
    if len(b.coords) != 2:
        raise fail("bathymetry.coords", f"must name two axes (east, north), got {list(b.coords)}")


def _check_current_grids(g: CurrentGrids, tidal: TidalCurrentParams | None, length: float, fail: FailFn) -> None:
    if g.ebb is None and g.flood is None:
        raise fail("current_grids", "name a grid file for ebb, flood or both")
    for key in ("ebb", "flood"):
        value = getattr(g, key)
        if value is not None and (not isinstance(value, str) or not value.strip()):
            raise fail(f"current_grids.{key}", "must be a file name")
    station = g.reference_station_m if g.reference_station_m is not None else (
        tidal.reference_station_m if tidal is not None else None)
    if station is None:
        raise fail("current_grids.reference_station_m", "required without a [tidal_current] table: the station "
                   "(m along the centerline) where a scenario's current speed applies")
    if not (math.isfinite(station) and 0.0 <= station <= length):
        raise fail("current_grids.reference_station_m", f"must be in [0, {length:.1f}] m (the centerline), "
                   f"got {station!r}")
    for key in ("variables", "coords"):
        value = getattr(g, key)
        if value is not None and len(value) != 2:
            raise fail(f"current_grids.{key}", f"must name two (east, north), got {list(value)}")


def _check_frame(frame: Frame, label: str, fail: FailFn) -> None:
    """The frame's fields, and its CRS one PROJ can project with (as ``channels show --geojson`` needs it)."""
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
    projected_crs(frame.crs, label, "frame.crs")
