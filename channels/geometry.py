"""Geometry derived from a channel's polylines (numpy + shapely): way-points, path segments, headings, legs and
bends, the margin index and the partitions of Fig. 5.

Frame: local metric, x east, y north, metres. Headings are nautical: radians clockwise from north,
in [0, 2 pi), so a heading ``h`` points along ``(sin h, cos h)``. Turn angles are signed with
**positive = turn to starboard** (clockwise seen from above), wrapped to [-pi, pi).

Way-points are laid along the centerline every ``waypoint_spacing_m`` from the entrance, the channel end
being the last one; the chords between consecutive way-points are the *path segments* the vessel tracks
(paper sec. III-B). Distances are :mod:`channels.distances`. Nothing here validates: :class:`channels.model.Channel`
checks its inputs first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from channels.distances import near_segment_pairs, nearest_distances

#: Leg detection: a run of centerline segments whose headings stay within this of the run's first heading.
LEG_HEADING_TOLERANCE_DEG = 0.5
#: Leg detection: shortest run reported as a straight leg, m; shorter runs belong to bends.
LEG_MIN_LENGTH_M = 100.0
#: Leg detection: end segments of a run deviating more than this from its longest segment go to the bends.
LEG_TRIM_TOLERANCE_DEG = 0.02

#: A way-point remainder shorter than this is not a separate last segment (the end replaces it), m.
_WAYPOINT_REMAINDER_M = 1e-6


def wrap_angle(angle_rad: np.ndarray | float) -> np.ndarray:
    """Angle(s) wrapped to [-pi, pi), rad: the one wrap convention of navsim (the environment kernel's
    ``wrap`` is the same convention in Taichi)."""
    return (np.asarray(angle_rad, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def nautical_heading(dx: np.ndarray | float, dy: np.ndarray | float) -> np.ndarray:
    """Nautical heading of the vector (dx east, dy north), rad clockwise from north in [0, 2 pi)."""
    heading = np.mod(np.arctan2(dx, dy), 2.0 * np.pi)
    return np.where(heading >= 2.0 * np.pi, 0.0, heading)  # mod of a tiny negative angle rounds to 2 pi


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


def readonly(array: np.ndarray) -> np.ndarray:
    """``array``, made read-only in place."""
    array.setflags(write=False)
    return array


def fit_circle(points: np.ndarray) -> tuple[float, float, float]:
    """Least-squares (Kasa) circle through ``points`` (N >= 3, 2): ``(centre_x, centre_y, radius)`` in m."""
    mean = points.mean(axis=0)
    local = points - mean
    a = np.column_stack([2.0 * local, np.ones(len(local))])
    b = np.sum(local * local, axis=1)
    (cx, cy, c), *_ = np.linalg.lstsq(a, b, rcond=None)
    return float(cx + mean[0]), float(cy + mean[1]), float(math.sqrt(max(c + cx * cx + cy * cy, 0.0)))


def vertex_stations(polyline: np.ndarray) -> np.ndarray:
    """Cumulative length along ``polyline`` (K, 2) at each vertex (K,), m; 0 at the first."""
    steps = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def waypoint_stations(length_m: float, spacing_m: float) -> np.ndarray:
    """Stations 0, s, 2s, ... below the end, then the end itself (m)."""
    count = int(math.floor(length_m / spacing_m + 1e-12))
    stations = np.arange(count + 1, dtype=np.float64) * spacing_m
    if length_m - stations[-1] > _WAYPOINT_REMAINDER_M:
        stations = np.append(stations, length_m)
    else:
        stations[-1] = length_m
    return stations


def points_at(polyline: np.ndarray, polyline_stations_m: np.ndarray, stations_m: np.ndarray) -> np.ndarray:
    """Points (M, 2) of ``polyline`` at ``stations_m`` (M,), m, interpolated linearly between vertices."""
    return np.column_stack([np.interp(stations_m, polyline_stations_m, polyline[:, 0]),
                            np.interp(stations_m, polyline_stations_m, polyline[:, 1])])


def path_segments(waypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Chord lengths (M - 1,) in m, nautical headings (M - 1,) in rad, and heading of the next segment minus
    this one's (M - 1,) in rad, + = starboard, 0 for the last, of the path segments between ``waypoints``."""
    deltas = np.diff(waypoints, axis=0)
    headings = nautical_heading(deltas[:, 0], deltas[:, 1])
    next_diff = np.zeros_like(headings)
    next_diff[:-1] = wrap_angle(headings[1:] - headings[:-1])
    return np.linalg.norm(deltas, axis=1), headings, next_diff


def legs_and_bends(center: np.ndarray, stations: np.ndarray) -> tuple[tuple[Leg, ...], tuple[Bend, ...]]:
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
        # the length-weighted median heading of the run: the long straight segment of a file with arcs
        # sampled finely, or the many equal short ones of a densely sampled (e.g. imported) centerline
        offsets = wrap_angle(headings[a : b + 1] - headings[a])
        order = np.argsort(offsets)
        half = np.searchsorted(np.cumsum(lengths[a : b + 1][order]), 0.5 * lengths[a : b + 1].sum())
        reference = headings[a] + offsets[order[min(int(half), b - a)]]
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


def max_margin_offset(centerline: np.ndarray, left_margin: np.ndarray, right_margin: np.ndarray) -> float:
    """Largest distance from a margin vertex to the centerline, m (about half the widest width)."""
    return float(np.max(nearest_distances(np.vstack([left_margin, right_margin]), centerline)))


def margin_index(waypoints: np.ndarray, left_margin: np.ndarray, right_margin: np.ndarray,
                 reach_m: float) -> MarginIndex:
    """Margin segments within ``reach_m`` (m, finite and > 0) of each path segment chord between ``waypoints``."""
    wp = waypoints

    def csr(margin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows, cols = near_segment_pairs(wp[:-1], wp[1:], margin, reach_m)
        counts = np.bincount(rows, minlength=len(wp) - 1)
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        return readonly(offsets), readonly(cols.astype(np.int32))

    left_offsets, left_indices = csr(left_margin)
    right_offsets, right_indices = csr(right_margin)
    return MarginIndex(reach_m, left_offsets, left_indices, right_offsets, right_indices)


def centerline_tangent(centerline: np.ndarray, stations_m: np.ndarray, station_m: float) -> np.ndarray:
    """Unit tangent (east, north) of ``centerline`` (vertex stations ``stations_m``, m) at ``station_m`` (m);
    at a vertex, the mean direction of the two segments."""
    directions = np.diff(centerline, axis=0)
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    k = int(np.clip(np.searchsorted(stations_m, station_m, side="right") - 1, 0, len(directions) - 1))
    tangent = directions[k]
    if k > 0 and abs(station_m - stations_m[k]) < 1e-9:
        tangent = directions[k - 1] + directions[k]
    return tangent / np.linalg.norm(tangent)


def partition_polygons(polygon: Polygon, waypoints: np.ndarray, normals: np.ndarray, half_width_m: float) -> list:
    """``polygon`` split at every way-point along ``normals`` (M, 2; unit, across the centerline): one polygon per
    path segment (Fig. 5). ``half_width_m``: how far each cut reaches from the way-point, m."""
    parts = []
    for i in range(len(waypoints) - 1):
        a, b = waypoints[i], waypoints[i + 1]
        na, nb = normals[i], normals[i + 1]
        quad = shapely.make_valid(Polygon([a + half_width_m * na, b + half_width_m * nb, b - half_width_m * nb,
                                           a - half_width_m * na]))
        parts.append(polygon.intersection(quad))
    return parts
