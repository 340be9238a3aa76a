"""Depth fields: a channel's bathymetry on a regular grid, sampled bilinearly by the physics once per RK4 step.

A depth field is a :class:`~navsim.fields.grid.FieldGrid` whose first component is the depth in m below the
chart datum (+ down; land <= 0; the second component is unused). It comes either from a grid file named in the
channel's ``[bathymetry]`` table (the readers of :mod:`navsim.fields.external`) or from the table's parametric
cross-section: the dredged depth between the margins, banks of slope 1:``bank_slope`` outside them up to the
surrounding ``outside_depth_m``. The channel's two ends are open: the margins are prolonged straight beyond
them, so a ship entering or leaving the channel is still in dredged water.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon

from channels.limits import GRID_RESOLUTION_RANGE_M, MAX_GRID_CELLS, MAX_GRID_MARGIN_M
from channels.model import Channel
from navsim.errors import SimulationInputError
from navsim.fields.external import check_extent
from navsim.fields.geographic import load_field_grid
from navsim.fields.grid import FieldGrid

__all__ = ["channel_depth_field", "cross_section_depth"]


def cross_section_depth(distance_outside_m: np.ndarray, dredged_m: float, outside_m: float,
                        bank_slope: float) -> np.ndarray:
    """Depth (m) at a horizontal distance outside the channel's margin (<= 0: inside the dredged channel)."""
    d = np.asarray(distance_outside_m, dtype=np.float64)
    bank = outside_m if bank_slope == 0 else np.maximum(outside_m, dredged_m - np.maximum(d, 0.0) / bank_slope)
    return np.where(d <= 0.0, dredged_m, bank)


def _open_polygon(channel: Channel, prolong_m: float) -> Polygon:
    """The channel polygon with both margins prolonged straight by ``prolong_m`` beyond each end."""

    def extend(line: np.ndarray) -> np.ndarray:
        head = line[0] + prolong_m * _unit(line[0] - line[1])
        tail = line[-1] + prolong_m * _unit(line[-1] - line[-2])
        return np.vstack([head, line, tail])

    left, right = extend(np.asarray(channel.left_margin)), extend(np.asarray(channel.right_margin))
    return Polygon(np.vstack([left, right[::-1]]))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.hypot(v[0], v[1])), 1e-9)


def _parametric(channel: Channel) -> FieldGrid:
    spec = channel.depth_spec
    res, margin = spec.grid_resolution_m, spec.grid_margin_m
    pts = np.vstack([channel.left_margin, channel.right_margin])
    low, high = GRID_RESOLUTION_RANGE_M
    if not (low <= res <= high and 0.0 <= margin <= MAX_GRID_MARGIN_M):
        raise SimulationInputError(f"channel {channel.name!r}: bathymetry grid_resolution_m {res!r} must be in "
                                   f"[{low:g}, {high:g}] m and grid_margin_m {margin!r} in "
                                   f"[0, {MAX_GRID_MARGIN_M:g}] m")
    x0, y0 = pts.min(axis=0) - margin
    x1, y1 = pts.max(axis=0) + margin
    nx_f, ny_f = math.ceil((x1 - x0) / res) + 1.0, math.ceil((y1 - y0) / res) + 1.0  # floats: no overflow
    if not nx_f * ny_f <= MAX_GRID_CELLS:
        raise SimulationInputError(f"channel {channel.name!r}: bathymetry grid of {nx_f:.0f} x {ny_f:.0f} nodes at "
                                   f"{res:g} m exceeds MAX_GRID_CELLS = {MAX_GRID_CELLS:,}; raise "
                                   "bathymetry.grid_resolution_m")
    nx, ny = int(nx_f), int(ny_f)
    xs, ys = x0 + res * np.arange(nx), y0 + res * np.arange(ny)
    gx, gy = np.meshgrid(xs, ys)
    polygon = _open_polygon(channel, 1.5 * margin + 2.0 * res)  # to the grid's edge beyond each end
    if not polygon.is_valid:  # a prolonged end crossing the channel elsewhere: keep the union of the parts
        polygon = shapely.make_valid(polygon)
    inside = shapely.contains_xy(polygon, gx, gy)
    distance = np.zeros_like(gx)
    # exact distances only where the bank slope is (a distance transform finds the band cheaply)
    from scipy.ndimage import distance_transform_edt

    rough = distance_transform_edt(~inside) * res
    band = (~inside) & (rough <= (spec.dredged_depth_m - spec.outside_depth_m) * spec.bank_slope + 2.0 * res)
    distance[band] = shapely.distance(shapely.points(gx[band], gy[band]), polygon)
    distance[(~inside) & ~band] = np.inf
    distance[inside] = -1.0
    depth = cross_section_depth(distance, spec.dredged_depth_m, spec.outside_depth_m, spec.bank_slope)
    return FieldGrid(float(x0), float(y0), res, res, np.stack([depth, np.zeros_like(depth)], axis=-1),
                     name=f"{channel.name} bathymetry")


def _from_file(channel: Channel) -> FieldGrid:
    spec = channel.depth_spec
    path = Path(spec.grid)
    if not path.is_absolute() and channel.path is not None:
        path = Path(channel.path).parent / path
    # the default axes ("x", "y") also find lon/lat axes; a geographic grid is reprojected through the [frame]
    coords = None if tuple(spec.coords) == ("x", "y") else spec.coords
    grid = load_field_grid(path, name=f"{channel.name} bathymetry", variables=(spec.variable, spec.variable),
                           coords=coords, frame=channel.frame, quantity="depth", owner=channel.name)
    check_extent(grid, np.vstack([channel.left_margin, channel.right_margin]), what=f"channel {channel.name!r}")
    return grid


@lru_cache(maxsize=128)
def _cached(channel: Channel) -> FieldGrid:
    return _from_file(channel) if channel.depth_spec.grid is not None else _parametric(channel)


def channel_depth_field(channel: Channel) -> FieldGrid:
    """The channel's depth field (m, + down; built once per channel object)."""
    return _cached(channel)
