"""The station frame of a channel: points projected to (station m along the centreline, offset m).

Stations (m) run along the channel centreline from the entrance; lateral offsets (m) from the centreline,
+ to starboard (right, looking towards the channel end), as the cross-track error. The hull's swept path is
taken from the four corners of its Loa x Beam rectangle.
"""

from __future__ import annotations

import math

import numpy as np

from channels.model import Channel

#: Spacing of the densified centreline used to project points to (station, offset), m.
PROJECTION_SPACING_M = 2.0


class StationFrame:
    """Projection of points onto the channel centreline: (station m, offset m, + to starboard).

    The centreline is densified every :data:`PROJECTION_SPACING_M` and searched with a k-d tree; the offset
    is measured along the normal at the nearest sample (exact on straights; in a bend of radius R the
    error is below spacing^2 / (8 R)).
    """

    def __init__(self, channel: Channel, spacing_m: float = PROJECTION_SPACING_M):
        from scipy.spatial import cKDTree

        self.channel = channel
        self.length_m = float(channel.length_m)
        self.points, self.stations, self.tangents = _densify(np.asarray(channel.centerline, dtype=np.float64),
                                                             spacing_m)
        self._tree = cKDTree(self.points)
        self.bends = [(b.start_station_m, b.end_station_m) for b in channel.bends]

    def project(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(station_m, offset_m) of points (any shape); offset + to starboard of the centreline."""
        station, offset, _ = self.project_with_heading(x, y)
        return station, offset

    def project_with_heading(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(station_m, offset_m, centreline heading in rad) at the nearest centreline point; NaN for NaN input."""
        xs = np.asarray(x, dtype=np.float64)
        ys = np.asarray(y, dtype=np.float64)
        flat = np.column_stack([xs.ravel(), ys.ravel()])
        out = np.full((3, len(flat)), np.nan)
        ok = np.isfinite(flat).all(axis=1)
        if ok.any():
            q = flat[ok]
            _, j = self._tree.query(q, workers=-1)
            tx, ty = self.tangents[j, 0], self.tangents[j, 1]
            rx, ry = q[:, 0] - self.points[j, 0], q[:, 1] - self.points[j, 1]
            out[0, ok] = self.stations[j] + rx * tx + ry * ty
            out[1, ok] = rx * ty - ry * tx
            out[2, ok] = np.arctan2(tx, ty)
        return out[0].reshape(xs.shape), out[1].reshape(xs.shape), out[2].reshape(xs.shape)

    def in_bend(self, station_m: np.ndarray) -> np.ndarray:
        """True where a station lies in one of the channel's bends."""
        s = np.asarray(station_m)
        mask = np.zeros(s.shape, dtype=bool)
        for lo, hi in self.bends:
            mask |= (s >= lo) & (s <= hi)
        return mask

    def margin_offsets(self, stations_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Offsets (m, + starboard) of the left and right margins at the given centreline stations."""
        out = []
        for margin in (self.channel.left_margin, self.channel.right_margin):
            pts, _, _ = _densify(np.asarray(margin, dtype=np.float64), PROJECTION_SPACING_M)
            s, o = self.project(pts[:, 0], pts[:, 1])
            order = np.argsort(s, kind="stable")
            out.append(np.interp(stations_m, s[order], o[order]))
        return out[0], out[1]


def _densify(line: np.ndarray, spacing_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points every ``spacing_m`` along a polyline (vertices kept), their stations and unit tangents."""
    seg = np.diff(line, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    keep = length > 0
    seg, length, starts = seg[keep], length[keep], line[:-1][keep]
    s0 = np.concatenate([[0.0], np.cumsum(length)])
    pts, stations, tangents = [], [], []
    for k in range(len(seg)):
        m = max(1, int(math.ceil(length[k] / spacing_m)))
        f = np.arange(m) / m
        pts.append(starts[k] + f[:, None] * seg[k])
        stations.append(s0[k] + f * length[k])
        tangents.append(np.repeat((seg[k] / length[k])[None], m, axis=0))
    pts.append(line[-1:])
    stations.append(s0[-1:])
    tangents.append((seg[-1] / length[-1])[None])
    return np.concatenate(pts), np.concatenate(stations), np.concatenate(tangents)


def hull_corner_offsets(frame: StationFrame, x: np.ndarray, y: np.ndarray, heading_deg: np.ndarray,
                        loa_m: float, beam_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(station_m, offset_m) of the four corners of the Loa x Beam hull rectangle, shape (..., 4).

    The bow and stern midpoints are projected onto the centreline; each corner is half a beam to port or
    starboard of them, measured in the centreline frame at that projection (order: bow starboard, bow port,
    stern port, stern starboard). In a bend of radius R this differs from projecting the corner itself by
    about beam^2 / (8 R) (0.2 m for a 48 m beam at R = 1600 m).
    """
    psi = np.radians(np.asarray(heading_deg, dtype=np.float64))
    sn, cs = np.sin(psi), np.cos(psi)
    half_l = 0.5 * loa_m
    ends_x = np.stack([x + half_l * sn, x - half_l * sn], axis=-1)
    ends_y = np.stack([y + half_l * cs, y - half_l * cs], axis=-1)
    station, offset, heading = frame.project_with_heading(ends_x, ends_y)
    rel = psi[..., None] - heading
    lateral = 0.5 * beam_m * np.cos(rel)
    along = 0.5 * beam_m * np.sin(rel)
    side = np.array([1.0, -1.0])
    c_station = np.concatenate([station[..., :1] - side * along[..., :1],
                                station[..., 1:] - side[::-1] * along[..., 1:]], axis=-1)
    c_offset = np.concatenate([offset[..., :1] + side * lateral[..., :1],
                               offset[..., 1:] + side[::-1] * lateral[..., 1:]], axis=-1)
    return c_station, c_offset
