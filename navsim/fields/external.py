"""External current or wind grids: read a real hydrodynamic (or atmospheric) model's output (loaded onto the
channel's frame by :func:`navsim.fields.geographic.load_field_grid`).

Formats (``navsim/fields/README.md`` has the details), chosen by the file suffix:

- ``.npz``: arrays ``x`` (nx,), ``y`` (ny,), ``u`` (ny, nx), ``v`` (ny, nx); optional ``name``.
- ``.csv``: a header row naming at least ``x,y,u,v``, then one row per node of a regular grid, in any order.
- ``.nc``, ``.nc4``, ``.cdf``, ``.netcdf``: NetCDF read through xarray (``pip install navsim[netcdf]``).

Frames: x east, y north, metres (the same local frame as the channel), or longitude/latitude or another CRS
that the file names (CF conventions), resampled onto the channel's frame by :mod:`navsim.fields.geographic`;
``u`` east and ``v`` north components in m/s of the medium's velocity (water: towards where it flows; air:
towards where it blows), converted from a NetCDF ``units`` attribute. Axes must be evenly spaced and, in the
local frame, strictly increasing.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Container, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from channels.files import check_regular_file, read_npz, read_text
from channels.limits import MAX_GRID_CELLS, MAX_NPZ_MEMBER_BYTES
from navsim.errors import NavsimError, SimulationInputError
from navsim.fields.grid import FieldGrid

__all__ = [
    "AUTO_COORDS",
    "AXIS_RTOL",
    "CF_VECTOR_NAMES",
    "RawField",
    "UNITS",
    "read_field",
    "NETCDF_SUFFIXES",
    "build_grid",
    "check_cells",
    "check_extent",
    "field_error",
    "regular_axis",
    "save_field_grid_npz",
]

#: Allowed deviation of an axis from even spacing, relative to the spacing.
AXIS_RTOL = 1e-6

#: What a NetCDF backend raises on a file it cannot parse (the backends differ).
_NETCDF_ERRORS = (OSError, ValueError, TypeError, KeyError, IndexError, RuntimeError, EOFError, AttributeError)

NETCDF_SUFFIXES = (".nc", ".nc4", ".cdf", ".netcdf")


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


#: Coordinate pairs tried, in order, when ``coords`` is not given: local metres, then CF/common lon/lat names.
AUTO_COORDS = (("x", "y"), ("lon", "lat"), ("longitude", "latitude"))
#: CF standard names of east/north components tried (NetCDF) when ``variables`` is not given and u, v are absent.
CF_VECTOR_NAMES = (
    ("eastward_sea_water_velocity", "northward_sea_water_velocity"),
    ("surface_eastward_sea_water_velocity", "surface_northward_sea_water_velocity"),
    ("eastward_wind", "northward_wind"),
)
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


def read_field(
    path: str | Path,
    *,
    name: str = "",
    variables: Sequence[str] | None = None,
    coords: Sequence[str] | None = None,
) -> RawField:
    """The grid of an NPZ, CSV or NetCDF file as read (:class:`RawField`); see
    :func:`navsim.fields.geographic.load_field_grid`."""
    path = Path(path)
    variables = tuple(variables) if variables is not None else None
    coords = tuple(coords) if coords is not None else None
    if (variables is not None and len(variables) != 2) or (coords is not None and len(coords) != 2):
        raise SimulationInputError(
            f"variables and coords must name two entries each, got {variables}, {coords}"
        )
    if not path.exists() and not path.is_symlink():
        raise field_error(path, "not found")
    check_regular_file(path, SimulationInputError, "field grid file")  # a FIFO or a device: refused at once
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _load_npz(path, name, variables, coords)
    if suffix == ".csv":
        return _load_csv(path, name, variables, coords)
    if suffix in NETCDF_SUFFIXES:
        return _load_netcdf(path, name, variables, coords)
    raise field_error(
        path, f"unknown format {suffix!r}; expected .npz, .csv or one of {', '.join(NETCDF_SUFFIXES)}"
    )


def _pick(available: Container[str], given: tuple[str, ...] | None, candidates: Sequence[tuple[str, str]]
          ) -> tuple[str, ...]:
    """``given``, else the first candidate pair present in ``available``, else the first candidate."""
    if given is not None:
        return given
    return next((pair for pair in candidates if all(n in available for n in pair)), candidates[0])


def _load_npz(
    path: Path, name: str, variables: tuple[str, ...] | None, coords: tuple[str, ...] | None
) -> RawField:
    arrays = read_npz(path, lambda problem: field_error(path, problem), max_elements=MAX_GRID_CELLS)
    coords = _pick(arrays, coords, AUTO_COORDS)
    variables = _pick(arrays, variables, (("u", "v"),))
    missing = [k for k in (*coords, *variables) if k not in arrays]
    if missing:
        raise field_error(
            path, f"missing array(s) {', '.join(missing)}; found {', '.join(sorted(arrays)) or 'none'}"
        )
    stored = str(arrays["name"]) if "name" in arrays and arrays["name"].ndim == 0 else ""
    x, y = (arrays[c] for c in coords)
    u, v = (arrays[k] for k in variables)
    return RawField(path, (x, y), (u, v), (*coords, *variables), name or stored or path.stem)  # type: ignore[arg-type]


def _short(exc: BaseException) -> str:
    """``Type: message`` of an exception on one line, at most 120 characters."""
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= 120 else text[:117] + "..."


def _merge_close(values: np.ndarray) -> np.ndarray:
    """Sorted distinct coordinates, merging values closer than 1e-6 of the total range (float noise)."""
    uniq = np.unique(values)
    if uniq.size < 2:
        return uniq
    tol = 1e-6 * (uniq[-1] - uniq[0])
    group = np.concatenate([[0], np.cumsum(np.diff(uniq) > tol)])
    return np.bincount(group, weights=uniq) / np.bincount(group)


def _load_csv(
    path: Path, name: str, variables: tuple[str, ...] | None, coords: tuple[str, ...] | None
) -> RawField:
    text = read_text(path, SimulationInputError, "field grid file", "CSV")
    try:
        rows = [
            (n, r)
            for n, r in enumerate(csv.reader(text.splitlines()), start=1)
            if r and not r[0].lstrip().startswith("#")
        ]
    except csv.Error as exc:
        raise field_error(path, f"not readable as CSV ({exc})") from None
    if not rows:
        raise field_error(path, "empty CSV")
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    coords = _pick(header, coords, AUTO_COORDS)
    variables = _pick(header, variables, (("u", "v"),))
    wanted = (*coords, *variables)
    missing = [c for c in wanted if c not in header]
    if missing:
        raise field_error(path, f"header (line {header_line}) lacks column(s) {', '.join(missing)}; found {header}")
    cols = [header.index(c) for c in wanted]
    body = rows[1:]
    if not body:
        raise field_error(path, "no data rows")
    if len(body) > MAX_GRID_CELLS:
        raise field_error(path, f"{len(body):,} data rows, above the limit of {MAX_GRID_CELLS:,} grid nodes "
                                "(MAX_GRID_CELLS)")
    try:
        table = np.array([[float(r[c]) for c in cols] for _, r in body], dtype=np.float64)
    except (ValueError, IndexError):
        for line, r in body:
            try:
                [float(r[c]) for c in cols]
            except (ValueError, IndexError):
                raise field_error(path, f"line {line}: cannot read {len(cols)} numbers from {r}") from None
        raise
    x, y = table[:, 0], table[:, 1]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise field_error(path, "x or y contains NaN or inf")
    with np.errstate(over="ignore"):
        span = max(float(np.ptp(x)), float(np.ptp(y)))
    if not math.isfinite(span):
        raise field_error(path, "x or y spans more than the float range")
    xs, ys = _merge_close(x), _merge_close(y)
    x0, dx = regular_axis(xs, path, coords[0])
    y0, dy = regular_axis(ys, path, coords[1])
    nx, ny = xs.size, ys.size
    fi, fj = np.rint((x - x0) / dx), np.rint((y - y0) / dy)
    if not (np.all((fi >= 0) & (fi < nx)) and np.all((fj >= 0) & (fj < ny))):
        raise field_error(path, "the x, y of the rows do not fall on one regular grid")
    i, j = fi.astype(np.int64), fj.astype(np.int64)
    flat = j * nx + i
    nodes, counts = np.unique(flat, return_counts=True)
    if np.any(counts > 1):
        node = int(nodes[np.flatnonzero(counts > 1)[0]])
        lines = [body[k][0] for k in np.flatnonzero(flat == node)]
        raise field_error(
            path, f"node x={xs[node % nx]:g}, y={ys[node // nx]:g} appears more than once (lines {lines})"
        )
    if nodes.size < nx * ny:
        gaps = np.flatnonzero(nodes != np.arange(nodes.size))
        node = int(gaps[0]) if gaps.size else int(nodes.size)  # the first missing node index
        raise field_error(
            path,
            f"grid is incomplete: {nx * ny - nodes.size} of {nx} x {ny} = {nx * ny} nodes missing, "
            f"e.g. x={xs[node % nx]:g}, y={ys[node // nx]:g}",
        )
    u = np.empty(nx * ny)
    v = np.empty(nx * ny)
    u[flat] = table[:, 2]
    v[flat] = table[:, 3]
    comps = (u.reshape(ny, nx), v.reshape(ny, nx))
    return RawField(path, (xs, ys), comps, (*coords, *variables), name or path.stem)  # type: ignore[arg-type]


def _attrs(obj: object) -> dict:
    """The attributes of an xarray object as a plain dict (``{}`` when it has none)."""
    attrs = getattr(obj, "attrs", None)
    return dict(attrs) if attrs is not None and hasattr(attrs, "items") else {}


def _load_netcdf(
    path: Path, name: str, variables: tuple[str, ...] | None, coords: tuple[str, ...] | None
) -> RawField:
    try:
        import xarray as xr
    except ImportError:
        raise NavsimError(
            f"field file {path}: reading NetCDF needs xarray (and netCDF4 for NetCDF4/HDF5 files): "
            "pip install navsim[netcdf]"
        ) from None
    try:
        ds = xr.open_dataset(path)
    except ImportError as exc:
        raise NavsimError(
            f"field file {path}: xarray could not open it ({exc}); "
            "for NetCDF support: pip install navsim[netcdf]"
        ) from None
    except _NETCDF_ERRORS as exc:
        raise field_error(path, f"not a readable NetCDF file ({_short(exc)})") from None
    try:
        coords = _pick(ds, coords, AUTO_COORDS)
        if variables is None and not ("u" in ds and "v" in ds):
            by_standard = {str(_attrs(ds[k]).get("standard_name")): str(k) for k in getattr(ds, "data_vars", ds)}
            pair = next((p for p in CF_VECTOR_NAMES if all(n in by_standard for n in p)), None)
            variables = (by_standard[pair[0]], by_standard[pair[1]]) if pair else ("u", "v")
        variables = variables or ("u", "v")
        missing = [k for k in (*coords, *variables) if k not in ds]
        if missing:
            raise field_error(path, f"missing variable(s) {', '.join(missing)}")
        xname, yname = coords
        for key in (*coords, *variables):
            _check_netcdf_size(path, key, ds[key])
        x = np.asarray(ds[xname].values)
        y = np.asarray(ds[yname].values)
        comps = [_grid_variable(path, var, ds[var], xname, yname) for var in variables]
        attrs = tuple(_attrs(ds[k]) for k in (*coords, *variables))
        crs_attr, mapping_name = _netcdf_crs(ds, attrs[2])
    except NavsimError:
        raise
    except _NETCDF_ERRORS as exc:
        raise field_error(path, f"damaged NetCDF file ({_short(exc)})") from None
    finally:
        ds.close()
    return RawField(path, (x, y), (comps[0], comps[1]), (*coords, *variables),  # type: ignore[arg-type]
                    name or path.stem, attrs, crs_attr, mapping_name)  # type: ignore[arg-type]


def _check_netcdf_size(path: Path, key: str, da: object) -> None:
    """Refuse a NetCDF variable of more than MAX_GRID_CELLS values or MAX_NPZ_MEMBER_BYTES bytes, from its shape
    alone (xarray reads the data lazily, so nothing is loaded yet)."""
    shape = tuple(int(n) for n in getattr(da, "shape", ()))
    values = math.prod(shape)
    itemsize = int(getattr(getattr(da, "dtype", None), "itemsize", 8) or 8)
    if values > MAX_GRID_CELLS:
        raise field_error(path, f"variable {key!r} has shape {shape}: {values:,} values, above the limit of "
                                f"{MAX_GRID_CELLS:,} (MAX_GRID_CELLS); select one time and level, crop or coarsen it "
                                "first")
    if values * itemsize > MAX_NPZ_MEMBER_BYTES:
        raise field_error(path, f"variable {key!r} has {values * itemsize:,} bytes, above the limit of "
                                f"{MAX_NPZ_MEMBER_BYTES:,} (MAX_NPZ_MEMBER_BYTES)")


def _netcdf_crs(ds: object, var_attrs: dict) -> tuple[str | None, str | None]:
    """(CRS text, CF grid_mapping_name) named by a NetCDF file: the variable's ``grid_mapping`` variable
    (``crs_wkt``, ``spatial_ref`` or ``epsg_code``; CF 1.7 sec. 5.6), else a ``crs`` attribute of the
    variable or of the file (e.g. ``"EPSG:31983"``); a latitude_longitude mapping gives no CRS text."""
    mapping = var_attrs.get("grid_mapping")
    if isinstance(mapping, str) and mapping in ds:  # type: ignore[operator]
        gm = _attrs(ds[mapping])  # type: ignore[index]
        text = gm.get("crs_wkt") or gm.get("spatial_ref") or gm.get("epsg_code")
        mapping_name = gm.get("grid_mapping_name")
        if text:
            return str(text), str(mapping_name) if mapping_name else None
        if mapping_name:
            return None, str(mapping_name)
    for source in (var_attrs, _attrs(ds)):
        if isinstance(source.get("crs"), str) and source["crs"].strip():
            return source["crs"].strip(), None
    return None, None


def _grid_variable(path: Path, var: str, da: object, xname: str, yname: str) -> np.ndarray:
    """A NetCDF variable as a (ny, nx) array: any other dimension must have length 1 (one time, one level)."""
    dims = tuple(getattr(da, "dims", ()))
    arr = np.asarray(da.values)  # type: ignore[attr-defined]
    if xname not in dims or yname not in dims:
        raise field_error(
            path, f"variable {var!r} has dimensions {dims}, expected to include {yname!r} and {xname!r}"
        )
    extra = [k for k, d in enumerate(dims) if d not in (xname, yname)]
    for k in extra:
        if arr.shape[k] != 1:
            raise field_error(
                path,
                f"variable {var!r} has {arr.shape[k]} entries along {dims[k]!r}; select one "
                "(one time, one depth level) before loading",
            )
    arr = arr.squeeze(axis=tuple(extra)) if extra else arr
    kept = [d for d in dims if d in (xname, yname)]
    return arr if kept == [yname, xname] else arr.T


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
