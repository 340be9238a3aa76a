"""The :class:`Channel` dataclass: its inputs, and the derived geometry it holds; the inputs are checked by
:mod:`channels.validation`, the optional tables are :mod:`channels.tables`.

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
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from channels import geometry
from channels.distances import polyline_distance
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
    wrap_angle,
)
from channels.tables import DEFAULT_TRENCH_HEIGHT_M, Bathymetry, CurrentGrids, Frame, TidalCurrentParams
from channels.validation import (
    check_bathymetry,
    check_current_grids,
    check_frame,
    check_grid_size,
    check_orientation,
    check_tidal,
    checked_polyline,
)

__all__ = ["GEOMETRY_TOLERANCE_M", "LEG_HEADING_TOLERANCE_DEG", "LEG_MIN_LENGTH_M", "LEG_TRIM_TOLERANCE_DEG",
           "MAX_WAYPOINTS", "PROVENANCES", "Bend", "Channel", "Leg", "MarginIndex", "fit_circle", "nautical_heading",
           "wrap_angle"]

#: Accepted values of :attr:`Channel.provenance`.
PROVENANCES = ("approximate", "chart", "synthetic")

#: Slack allowed by the "inside the channel polygon" checks, m (absorbs rounding of file coordinates).
GEOMETRY_TOLERANCE_M = 0.01

#: Way-point spacing along the path, m (paper III-B: way-points every 650 m)
WAYPOINT_SPACING_M = 650.0
#: Most way-points a channel may have (``waypoint_spacing_m`` too small for the channel length otherwise).
MAX_WAYPOINTS = 10_000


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
            polylines[key] = checked_polyline(getattr(self, key), f"geometry.{key}", fail)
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
        check_orientation(center, left, right, fail)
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
        object.__setattr__(self, "min_width_m", polyline_distance(left, right))
        legs, bends = geometry.legs_and_bends(center, stations)
        object.__setattr__(self, "legs", legs)
        object.__setattr__(self, "bends", bends)
        object.__setattr__(self, "margin_index", self.build_margin_index())

        if self.tidal_current is not None:
            check_tidal(self.tidal_current, length, fail)
            check_grid_size("tidal_current", self.tidal_current.grid_resolution_m,
                             self.tidal_current.grid_margin_m, center, fail)
        if self.bathymetry is not None:
            check_bathymetry(self.bathymetry, self.min_depth_m, fail)
            if self.bathymetry.grid is None:  # the parametric cross-section is sampled on this grid
                check_grid_size("bathymetry", self.bathymetry.grid_resolution_m, self.bathymetry.grid_margin_m,
                                 np.vstack([left, right]), fail)
        if self.frame is not None:
            check_frame(self.frame, label, fail)
        if self.current_grids is not None:
            check_current_grids(self.current_grids, self.tidal_current, length, fail)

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
