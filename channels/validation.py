"""The checks a :class:`~channels.model.Channel` runs on its inputs: polylines, their orientation, and the
optional tables (:mod:`channels.tables`). Each raises the error ``fail(field, problem)`` builds
(:class:`~channels.errors.ChannelFileError` naming the file); nothing is repaired.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from shapely.geometry import LineString, Point

from channels.crs import projected_crs
from channels.errors import ChannelFileError
from channels.limits import GRID_RESOLUTION_RANGE_M, MAX_GRID_CELLS, MAX_GRID_MARGIN_M, MAX_LINE_POINTS
from channels.tables import Bathymetry, CurrentGrids, DirectionSpec, Frame, TidalCurrentParams

__all__ = ["MAX_COORDINATE_M", "FailFn", "check_bathymetry", "check_current_grids", "check_direction", "check_frame",
           "check_grid_size", "check_orientation", "check_range", "check_tidal", "checked_polyline"]

#: Largest coordinate magnitude accepted, m (local frame; far beyond any channel, small enough that squared
#: distances cannot overflow).
MAX_COORDINATE_M = 1e9

#: Builds the error for (field name, problem); the channel's label is bound in.
FailFn = Callable[[str, str], ChannelFileError]


def checked_polyline(value: object, field_name: str, fail: FailFn) -> np.ndarray:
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


def check_orientation(center: np.ndarray, left: np.ndarray, right: np.ndarray, fail: FailFn) -> None:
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


def check_range(value: float, low: float, high: float, field_name: str, unit: str, fail: FailFn) -> None:
    if not (math.isfinite(value) and low <= value <= high):
        raise fail(field_name, f"must be a finite number {'> 0' if low > 0 else '>= 0'}, in [{low:g}, {high:g}] "
                               f"{unit}, got {value!r}")


def check_grid_size(table: str, resolution_m: float, margin_m: float, points: np.ndarray, fail: FailFn) -> None:
    """The grid spacing (m) and margin (m) of a field grid in range, and its nodes over the channel's bounding box
    plus the margin at most ``MAX_GRID_CELLS`` (counted in floats, before any integer conversion)."""
    check_range(resolution_m, *GRID_RESOLUTION_RANGE_M, f"{table}.grid_resolution_m", "m", fail)
    check_range(margin_m, 0.0, MAX_GRID_MARGIN_M, f"{table}.grid_margin_m", "m", fail)
    span = points.max(axis=0) - points.min(axis=0) + 2.0 * margin_m
    nx, ny = (math.floor(float(v) / resolution_m) + 2 for v in span)
    if nx * ny > MAX_GRID_CELLS:
        raise fail(f"{table}.grid_resolution_m", f"{resolution_m:g} m with grid_margin_m {margin_m:g} m gives a "
                   f"{nx:,} x {ny:,} grid, more than MAX_GRID_CELLS = {MAX_GRID_CELLS:,} cells; use a coarser "
                   "resolution or a smaller margin")


def check_direction(spec: DirectionSpec, field_name: str, fail: FailFn) -> None:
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


def check_tidal(params: TidalCurrentParams, length_m: float, fail: FailFn) -> None:
    check_direction(params.flood_towards_deg, "tidal_current.flood_towards_deg", fail)
    check_direction(params.ebb_towards_deg, "tidal_current.ebb_towards_deg", fail)
    s_ref = params.reference_station_m
    if not (math.isfinite(s_ref) and 0.0 <= s_ref <= length_m):
        raise fail("tidal_current.reference_station_m", f"must lie on the channel, 0-{length_m:.1f} m, got {s_ref!r}")
    if not (math.isfinite(params.decay_length_m) and params.decay_length_m > 0):
        raise fail("tidal_current.decay_length_m", f"must be a finite number > 0, got {params.decay_length_m!r}")
    if not (math.isfinite(params.min_speed_ratio) and 0.0 <= params.min_speed_ratio <= 1.0):
        raise fail("tidal_current.min_speed_ratio", f"must be in [0, 1], got {params.min_speed_ratio!r}")


def check_bathymetry(b: Bathymetry, min_depth_m: float, fail: FailFn) -> None:
    if b.dredged_depth_m is not None and not (math.isfinite(b.dredged_depth_m) and b.dredged_depth_m > 0):
        raise fail("bathymetry.dredged_depth_m", f"must be a finite number > 0, got {b.dredged_depth_m!r}")
    check_range(b.grid_resolution_m, *GRID_RESOLUTION_RANGE_M, "bathymetry.grid_resolution_m", "m", fail)
    check_range(b.grid_margin_m, 0.0, MAX_GRID_MARGIN_M, "bathymetry.grid_margin_m", "m", fail)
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


def check_current_grids(g: CurrentGrids, tidal: TidalCurrentParams | None, length: float, fail: FailFn) -> None:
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


def check_frame(frame: Frame, label: str, fail: FailFn) -> None:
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
