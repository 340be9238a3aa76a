"""The readers of external current or wind grids: an NPZ, CSV or NetCDF file as read (:class:`RawField`).

Formats (``navsim/fields/README.md`` has the details), chosen by the file suffix:

- ``.npz``: arrays ``x`` (nx,), ``y`` (ny,), ``u`` (ny, nx), ``v`` (ny, nx); optional ``name``.
- ``.csv``: a header row naming at least ``x,y,u,v``, then one row per node of a regular grid, in any order.
- ``.nc``, ``.nc4``, ``.cdf``, ``.netcdf``: NetCDF read through xarray (``pip install navsim[netcdf]``).

Frames and units as in :mod:`navsim.fields.external`.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Container, Sequence
from pathlib import Path

import numpy as np

from channels.files import check_regular_file, read_npz, read_text
from channels.limits import MAX_GRID_CELLS, MAX_NPZ_MEMBER_BYTES
from navsim.errors import NavsimError, SimulationInputError
from navsim.fields.external import RawField, field_error, regular_axis

__all__ = ["AUTO_COORDS", "CF_VECTOR_NAMES", "NETCDF_SUFFIXES", "read_field"]

#: What a NetCDF backend raises on a file it cannot parse (the backends differ).
_NETCDF_ERRORS = (OSError, ValueError, TypeError, KeyError, IndexError, RuntimeError, EOFError, AttributeError)

NETCDF_SUFFIXES = (".nc", ".nc4", ".cdf", ".netcdf")
#: Coordinate pairs tried, in order, when ``coords`` is not given: local metres, then CF/common lon/lat names.
AUTO_COORDS = (("x", "y"), ("lon", "lat"), ("longitude", "latitude"))
#: CF standard names of east/north components tried (NetCDF) when ``variables`` is not given and u, v are absent.
CF_VECTOR_NAMES = (
    ("eastward_sea_water_velocity", "northward_sea_water_velocity"),
    ("surface_eastward_sea_water_velocity", "surface_northward_sea_water_velocity"),
    ("eastward_wind", "northward_wind"),
)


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
