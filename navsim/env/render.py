"""``render_mode="rgb_array"`` for the Gymnasium faces: the channel and the vessel hull outline.

:class:`ChannelRenderer` draws, with matplotlib's Agg canvas (no screen, no pyplot state), the channel's
water polygon, its two margins (buoy lines), the centerline, the way-points with the path segments between
them, and each vessel as its Loa x Beam rectangle at its heading (the same outline the collision check
uses) with a short bow mark. The focus vessel is drawn in red, the others in grey.

Two views: ``view_m=None`` shows the whole channel (fixed limits: the static background is rendered once
and reused, each frame only redraws the hulls); ``view_m=L`` follows the focus vessel with an L-metre-wide
window (the figure is reused; each frame redraws it at the new limits).
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as PolygonPatch

from channels.model import Channel
from navsim.errors import SimulationInputError

_WATER = "#dcecf7"
_MARGIN = "#1f3b57"
_CENTER = "#8a8a8a"
_PATH = "#2f7d32"
_FOCUS = "#d62728"
_OTHER = "#7f7f7f"


def hull_outlines(poses: np.ndarray, loa_m: float, beam_m: float) -> np.ndarray:
    """(M, 4, 2) corners (east, north) of the Loa x Beam rectangles centred at poses (M, 3) = x, y, psi.

    Heading psi is nautical (clockwise from north), so the bow points along (sin psi, cos psi).
    """
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    sn, cs = np.sin(p[:, 2])[:, None], np.cos(p[:, 2])[:, None]
    bx = 0.5 * loa_m * np.array([1.0, 1.0, -1.0, -1.0])[None, :]
    by = 0.5 * beam_m * np.array([1.0, -1.0, -1.0, 1.0])[None, :]
    east = p[:, 0:1] + bx * sn + by * cs
    north = p[:, 1:2] + bx * cs - by * sn
    return np.stack([east, north], axis=-1)


class ChannelRenderer:
    """Draws a channel and vessel hulls into (height, width, 3) uint8 frames; reuse one per environment.

    Args:
        channel: the channel to draw.
        loa_m, beam_m: hull length overall and beam (m) of the rectangle drawn for each vessel.
        width, height: frame size in pixels.
        view_m: width (m) of a window that follows the focus vessel, or None for the whole channel.
    """

    def __init__(self, channel: Channel, loa_m: float, beam_m: float, *, width: int = 480, height: int = 480,
                 view_m: float | None = 3000.0):
        if not (isinstance(width, int) and isinstance(height, int) and width >= 16 and height >= 16):
            raise SimulationInputError(f"render size must be two integers >= 16, got {(width, height)!r}")
        if view_m is not None and not (math.isfinite(view_m) and view_m > 0):
            raise SimulationInputError(f"render view_m must be a positive width in metres or None, got {view_m!r}")
        self.channel = channel
        self.loa_m = float(loa_m)
        self.beam_m = float(beam_m)
        self.width = width
        self.height = height
        self.view_m = None if view_m is None else float(view_m)
        dpi = 100.0
        self._fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor="white")
        self._canvas = FigureCanvasAgg(self._fig)
        ax = self._fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.set_axis_off()
        ax.set_aspect("equal", adjustable="datalim")
        self._ax = ax
        left = np.asarray(channel.left_margin, dtype=np.float64)
        right = np.asarray(channel.right_margin, dtype=np.float64)
        ax.add_patch(PolygonPatch(np.vstack([left, right[::-1]]), closed=True, facecolor=_WATER, edgecolor="none",
                                  zorder=0))
        ax.plot(left[:, 0], left[:, 1], color=_MARGIN, lw=1.5, zorder=2)
        ax.plot(right[:, 0], right[:, 1], color=_MARGIN, lw=1.5, zorder=2)
        center = np.asarray(channel.centerline, dtype=np.float64)
        ax.plot(center[:, 0], center[:, 1], color=_CENTER, lw=0.8, ls="--", zorder=1)
        wp = np.asarray(channel.waypoints, dtype=np.float64)
        ax.plot(wp[:, 0], wp[:, 1], color=_PATH, lw=0.8, marker="o", ms=2.5, zorder=1)
        self._hulls = PolyCollection([], closed=True, zorder=4, linewidths=1.0, animated=True)
        self._bows = LineCollection([], zorder=5, linewidths=1.0, animated=True)
        ax.add_collection(self._hulls)
        ax.add_collection(self._bows)
        pts = np.vstack([left, right])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.03 * float(max(hi - lo))
        self._full_limits = self._fit_limits(0.5 * (lo + hi), float(max(hi[0] - lo[0], (hi[1] - lo[1]) *
                                                                       width / height)) + 2 * pad)
        self._background = None
        self.closed = False

    def _fit_limits(self, center: np.ndarray, span_x: float) -> tuple[float, float, float, float]:
        """x/y limits of a window span_x metres wide with the frame's aspect ratio (1 m = 1 m)."""
        span_y = span_x * self.height / self.width
        cx, cy = float(center[0]), float(center[1])
        return cx - 0.5 * span_x, cx + 0.5 * span_x, cy - 0.5 * span_y, cy + 0.5 * span_y

    def _set_limits(self, lim: tuple[float, float, float, float]) -> None:
        self._ax.set_xlim(lim[0], lim[1])
        self._ax.set_ylim(lim[2], lim[3])

    def render(self, poses: np.ndarray, focus: int | None = 0) -> np.ndarray:
        """A frame with the hulls of poses (M, 3) = x (m east), y (m north), psi (rad, nautical).

        ``focus`` is the index of the highlighted vessel (the one a following view centres on), or None.
        Returns a new (height, width, 3) uint8 array.
        """
        if self.closed:
            raise SimulationInputError("this renderer was closed")
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        finite = np.all(np.isfinite(p), axis=1)
        corners = hull_outlines(np.where(finite[:, None], p, 0.0), self.loa_m, self.beam_m)
        sn, cs = np.sin(p[:, 2]), np.cos(p[:, 2])
        bow = np.stack([0.5 * self.loa_m, 0.9 * self.loa_m])
        bows = np.stack([p[:, 0:1] + bow[None, :] * sn[:, None], p[:, 1:2] + bow[None, :] * cs[:, None]], axis=-1)
        colors = [_OTHER] * len(p)
        order = list(range(len(p)))
        if focus is not None and 0 <= focus < len(p):
            colors[focus] = _FOCUS
            order.remove(focus)
            order.append(focus)  # the focus vessel on top
        keep = [i for i in order if finite[i]]
        self._hulls.set_verts([corners[i] for i in keep])
        self._hulls.set_facecolors([colors[i] for i in keep])
        self._hulls.set_edgecolors(["black"] * len(keep))
        self._bows.set_segments([bows[i] for i in keep])
        self._bows.set_colors([colors[i] for i in keep])
        canvas = self._canvas
        if self.view_m is None:
            if self._background is None:
                self._set_limits(self._full_limits)
                canvas.draw()
                self._background = canvas.copy_from_bbox(self._fig.bbox)
            canvas.restore_region(self._background)
        else:
            center = p[focus, :2] if focus is not None and 0 <= focus < len(p) and finite[focus] else \
                np.array([0.5 * (self._full_limits[0] + self._full_limits[1]),
                          0.5 * (self._full_limits[2] + self._full_limits[3])])
            self._set_limits(self._fit_limits(center, self.view_m))
            canvas.draw()
        self._ax.draw_artist(self._hulls)
        self._ax.draw_artist(self._bows)
        frame = np.asarray(canvas.buffer_rgba())[:, :, :3]
        if frame.shape[:2] != (self.height, self.width):  # figure sizes round to whole pixels
            out = np.full((self.height, self.width, 3), 255, dtype=np.uint8)
            h, w = min(self.height, frame.shape[0]), min(self.width, frame.shape[1])
            out[:h, :w] = frame[:h, :w]
            return out
        return np.array(frame, dtype=np.uint8)

    def close(self) -> None:
        """Release the figure (idempotent)."""
        if not self.closed:
            self._fig.clear()
            self._background = None
            self.closed = True
