"""Geographic grids on a channel's local frame: a current, wind or depth grid whose axes are longitude/latitude
(CF conventions: ``lon``/``lat`` names, ``degrees_east``/``degrees_north`` units) or another CRS is resampled
onto a regular grid in the channel's local frame (x east, y north, m: its ``[frame]`` CRS translated to the
origin).

Each local node is mapped with pyproj to the source CRS and sampled bilinearly there (NaN nodes, e.g. land,
propagate to the nodes next to them). Vector components are rotated from the source's east/north (true
east/north for lon/lat) to the frame CRS's grid east/north by the meridian convergence: a UTM frame's grid
north is up to ~3 deg off true north at the zone's edges, which is a cross-track current of 5 % of the speed.
With ``gamma`` = pyproj's ``meridian_convergence`` (deg; negative east of the central meridian in the southern
hemisphere) true north points at the grid azimuth ``theta = -gamma`` and a vector ``(u, v)`` (true east,
north) becomes ``(u cos theta + v sin theta, -u sin theta + v cos theta)`` on the grid.

The local grid covers the part of the source grid's footprint that is an axis-aligned rectangle in the local
frame, with nodes on multiples of ``resolution_m`` (default: the source's smaller spacing in metres, rounded to
the metre).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from channels.model import Channel
from channels.tables import Frame
from navsim.errors import SimulationInputError
from navsim.fields.external import (
    UNITS,
    RawField,
    build_grid,
    check_cells,
    check_extent,
    field_error,
    regular_axis,
)
from navsim.fields.grid import FieldGrid
from navsim.fields.readers import read_field

__all__ = ["MAX_NODES", "LoadedField", "load_channel_field", "load_field_grid", "load_on_frame", "reproject",
           "grid_north_azimuth_deg"]

#: Largest local grid built by a reprojection (nodes; below MAX_GRID_CELLS: the resampling holds about 15 float64
#: arrays of this size, ~0.5 GB).
MAX_NODES = 4_000_000
#: Points per edge used to trace the source grid's footprint in the local frame.
_EDGE_SAMPLES = 64
#: Metres per degree of latitude (mean, for the default resolution only).
_M_PER_DEG = 111_195.0


@dataclass(frozen=True)
class LoadedField:
    """A grid on the channel's local frame and how it was made (``source``: one line for reports)."""

    grid: FieldGrid
    source: str
    source_crs: str | None = None
    max_rotation_deg: float = 0.0


def _pyproj():
    import pyproj

    return pyproj


def _frame_crs(frame: Frame | None, path: Path, source_crs: str, owner: str) -> tuple[Any, float, float]:
    who = f"channel {owner!r}" if owner else "the channel"
    if frame is None:
        raise field_error(path, f"its axes are in {source_crs} (not the local frame); reprojecting them needs the "
                                f"channel's [frame] (crs, origin_easting_m/origin_northing_m), and {who} has none")
    if frame.origin_easting_m is None or frame.origin_northing_m is None:
        raise field_error(path, f"its axes are in {source_crs}; reprojecting them needs origin_easting_m/"
                                f"origin_northing_m in the [frame] of {who}")
    pyproj = _pyproj()
    try:
        crs = pyproj.CRS.from_user_input(frame.crs)
    except pyproj.exceptions.CRSError:
        raise field_error(path, f"the [frame] crs {frame.crs!r} of {who} is not a CRS pyproj knows") from None
    return crs, float(frame.origin_easting_m), float(frame.origin_northing_m)


def grid_north_azimuth_deg(crs: Any, lon_deg: np.ndarray, lat_deg: np.ndarray) -> np.ndarray:
    """Azimuth of true north on the grid of the projected ``crs`` (deg, clockwise from grid north) at WGS 84
    points: ``-meridian_convergence`` of pyproj (0 for a geographic CRS)."""
    pyproj = _pyproj()
    crs = pyproj.CRS.from_user_input(crs)
    if not crs.is_projected:
        return np.zeros(np.shape(lon_deg))
    factors = pyproj.Proj(crs).get_factors(np.asarray(lon_deg, dtype=np.float64), np.asarray(lat_deg,
                                                                                            dtype=np.float64))
    return -np.asarray(factors.meridian_convergence, dtype=np.float64)


def _source_axis(values: np.ndarray, path: Path, axis: str) -> tuple[np.ndarray, bool]:
    """A source axis as float64, increasing; ``True`` when it was stored decreasing (flipped here)."""
    a = np.asarray(values)
    if a.ndim == 1 and a.size > 1 and a.dtype.kind in "iuf" and np.all(np.diff(a.astype(np.float64)) < 0):
        return a.astype(np.float64)[::-1], True
    return np.asarray(values), False


def _node_count(low: float, high: float, res: float) -> int:
    """Multiples of ``res`` (m) in [low, high] (m), the count of the local axis; a count beyond any grid (also an
    infinite quotient of a tiny ``res``) is returned as MAX_NODES + 1."""
    first, last = low / res - 1e-9, high / res + 1e-9
    if not (math.isfinite(first) and math.isfinite(last)) or last - first > MAX_NODES:
        return MAX_NODES + 1
    return max(0, math.floor(last) - math.ceil(first) + 1)


def reproject(raw: RawField, source_crs: str, frame: Frame | None, *, resolution_m: float | None = None,
              fill_value: float | None = None, rotate: bool = True, owner: str = "") -> LoadedField:
    """``raw`` (axes in ``source_crs``) resampled onto the local frame of ``frame`` (module docstring).

    ``rotate`` turns the components (east, north) from the source's axes to the frame's grid axes (vectors;
    off for a scalar such as depth). Raises SimulationInputError naming the file on a missing frame, an
    unknown CRS, a grid too small for one node or a request above :data:`MAX_NODES` nodes.
    """
    pyproj = _pyproj()
    path = raw.path
    target, e0, n0 = _frame_crs(frame, path, source_crs, owner)
    try:
        source = pyproj.CRS.from_user_input(source_crs)
    except pyproj.exceptions.CRSError:
        raise field_error(path, f"names a CRS pyproj does not know: {source_crs[:80]!r}") from None
    check_cells(path, np.size(raw.axes[0]), np.size(raw.axes[1]))
    (a, flip_a), (b, flip_b) = (_source_axis(raw.axes[0], path, raw.names[0]),
                                _source_axis(raw.axes[1], path, raw.names[1]))
    comps = []
    for c in raw.comps:
        c = np.asarray(c, dtype=np.float64)
        comps.append(c[::-1 if flip_b else 1, ::-1 if flip_a else 1])
    a0, da = regular_axis(a, path, raw.names[0])
    b0, db = regular_axis(b, path, raw.names[1])
    na, nb = np.size(a), np.size(b)
    if na < 2 or nb < 2:
        raise field_error(path, f"a {na} x {nb} grid in {source_crs} cannot be resampled; it needs 2 nodes per axis")
    if source.is_geographic:
        for axis, lo, hi, low_ok, high_ok in ((raw.names[0], a0, a0 + da * (na - 1), -180.0, 360.0),
                                              (raw.names[1], b0, b0 + db * (nb - 1), -90.0, 90.0)):
            if lo < low_ok or hi > high_ok:
                raise field_error(path, f"axis {axis!r} spans {lo:g}..{hi:g} deg, outside [{low_ok:g}, {high_ok:g}]")
    try:
        to_local = pyproj.Transformer.from_crs(source, target, always_xy=True)
        to_source = pyproj.Transformer.from_crs(target, source, always_xy=True)
        to_lonlat = pyproj.Transformer.from_crs(target, "EPSG:4326", always_xy=True)
    except (pyproj.exceptions.ProjError, pyproj.exceptions.CRSError) as exc:
        raise field_error(path, f"cannot project from {source_crs[:80]!r} onto the channel's [frame] crs "
                                f"{frame.crs[:80]!r} ({' '.join(str(exc).split())[:120]})") from None
    a1, b1 = a0 + da * (na - 1), b0 + db * (nb - 1)

    # the footprint's inner axis-aligned rectangle in the local frame
    t = np.linspace(0.0, 1.0, _EDGE_SAMPLES)
    edges = {"west": (np.full_like(t, a0), b0 + t * (b1 - b0)), "east": (np.full_like(t, a1), b0 + t * (b1 - b0)),
             "south": (a0 + t * (a1 - a0), np.full_like(t, b0)), "north": (a0 + t * (a1 - a0), np.full_like(t, b1))}
    local = {}
    for key, (ea, eb) in edges.items():
        ex, ey = to_local.transform(ea, eb)
        ex, ey = np.asarray(ex) - e0, np.asarray(ey) - n0
        if not (np.all(np.isfinite(ex)) and np.all(np.isfinite(ey))):
            raise field_error(path, f"the grid's {key} edge cannot be projected onto {frame.crs} (outside its area)")
        local[key] = (ex, ey)
    xmin, xmax = float(np.max(local["west"][0])), float(np.min(local["east"][0]))
    ymin, ymax = float(np.max(local["south"][1])), float(np.min(local["north"][1]))

    if resolution_m is None:
        if source.is_geographic:
            lat_mid = math.radians(0.5 * (b0 + b1))
            spacing = min(da * _M_PER_DEG * math.cos(lat_mid), db * _M_PER_DEG)
        else:
            spacing = min(da, db)
        resolution_m = float(max(1.0, round(spacing)))
    if not (math.isfinite(resolution_m) and resolution_m > 0):
        raise SimulationInputError(f"resolution_m must be a finite number > 0, got {resolution_m!r}")
    res = float(resolution_m)
    nx, ny = _node_count(xmin, xmax, res), _node_count(ymin, ymax, res)  # counted before anything is allocated
    if nx < 1 or ny < 1:
        raise field_error(path, f"its footprint holds no {res:g} m node in the local frame (x {xmin:.0f}..{xmax:.0f}, "
                                f"y {ymin:.0f}..{ymax:.0f} m); use a smaller resolution")
    if nx * ny > MAX_NODES:
        raise field_error(path, f"resampled at {res:g} m it would have {nx:,} x {ny:,} nodes (> {MAX_NODES:,}, "
                                "MAX_NODES); pass a coarser resolution")
    xs = res * np.arange(math.ceil(xmin / res - 1e-9), math.floor(xmax / res + 1e-9) + 1)
    ys = res * np.arange(math.ceil(ymin / res - 1e-9), math.floor(ymax / res + 1e-9) + 1)

    gx, gy = np.meshgrid(xs, ys)
    sa, sb = to_source.transform(gx + e0, gy + n0)
    sa, sb = np.asarray(sa, dtype=np.float64), np.asarray(sb, dtype=np.float64)
    if source.is_geographic and a1 > 180.0:  # a 0..360 longitude axis
        sa = np.where(sa < a0, sa + 360.0, sa)
    fi = np.clip((sa - a0) / da, 0.0, na - 1.0)
    fj = np.clip((sb - b0) / db, 0.0, nb - 1.0)
    i0 = np.minimum(np.floor(fi).astype(np.int64), na - 2)
    j0 = np.minimum(np.floor(fj).astype(np.int64), nb - 2)
    wi, wj = fi - i0, fj - j0
    sampled = []
    for c in comps:
        sampled.append((1 - wj) * ((1 - wi) * c[j0, i0] + wi * c[j0, i0 + 1])
                       + wj * ((1 - wi) * c[j0 + 1, i0] + wi * c[j0 + 1, i0 + 1]))
    u, v = sampled
    max_rotation = 0.0
    if rotate:
        lon, lat = to_lonlat.transform(gx + e0, gy + n0)
        theta_deg = grid_north_azimuth_deg(target, lon, lat)
        if source.is_projected:
            theta_deg = theta_deg - grid_north_azimuth_deg(source, lon, lat)
        theta = np.radians(theta_deg)
        u, v = u * np.cos(theta) + v * np.sin(theta), -u * np.sin(theta) + v * np.cos(theta)
        max_rotation = float(np.max(np.abs(theta_deg)))
    grid = build_grid(path, (xs, ys), (u, v), (f"local x (from {raw.names[0]})", f"local y (from {raw.names[1]})",
                                               raw.names[2], raw.names[3]), raw.name, fill_value)
    what = "longitude/latitude (EPSG:4326)" if source.is_geographic else f"{source.name}"
    rotation = f", vectors rotated by up to {max_rotation:.3f} deg (meridian convergence)" if rotate else ""
    text = (f"{path}: {na} x {nb} grid in {what}, resampled at {res:g} m onto the {frame.crs} frame of the "
            f"channel{rotation}")
    return LoadedField(grid, text, source_crs, max_rotation)


def load_on_frame(path: str | Path, frame: Frame | None, *, name: str = "", variables=None, coords=None,
                  resolution_m: float | None = None, fill_value: float | None = None, quantity: str = "velocity",
                  owner: str = "") -> LoadedField:
    """A grid file in SI units (``quantity``'s) on the local frame: read as is when its axes are local metres,
    else reprojected through ``frame`` (:func:`reproject`; vectors rotated when ``quantity`` is a velocity)."""
    raw = read_field(path, name=name, variables=variables, coords=coords)
    factor = raw.si_factor(quantity)
    if factor != 1.0:
        raw.comps = (np.asarray(raw.comps[0], dtype=np.float64) * factor,
                     np.asarray(raw.comps[1], dtype=np.float64) * factor)
    source_crs = raw.source_crs()
    if source_crs is None:
        grid = build_grid(raw.path, raw.axes, raw.comps, raw.names, raw.name, fill_value)
        return LoadedField(grid, f"{raw.path}: grid in the local frame (m), read as is")
    return reproject(raw, source_crs, frame, resolution_m=resolution_m, fill_value=fill_value,
                     rotate=quantity == "velocity", owner=owner)


def load_field_grid(
    path: str | Path,
    *,
    name: str = "",
    variables: Sequence[str] | None = None,
    coords: Sequence[str] | None = None,
    fill_value: float | None = None,
    frame: Frame | None = None,
    resolution_m: float | None = None,
    quantity: str = "velocity",
    owner: str = "",
) -> FieldGrid:
    """Load a regular-grid vector field (current or wind) from an NPZ, CSV or NetCDF file.

    ``variables`` names the east and north components (default ``u``, ``v``, else in NetCDF the CF standard
    names ``eastward_sea_water_velocity``/``northward_...`` or ``eastward_wind``/``northward_wind``) and
    ``coords`` the east and north axes (default ``x``, ``y`` in the local channel frame, m; else ``lon``/``lat``
    or ``longitude``/``latitude``). Components with a NetCDF ``units`` attribute are converted to m/s (cm/s and
    knots are; anything else is an error). Axes in longitude/latitude or in a CRS the file names (CF
    conventions, see :meth:`RawField.source_crs`) are resampled onto the local frame of ``frame`` (a channel's
    ``[frame]``) by :func:`reproject`, every ``resolution_m`` m; without ``frame`` that
    is an error naming ``owner`` (the channel). ``quantity="depth"`` reads a scalar in m (both variables the
    same) that is not rotated. ``name`` defaults to the name stored in an NPZ file, else the file stem. NaN/inf
    values are an error unless ``fill_value`` (m/s) is given to replace them. Raises
    :class:`SimulationInputError` naming the file (and the axis or variable) on any problem, and
    :class:`NavsimError` when NetCDF support is not installed.
    """
    if fill_value is not None and not math.isfinite(fill_value):
        raise SimulationInputError(f"fill_value must be finite, got {fill_value}")
    if quantity not in UNITS:
        raise SimulationInputError(f"quantity must be one of {', '.join(UNITS)}, got {quantity!r}")
    return load_on_frame(path, frame, name=name, variables=variables, coords=coords, resolution_m=resolution_m,
                         fill_value=fill_value, quantity=quantity, owner=owner).grid


def load_channel_field(channel: Channel, path: str | Path, *, variables: tuple[str, str] | None = None,
                       coords: tuple[str, str] | None = None, resolution_m: float | None = None,
                       fill_value: float | None = None, quantity: str = "velocity") -> LoadedField:
    """A current or wind grid file (any format of :func:`load_field_grid`) on the
    channel's local frame, reprojected through its ``[frame]`` when the file is geographic, and checked to
    cover the channel's margins (:func:`~navsim.fields.external.check_extent`)."""
    loaded = load_on_frame(path, channel.frame, variables=variables, coords=coords, resolution_m=resolution_m,
                           fill_value=fill_value, quantity=quantity, owner=channel.name)
    check_extent(loaded.grid, np.vstack([channel.left_margin, channel.right_margin]),
                 what=f"channel {channel.name!r}")
    return loaded
