"""Loading and validating channel TOML files (format: ``channels/README.md``).

Built-in channels live in ``channels/data``; their names are the file stems with ``_`` written ``-``
(``porto_sudeste.toml`` is ``"porto-sudeste"``). Any other ``.toml`` path works too.

Every problem raises :class:`~channels.errors.ChannelFileError` whose message names the file, the field
and the problem; nothing is silently repaired or defaulted beyond the documented defaults.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from channels.errors import ChannelFileError, NavsimError
from channels.files import describe, is_number, kind_hint, read_toml
from channels.limits import MAX_LINE_POINTS
from channels.model import WAYPOINT_SPACING_M, Channel
from channels.tables import Bathymetry, CurrentGrids, Frame, TidalCurrentParams

DATA_DIR = Path(__file__).resolve().parent / "data"

_REQUIRED, _OPTIONAL = True, False

#: Allowed keys per table: key -> (expected kind, required). Kinds: "str", "number", "table", "polyline",
#: "direction" (a number or a list of [station_m, deg] pairs).
_TOP_KEYS = {
    "name": ("str", _REQUIRED),
    "title": ("str", _REQUIRED),
    "source": ("str", _REQUIRED),
    "provenance": ("str", _REQUIRED),
    "notes": ("str", _OPTIONAL),
    "geometry": ("table", _REQUIRED),
    "frame": ("table", _OPTIONAL),
    "tidal_current": ("table", _OPTIONAL),
    "bathymetry": ("table", _OPTIONAL),
    "current_grids": ("table", _OPTIONAL),
}
_CURRENT_GRID_KEYS = {
    "ebb": ("str", _OPTIONAL),
    "flood": ("str", _OPTIONAL),
    "reference_station_m": ("number", _OPTIONAL),
    "variables": ("strpair", _OPTIONAL),
    "coords": ("strpair", _OPTIONAL),
}
_BATHYMETRY_KEYS = {
    "dredged_depth_m": ("number", _OPTIONAL),
    "outside_depth_m": ("number", _OPTIONAL),
    "bank_slope": ("number", _OPTIONAL),
    "grid_resolution_m": ("number", _OPTIONAL),
    "grid_margin_m": ("number", _OPTIONAL),
    "grid": ("str", _OPTIONAL),
    "variable": ("str", _OPTIONAL),
    "coords": ("strpair", _OPTIONAL),
    "notes": ("str", _OPTIONAL),
}
_GEOMETRY_KEYS = {
    "min_depth_m": ("number", _REQUIRED),
    "waypoint_spacing_m": ("number", _OPTIONAL),
    "centerline": ("polyline", _REQUIRED),
    "left_margin": ("polyline", _REQUIRED),
    "right_margin": ("polyline", _REQUIRED),
}
_FRAME_KEYS = {
    "crs": ("str", _REQUIRED),
    "origin_easting_m": ("number", _OPTIONAL),
    "origin_northing_m": ("number", _OPTIONAL),
    "origin_lat_deg": ("number", _OPTIONAL),
    "origin_lon_deg": ("number", _OPTIONAL),
}
_TIDAL_KEYS = {
    "flood_towards_deg": ("direction", _REQUIRED),
    "ebb_towards_deg": ("direction", _REQUIRED),
    "reference_station_m": ("number", _REQUIRED),
    "decay_length_m": ("number", _REQUIRED),
    "min_speed_ratio": ("number", _REQUIRED),
    "grid_resolution_m": ("number", _OPTIONAL),
    "grid_margin_m": ("number", _OPTIONAL),
}


def list_channels() -> list[str]:
    """Names of the built-in channels, sorted."""
    return sorted(p.stem.replace("_", "-") for p in DATA_DIR.glob("*.toml"))


def channel_path(name_or_path: str | os.PathLike[str]) -> Path:
    """The file behind a built-in name (``porto-sudeste`` or ``porto_sudeste``) or a ``.toml`` path."""
    text = os.fspath(name_or_path)
    if isinstance(name_or_path, os.PathLike) or text.endswith(".toml") or os.sep in text or "/" in text:
        return Path(text)  # read_toml names a missing file, a directory, ...
    path = DATA_DIR / f"{text.replace('-', '_')}.toml"
    if not path.is_file():
        raise ChannelFileError(
            f"unknown channel {text!r}; built-in channels: {', '.join(list_channels())} "
            "(or give a path to a .toml file)"
        )
    return path


def load_channel(name_or_path: str | os.PathLike[str], *, beam_m: float | None = None) -> Channel:
    """Load, validate and return a channel (built-in name or ``.toml`` path).

    With ``beam_m`` (vessel beam, m) the minimum channel width must be at least the beam.
    """
    path = channel_path(name_or_path)
    channel = channel_from_document(read_toml(path, ChannelFileError, "channel file"), path)
    check_grid_files(channel)
    if beam_m is not None:
        if not (isinstance(beam_m, (int, float)) and math.isfinite(beam_m) and beam_m > 0):
            raise NavsimError(f"beam_m must be a finite number > 0, got {beam_m!r}")
        if channel.min_width_m < beam_m:
            raise ChannelFileError(
                f"{path}: geometry.left_margin/right_margin: minimum width {channel.min_width_m:.1f} m is below the "
                f"vessel beam {beam_m:g} m"
            )
    return channel


#: the suffixes of the grid formats (the readers of ``navsim.fields.readers``) and, for NetCDF, the first bytes
#: of a classic (``CDF``) or a NetCDF-4 (HDF5) file
_NETCDF_SUFFIXES = (".nc", ".nc4", ".cdf", ".netcdf")
_NETCDF_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF\r\n\x1a\n")
#: the axis names a grid file may use when a channel file names none (``navsim.fields.readers.AUTO_COORDS``)
_AUTO_COORDS = (("x", "y"), ("lon", "lat"), ("longitude", "latitude"))


def check_grid_files(channel: Channel) -> None:
    """The ``[bathymetry] grid`` file (the depth every transit samples) exists and reads as the grid it should be:
    an NPZ with the variable and the two axes, a CSV whose header names them, a NetCDF file by its signature. A
    :class:`ChannelFileError` names the channel file, the key and the problem. (``[current_grids]`` files are
    read when a scenario of their tide needs them.)"""
    label = str(channel.path) if channel.path is not None else channel.name
    base = Path(channel.path).parent if channel.path is not None else Path.cwd()
    b = channel.bathymetry
    if b is not None and b.grid is not None:
        given = None if tuple(b.coords) == ("x", "y") else tuple(b.coords)
        _check_grid_file(base / b.grid, (b.variable,), given, f"{label}: bathymetry.grid")


def _check_grid_file(path: Path, variables: tuple[str, ...], coords: tuple[str, ...] | None, where: str) -> None:
    from channels.files import read_npz, read_text

    def fail(problem: str) -> ChannelFileError:
        return ChannelFileError(f"{where}: {path}: {problem}")

    if not path.exists():
        raise fail("no such grid file")
    if not path.is_file():
        raise fail("not a regular file")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        names: set[str] = set(read_npz(path, fail))
    elif suffix == ".csv":
        text = read_text(path, ChannelFileError, "grid file", "CSV")
        header = next((line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")), "")
        names = {h.strip() for h in header.split(",")}
    elif suffix in _NETCDF_SUFFIXES:
        try:
            with path.open("rb") as handle:
                head = handle.read(8)
        except OSError as exc:
            raise fail(f"cannot read it ({exc.strerror or type(exc).__name__})") from None
        if not head.startswith(_NETCDF_MAGIC):
            raise fail("not a NetCDF file (no CDF or HDF5 signature)")
        return  # its variables are read (through xarray) when the field is built
    else:
        raise fail(f"unknown grid format {suffix or '(no suffix)'!r}; expected .npz, .csv or "
                   f"{', '.join(_NETCDF_SUFFIXES)}")
    axes = coords or next((pair for pair in _AUTO_COORDS if set(pair) <= names), _AUTO_COORDS[0])
    missing = [n for n in (*axes, *variables) if n not in names]
    if missing:
        raise fail(f"lacks {', '.join(missing)} (found {', '.join(sorted(names)) or 'nothing'})")


def channel_from_document(document: dict[str, Any], path: Path | None = None) -> Channel:
    """Build a :class:`Channel` from a parsed TOML document (dict); ``path`` only labels messages."""
    label = str(path) if path is not None else "<document>"
    if isinstance(document, dict) and set(document) - set(_TOP_KEYS) and (hint := kind_hint(document, "channel file")):
        raise ChannelFileError(f"{label}: not a channel file (top-level keys {', '.join(sorted(document))}){hint}")
    top = _checked_table(document, _TOP_KEYS, "", label)
    geometry = _checked_table(top["geometry"], _GEOMETRY_KEYS, "geometry.", label)
    frame = None
    if "frame" in top:
        frame = Frame(**_checked_table(top["frame"], _FRAME_KEYS, "frame.", label))
    tidal = None
    if "tidal_current" in top:
        tidal = TidalCurrentParams(**_checked_table(top["tidal_current"], _TIDAL_KEYS, "tidal_current.", label))
    bathymetry = None
    if "bathymetry" in top:
        values = _checked_table(top["bathymetry"], _BATHYMETRY_KEYS, "bathymetry.", label)
        if "coords" in values:
            values["coords"] = tuple(values["coords"])
        bathymetry = Bathymetry(**values)
    current_grids = None
    if "current_grids" in top:
        values = _checked_table(top["current_grids"], _CURRENT_GRID_KEYS, "current_grids.", label)
        for key in ("variables", "coords"):
            if key in values:
                values[key] = tuple(values[key])
        current_grids = CurrentGrids(**values)
    return Channel(
        name=top["name"],
        title=top["title"],
        source=top["source"],
        provenance=top["provenance"],
        notes=top.get("notes", ""),
        centerline=geometry["centerline"],
        left_margin=geometry["left_margin"],
        right_margin=geometry["right_margin"],
        min_depth_m=geometry["min_depth_m"],
        waypoint_spacing_m=geometry.get("waypoint_spacing_m", WAYPOINT_SPACING_M),
        frame=frame,
        tidal_current=tidal,
        bathymetry=bathymetry,
        path=path,
        current_grids=current_grids,
    )


_is_number = is_number


def _float(value: int | float, name: str, label: str) -> float:
    """A TOML number as a float; an integer beyond the float range is an error (NaN/inf pass, checked later)."""
    try:
        return float(value)
    except OverflowError:
        raise ChannelFileError(f"{label}: {name}: {describe(value)} is too large for a float") from None


def _checked_table(table: object, schema: dict[str, tuple[str, bool]], prefix: str, label: str) -> dict[str, Any]:
    """``table`` with its keys checked against ``schema`` and values converted (numbers to float)."""
    where = prefix.rstrip(".") or "top level"
    if not isinstance(table, dict):
        raise ChannelFileError(f"{label}: {where}: must be a table, got {type(table).__name__}")
    unknown = sorted(set(table) - set(schema))
    if unknown:
        raise ChannelFileError(f"{label}: {prefix}{unknown[0]}: unknown key in {where} (allowed: {', '.join(schema)})")
    missing = [key for key, (_, required) in schema.items() if required and key not in table]
    if missing:
        raise ChannelFileError(f"{label}: {prefix}{missing[0]}: missing required key in {where}")
    checked: dict[str, Any] = {}
    for key, value in table.items():
        kind = schema[key][0]
        name = f"{prefix}{key}"
        if kind == "str":
            if not isinstance(value, str):
                raise ChannelFileError(f"{label}: {name}: must be a string, got {_describe(value)}")
            checked[key] = value
        elif kind == "number":
            if not _is_number(value):
                raise ChannelFileError(f"{label}: {name}: must be a number, got {_describe(value)}")
            checked[key] = _float(value, name, label)
        elif kind == "table":
            if not isinstance(value, dict):
                raise ChannelFileError(f"{label}: {name}: must be a table [{key}], got {_describe(value)}")
            checked[key] = value
        elif kind == "polyline":
            checked[key] = _checked_pairs(value, name, label, "[x, y]")
        elif kind == "strpair":
            if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, str) for v in value)):
                raise ChannelFileError(f"{label}: {name}: must be a list of two names, got {_describe(value)}")
            checked[key] = tuple(value)
        else:  # direction
            if _is_number(value):
                checked[key] = _float(value, name, label)
            else:
                checked[key] = _checked_pairs(value, name, label, "[station_m, deg]")
    return checked


def _checked_pairs(value: object, name: str, label: str, what: str) -> tuple[tuple[float, float], ...]:
    """A list of number pairs as a tuple of float tuples (values are range-checked by :class:`Channel`)."""
    if not isinstance(value, list):
        raise ChannelFileError(f"{label}: {name}: must be a list of {what} pairs, got {_describe(value)}")
    if len(value) > MAX_LINE_POINTS:  # before the per-point work
        raise ChannelFileError(f"{label}: {name}: {len(value):,} points exceed MAX_LINE_POINTS = {MAX_LINE_POINTS:,}")
    if all(type(item) is list and len(item) == 2 for item in value) and {
            type(v) for item in value for v in item} <= {int, float}:  # the common case, in C
        try:
            return tuple(map(tuple, np.array(value, dtype=np.float64).tolist()))
        except OverflowError:
            pass  # an integer beyond the float range: named below
    pairs = []
    for k, item in enumerate(value):
        if not (isinstance(item, list) and len(item) == 2 and all(_is_number(v) for v in item)):
            raise ChannelFileError(f"{label}: {name}[{k}]: must be a {what} pair of numbers, got {_describe(item)}")
        pairs.append((_float(item[0], f"{name}[{k}]", label), _float(item[1], f"{name}[{k}]", label)))
    return tuple(pairs)


_describe = describe
