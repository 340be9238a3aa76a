"""External current or wind grids: a grid as read from a file (:class:`RawField`, by :mod:`navsim.fields.readers`),
its units and axis checks, building a :class:`~navsim.fields.grid.FieldGrid` from it (loaded onto the channel's
frame by :func:`navsim.fields.geographic.load_field_grid`), the NPZ writer and the extent check.

Frames: x east, y north, metres (the same local frame as the channel), or longitude/latitude or another CRS
that the file names (CF conventions), resampled onto the channel's frame by :mod:`navsim.fields.geographic`;
``u`` east and ``v`` north components in m/s of the medium's velocity (water: towards where it flows; air:
towards where it blows), converted from a NetCDF ``units`` attribute. Axes must be evenly spaced and, in the
local frame, strictly increasing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from channels.limits import MAX_GRID_CELLS
from navsim.errors import SimulationInputError
from navsim.fields.grid import FieldGrid

__all__ = [
    "AXIS_RTOL",
    "RawField",
    "UNITS",
    "build_grid",
    "check_cells",
    "check_extent",
    "field_error",
    "regular_axis",
    "save_field_grid_npz",
]

#: Allowed deviation of an axis from even spacing, relative to the spacing.
AXIS_RTOL = 1e-6


def field_error(path: Path, message: str) -> SimulationInputError:
    """The error of a grid file: ``field file PATH: MESSAGE``."""
    return SimulationInputError(f"field file {path}: {message}")


def regular_axis(values: np.ndarray, path: Path, axis: str) -> tuple[float, float]:
    """(origin, spacing) in m of a 1-D coordinate array; raises unless strictly increasing and even.

    A single-node axis gets spacing 1.0 (it is never used: the field is constant along that axis).
    Tolerance: ``AXIS_RTOL`` times the spacing, plus a few float ulps of the coordinates' magnitude
    (so float32 UTM coordinates still pass).
    """
    a = np.asarray(values)
    if a.ndim != 1 or a.size < 1:
        raise field_error(path, f"axis {axis!r} must be a non-empty 1-D array, got shape {a.shape}")
    if a.dtype.kind not in "iuf":
        raise field_error(path, f"axis {axis!r} is not numeric (dtype {a.dtype})")
    eps = float(np.finfo(a.dtype).eps) if np.issubdtype(a.dtype, np.floating) else 0.0
    try:
        a = a.astype(np.float64)
    except (TypeError, ValueError):
        raise field_error(path, f"axis {axis!r} is not numeric") from None
    if not np.all(np.isfinite(a)):
        raise field_error(path, f"axis {axis!r} contains NaN or inf")
    if a.size == 1:
        return float(a[0]), 1.0
    with np.errstate(over="ignore"):
        steps = np.diff(a)
    if np.any(steps <= 0.0):
        k = int(np.flatnonzero(steps <= 0.0)[0])
        pair = f"{axis}[{k}]={a[k]:g}, {axis}[{k + 1}]={a[k + 1]:g}"
        raise field_error(path, f"axis {axis!r} is not strictly increasing ({pair})")
    with np.errstate(over="ignore"):
        spacing = (a[-1] - a[0]) / (a.size - 1)
    if not math.isfinite(spacing):
        raise field_error(path, f"axis {axis!r} spans more than the float range ({a[0]:g} to {a[-1]:g})")
    error = np.abs(a - (a[0] + spacing * np.arange(a.size)))
    tol = AXIS_RTOL * spacing + 4.0 * eps * float(np.max(np.abs(a)))
    if np.max(error) > tol:
        k = int(np.argmax(error))
        raise field_error(
            path,
            f"axis {axis!r} is not evenly spaced: mean spacing {spacing:g} m but {axis}[{k}]={a[k]:g} is "
            f"{error[k]:.3g} m off the regular axis (steps range {steps.min():g}..{steps.max():g} m); "
            "resample it onto a regular grid first",
        )
    return float(a[0]), float(spacing)


def check_cells(path: Path, nx: int, ny: int) -> None:
    """Raise SimulationInputError when an ``nx`` x ``ny`` grid has more than MAX_GRID_CELLS cells."""
    cells = int(nx) * int(ny)
    if cells > MAX_GRID_CELLS:
        raise field_error(path, f"a {int(nx):,} x {int(ny):,} grid has {cells:,} nodes, above the limit of "
                                f"{MAX_GRID_CELLS:,} (MAX_GRID_CELLS); resample it coarser or crop it to the channel")


def build_grid(
    path: Path,
    axes: tuple[np.ndarray, np.ndarray],
    comps: tuple[np.ndarray, np.ndarray],
    names: tuple[str, ...],
    name: str,
    fill_value: float | None,
) -> FieldGrid:
    """FieldGrid from axes (x, y), components (u, v) of shape (ny, nx); ``names`` = (x, y, u, v) labels."""
    x, y = axes
    check_cells(path, np.size(x), np.size(y))
    x0, dx = regular_axis(x, path, names[0])
    y0, dy = regular_axis(y, path, names[1])
    shape = (np.size(x), np.size(y))[::-1]
    out = []
    for var, arr in zip(names[2:], comps, strict=True):
        if np.asarray(arr).dtype.kind not in "iuf":
            raise field_error(path, f"variable {var!r} is not numeric (dtype {np.asarray(arr).dtype})")
        a = np.asarray(arr, dtype=np.float64)
        if a.shape != shape:
            raise field_error(path, f"variable {var!r} has shape {a.shape}, expected (ny, nx) = {shape}")
        bad = ~np.isfinite(a)
        if np.any(bad):
            if fill_value is None:
                raise field_error(
                    path,
                    f"variable {var!r} has {int(bad.sum())} NaN/inf node(s) (dry or land cells?); "
                    "pass fill_value=0.0 to replace them",
                )
            a = np.where(bad, float(fill_value), a)
        out.append(a)
    return FieldGrid(x0, y0, dx, dy, np.stack(out, axis=-1), name=name or path.stem)


_KNOT_M_S = 1852.0 / 3600.0
#: Accepted ``units`` attributes (UDUNITS spellings, lower case) and their factor to SI, per quantity.
UNITS = {
    "velocity": {"m/s": 1.0, "m s-1": 1.0, "m s^-1": 1.0, "m s**-1": 1.0, "m.s-1": 1.0, "ms-1": 1.0,
                 "meter second-1": 1.0, "metre second-1": 1.0, "meters/second": 1.0, "metres/second": 1.0,
                 "cm/s": 0.01, "cm s-1": 0.01, "cm.s-1": 0.01, "cm s^-1": 0.01,
                 "knots": _KNOT_M_S, "knot": _KNOT_M_S, "kn": _KNOT_M_S, "kt": _KNOT_M_S},
    "depth": {"m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0, "cm": 0.01},
}
_LON_UNITS = {"degrees_east", "degree_east", "degree_e", "degrees_e", "degreee", "degreese"}
_LAT_UNITS = {"degrees_north", "degree_north", "degree_n", "degrees_n", "degreen", "degreesn"}
_METRE_UNITS = {"m", "meter", "meters", "metre", "metres"}


@dataclass
class RawField:
    """A grid as read, before any conversion: axes (x, y) and components (u, v) of shape (ny, nx) in the file's
    own CRS and units; ``attrs`` holds the NetCDF attributes of (x, y, u, v) (empty for NPZ and CSV),
    ``crs_attr`` a CRS the file names (CF ``grid_mapping`` ``crs_wkt``/``spatial_ref``, or a ``crs``
    attribute) and ``grid_mapping_name`` the CF grid mapping's name, if any."""

    path: Path
    axes: tuple[np.ndarray, np.ndarray]
    comps: tuple[np.ndarray, np.ndarray]
    names: tuple[str, str, str, str]
    name: str
    attrs: tuple[dict, dict, dict, dict] = ({}, {}, {}, {})
    crs_attr: str | None = None
    grid_mapping_name: str | None = None

    def source_crs(self) -> str | None:
        """The CRS of the axes when they are not the local frame: the file's CRS attribute, else ``"EPSG:4326"``
        for longitude/latitude (axis names lon/lat or longitude/latitude, CF ``units`` degrees_east/
        degrees_north, ``standard_name`` longitude/latitude or a latitude_longitude grid mapping), else None
        (local metres). Axis units other than metres or degrees raise SimulationInputError."""
        xname, yname = self.names[:2]
        xattr, yattr = self.attrs[:2]
        xu, yu = (str(a.get("units", "")).strip().lower().replace(" ", "") for a in (xattr, yattr))
        by_name = xname.lower() in ("lon", "longitude") and yname.lower() in ("lat", "latitude")
        by_units = xu in _LON_UNITS and yu in _LAT_UNITS
        by_standard = xattr.get("standard_name") == "longitude" and yattr.get("standard_name") == "latitude"
        if self.crs_attr:
            return self.crs_attr
        if by_name or by_units or by_standard or self.grid_mapping_name == "latitude_longitude":
            for axis, unit, allowed in ((xname, xu, _LON_UNITS), (yname, yu, _LAT_UNITS)):
                if unit and unit not in allowed | {"degrees", "degree"}:
                    raise field_error(self.path, f"axis {axis!r} is longitude/latitude but has units {unit!r}; "
                                                 "expected degrees_east/degrees_north (CF conventions)")
            return "EPSG:4326"
        for axis, unit in ((xname, xu), (yname, yu)):
            if unit and unit not in _METRE_UNITS:
                raise field_error(self.path, f"axis {axis!r} has units {unit!r}; expected m (local frame) or "
                                             "degrees_east/degrees_north (longitude/latitude, CF conventions)")
        return None

    def si_factor(self, quantity: str) -> float:
        """The factor taking both components to SI (m/s, or m for ``quantity="depth"``) from their ``units``
        attributes (none: assumed SI); unknown or differing units raise SimulationInputError."""
        table = UNITS[quantity]
        factors = []
        for var, attrs in zip(self.names[2:], self.attrs[2:], strict=True):
            unit = attrs.get("units")
            if unit is None:
                factors.append(1.0)
                continue
            key = " ".join(str(unit).strip().lower().split())
            if key not in table:
                expected = "m/s (or cm/s, knots)" if quantity == "velocity" else "m (or cm)"
                raise field_error(self.path, f"variable {var!r} has units {unit!r}; expected {expected}")
            factors.append(table[key])
        if factors[0] != factors[1]:
            raise field_error(self.path, f"variables {self.names[2]!r} and {self.names[3]!r} have different units")
        return factors[0]


def save_field_grid_npz(grid: FieldGrid, path: str | Path) -> Path:
    """Write ``grid`` in the NPZ format :func:`load_field_grid` reads; returns the path written.

    Stores ``x`` (nx,), ``y`` (ny,) node coordinates in m, ``u``, ``v`` (ny, nx) in m/s and ``name``.
    A ``.npz`` suffix is added when missing.
    """
    path = Path(path)
    if path.suffix.lower() != ".npz":
        path = path.with_name(path.name + ".npz")
    x = grid.x0 + grid.dx * np.arange(grid.nx)
    y = grid.y0 + grid.dy * np.arange(grid.ny)
    from navsim.files import atomic_path

    with atomic_path(path) as tmp:  # a full disk or a kill leaves the old file, never a cut-short one
        np.savez(tmp, x=x, y=y, u=grid.values[..., 0], v=grid.values[..., 1], name=np.array(grid.name))
    return path


def check_extent(
    grid: FieldGrid, points_xy: np.ndarray, *, what: str = "channel", tolerance_m: float = 0.0
) -> None:
    """Raise :class:`SimulationInputError` if any point (m, shape (..., 2)) lies outside the grid's extent.

    Outside its extent a grid is clamped to its edge values, which for a hydrodynamic model's output is
    rarely what the user meant. The message names the grid, how many points fall outside and how far
    (m). A 1 x 1 (uniform) grid covers everything; an axis with a single node is not checked.
    """
    if grid.nx == 1 and grid.ny == 1:
        return
    pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        return
    xmin, xmax, ymin, ymax = grid.extent
    out_x = np.maximum(np.maximum(xmin - pts[:, 0], pts[:, 0] - xmax), 0.0) * (grid.nx > 1)
    out_y = np.maximum(np.maximum(ymin - pts[:, 1], pts[:, 1] - ymax), 0.0) * (grid.ny > 1)
    beyond = np.hypot(out_x, out_y)
    outside = beyond > tolerance_m
    if np.any(outside):
        k = int(np.argmax(beyond))
        raise SimulationInputError(
            f"{what} extends outside field {grid.name!r}: {int(outside.sum())} of {pts.shape[0]} point(s) "
            f"outside x [{xmin:g}, {xmax:g}] m, y [{ymin:g}, {ymax:g}] m, up to {beyond[k]:.1f} m beyond it "
            f"(at x={pts[k, 0]:g}, y={pts[k, 1]:g}); the field would be clamped to its edge values there"
        )
