"""Distances between points, segments and polylines (numpy + shapely), m, in the local frame (x east, y north):
segment pairs, the margin segments near a path segment, and the nearest distance from points to a polyline
(equal to shapely's values, without its all-pairs cost).
"""

from __future__ import annotations

import math

import numpy as np
import shapely

__all__ = ["near_segment_pairs", "nearest_distances", "pair_distances", "polyline_distance", "segment_distances",
           "segment_lines"]


def pair_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distances between segments p0-p1 and q0-q1, m, element by element (the arrays broadcast; last axis 2)."""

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


def segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distances (A, B) between segments p0[a]-p1[a] (A, 2) and q0[b]-q1[b] (B, 2), m (all pairs: small inputs)."""
    return pair_distances(p0[:, None, :], p1[:, None, :], q0[None, :, :], q1[None, :, :])


def segment_lines(polyline: np.ndarray) -> np.ndarray:
    """The segments of ``polyline`` (K, 2) as K - 1 two-point shapely LineStrings."""
    return shapely.linestrings(np.stack([polyline[:-1], polyline[1:]], axis=1))


def near_segment_pairs(p0: np.ndarray, p1: np.ndarray, polyline: np.ndarray, reach_m: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (a, b), sorted by a then b, of segment p0[a]-p1[a] and segment b of ``polyline`` whose
    :func:`pair_distances` is at most ``reach_m`` (m): an STRtree proposes the candidates (a little beyond the
    reach), the exact distance decides, so the result equals the all-pairs one in O((A + B) log B) time."""
    if len(p0) == 0 or len(polyline) < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    tree = shapely.STRtree(segment_lines(polyline))
    slack = 1e-6 * reach_m + 1e-6
    a, b = tree.query(shapely.linestrings(np.stack([p0, p1], axis=1)), predicate="dwithin", distance=reach_m + slack)
    keep = pair_distances(p0[a], p1[a], polyline[b], polyline[b + 1]) <= reach_m
    a, b = a[keep], b[keep]
    order = np.lexsort((b, a))
    return a[order].astype(np.int64), b[order].astype(np.int64)


def _point_chord_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from points ``p`` to segments a-b (all (N, 2)), m, row by row (numpy; a bound, not GEOS's)."""
    ab = b - a
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / denom, 0.0, 1.0)
    foot = a + t[:, None] * ab
    return np.hypot(p[:, 0] - foot[:, 0], p[:, 1] - foot[:, 1])


def nearest_distances(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance (P,) from each of ``points`` (P, 2) to ``polyline`` (K, 2), m: the values of
    ``shapely.distance(LineString(polyline), points)`` (the same GEOS point-to-segment distance, on the segments
    that can be nearest), in about O((P + K) log K).

    A branch and bound over runs of 2**L consecutive segments, level by level for all points at once: a run lies
    within ``r`` (its vertices' largest distance from its chord) of its chord, so its distance is at least the
    chord's minus ``r``, and at most a vertex's. (Axis-aligned boxes, as in an STRtree or a KD-tree, fit a dense
    oblique line badly: their searches visit every segment within about one distance of the point, quadratic in
    the density; a chord and its deviation fit it closely.)"""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    polyline = np.asarray(polyline, dtype=np.float64).reshape(-1, 2)
    n_seg = len(polyline) - 1
    if len(points) == 0:
        return np.zeros(0, dtype=np.float64)
    slack = 1e-9 * (float(np.max(np.abs(polyline))) + float(np.max(np.abs(points)))) + 1e-12
    levels = math.ceil(math.log2(n_seg)) if n_seg > 1 else 0
    # run k of level L: segments [k 2**L, min((k + 1) 2**L, n_seg)); its chord and deviation
    chords = []
    vertex = np.arange(len(polyline))
    for level in range(levels + 1):
        size = 1 << level
        first = np.arange(0, n_seg, size)
        a, b = polyline[first], polyline[np.minimum(first + size, n_seg)]
        run = np.minimum(vertex // size, len(first) - 1)  # a run's first vertex, or the last vertex: 0 off
        deviation = np.zeros(len(first))
        np.maximum.at(deviation, run, _point_chord_distances(polyline, a[run], b[run]))
        ab = b - a
        chords.append((a[:, 0], a[:, 1], ab[:, 0], ab[:, 1], np.maximum(ab[:, 0] ** 2 + ab[:, 1] ** 2, 1e-300),
                       deviation + slack))
    px, py = points[:, 0].copy(), points[:, 1].copy()
    end = polyline[-1]
    upper = np.hypot(px - end[0], py - end[1])  # the top run's end; each run's start is added below
    query, node = np.arange(len(points)), np.zeros(len(points), dtype=np.int64)
    for level in range(levels, 0, -1):
        ax, ay, abx, aby, len2, deviation = (c[node] for c in chords[level])
        dx, dy = px[query] - ax, py[query] - ay
        np.minimum.at(upper, query, np.hypot(dx, dy))  # a run's end is the next run's start, also here
        t = np.clip((dx * abx + dy * aby) / len2, 0.0, 1.0)
        keep = np.hypot(dx - t * abx, dy - t * aby) - deviation <= upper[query] * (1.0 + 1e-9) + slack
        query, node = query[keep], node[keep] * 2
        second = (node + 1) << (level - 1) < n_seg
        query, node = np.concatenate([query, query[second]]), np.concatenate([node, node[second] + 1])
    # the exact value: GEOS's point-to-segment distance to the segments within rounding of the nearest one
    ax, ay, abx, aby, len2, _ = (c[node] for c in chords[0])
    dx, dy = px[query] - ax, py[query] - ay
    t = np.clip((dx * abx + dy * aby) / len2, 0.0, 1.0)
    near = np.hypot(dx - t * abx, dy - t * aby)
    nearest = np.full(len(points), np.inf)
    np.minimum.at(nearest, query, near)
    keep = near <= nearest[query] * (1.0 + 1e-9) + slack
    query, node = query[keep], node[keep]
    distances = np.full(len(points), np.inf)
    np.minimum.at(distances, query, shapely.distance(shapely.points(points)[query], segment_lines(polyline)[node]))
    return distances


def polyline_distance(a: np.ndarray, b: np.ndarray) -> float:
    """The smallest distance between polylines ``a`` and ``b`` (K, 2 each), m: the value of
    ``LineString(a).distance(LineString(b))``. GEOS takes the least segment-to-segment distance, which for
    segments that do not cross is the least of the four end-point-to-segment distances; so it is 0 where the
    lines intersect, else the least of :func:`nearest_distances` from each line's vertices to the other line."""
    a, b = np.asarray(a, dtype=np.float64).reshape(-1, 2), np.asarray(b, dtype=np.float64).reshape(-1, 2)
    if shapely.intersects(shapely.linestrings(a), shapely.linestrings(b)):
        return 0.0
    return float(min(np.min(nearest_distances(a, b)), np.min(nearest_distances(b, a))))
