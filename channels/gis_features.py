"""The features of a GIS file as WGS 84 lon/lat lines and points: GeoJSON (RFC 7946) read here, Shapefile,
GeoPackage and the other GDAL formats through pyogrio (``pip install navsim[gis]``), reprojected to lon/lat.
Every problem raises :class:`~channels.errors.ChannelFileError` naming the file and the feature.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from channels.crs import _pyproj, transformer
from channels.errors import ChannelFileError, NavsimError
from channels.files import check_regular_file, decode_utf8, describe, finite_float, is_number, read_bytes
from channels.limits import MAX_INPUT_FILE_BYTES, MAX_LINE_POINTS

__all__ = ["GEOJSON_SUFFIXES", "LineFeature", "read_features"]

#: Suffixes read as GeoJSON without pyogrio.
GEOJSON_SUFFIXES = (".geojson", ".json")


@dataclass(frozen=True)
class LineFeature:
    """One usable feature of a GIS file: ``coords`` (K, 2) WGS 84 lon/lat, deg; ``order`` for buoys."""

    index: int
    geometry_type: str
    coords: np.ndarray
    role: str | None = None
    order: float | None = None

    @property
    def label(self) -> str:
        role = f", role {self.role!r}" if self.role else ""
        return f"feature {self.index} ({self.geometry_type}{role})"



def _check_feature_count(path: Path, count: int) -> None:
    """A named error for a file of more features than MAX_LINE_POINTS (each has at least one point)."""
    if count > MAX_LINE_POINTS:
        raise ChannelFileError(f"{path}: {count:,} features, above the limit of {MAX_LINE_POINTS:,} points in one file "
                               "(MAX_LINE_POINTS)")

def read_features(path: str | os.PathLike[str]) -> tuple[list[LineFeature], dict[str, Any]]:
    """The features of a GIS file (lon/lat) and its collection-level properties (GeoJSON only, else ``{}``)."""
    path = Path(path)
    if path.suffix.lower() in GEOJSON_SUFFIXES:
        return _read_geojson(path)
    return _read_ogr(path), {}


def _read_geojson(path: Path) -> tuple[list[LineFeature], dict[str, Any]]:
    text = decode_utf8(read_bytes(path, ChannelFileError, "GeoJSON file"), path, ChannelFileError, "GeoJSON file",
                       "JSON")
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ChannelFileError(f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    except RecursionError:
        raise ChannelFileError(f"{path}: not valid JSON: nested too deeply") from None
    except ValueError as exc:  # an integer of more digits than Python converts (sys.get_int_max_str_digits)
        raise ChannelFileError(f"{path}: not valid JSON ({' '.join(str(exc).split())[:120]})") from None
    if not isinstance(document, dict) or document.get("type") != "FeatureCollection":
        found = document.get("type") if isinstance(document, dict) else type(document).__name__
        raise ChannelFileError(f"{path}: not a GeoJSON FeatureCollection (type {found!r}); RFC 7946 sec. 3.3")
    crs_member = document.get("crs")
    if crs_member is not None:
        name = json.dumps(crs_member)
        if not any(tag in name for tag in ("CRS84", "4326")):
            raise ChannelFileError(
                f"{path}: crs: names {name[:80]}; RFC 7946 GeoJSON is WGS 84 longitude/latitude only: reproject it "
                "to EPSG:4326 first (e.g. ogr2ogr -t_srs EPSG:4326 out.geojson in.geojson)")
    properties = document.get("properties") if isinstance(document.get("properties"), dict) else {}
    coordinates_note = str(properties.get("coordinates", ""))
    if coordinates_note.startswith("local metres") or properties.get("units") == "m":
        raise ChannelFileError(
            f"{path}: written in local metres ({coordinates_note or 'units m'}), not longitude/latitude; export "
            "the channel with `navsim channels show NAME --geojson FILE` (needs a [frame]) to re-import it")
    features = document.get("features")
    if not isinstance(features, list):
        raise ChannelFileError(f"{path}: features: must be a list of GeoJSON Features, got {describe(features)}")
    _check_feature_count(path, len(features))
    out = []
    total = 0
    for k, feature in enumerate(features):
        if not isinstance(feature, dict) or feature.get("type") != "Feature":
            raise ChannelFileError(f"{path}: feature {k}: not a GeoJSON Feature ({describe(feature)})")
        props = feature.get("properties") or {}
        if not isinstance(props, dict):
            raise ChannelFileError(f"{path}: feature {k}: properties must be an object or null")
        geometry = feature.get("geometry")
        if not isinstance(geometry, dict):
            raise ChannelFileError(f"{path}: feature {k}: has no geometry (LineString or Point expected)")
        kind = geometry.get("type")
        raw = geometry.get("coordinates")
        if kind == "MultiLineString" and isinstance(raw, list) and len(raw) == 1:
            kind, raw = "LineString", raw[0]
        if kind == "LineString":
            total += len(raw) if isinstance(raw, list) else 0
            _check_points(len(raw) if isinstance(raw, list) else 0, total, path, k)
            coords = _positions(raw, path, k)
        elif kind == "Point":
            total += 1
            _check_points(1, total, path, k)
            coords = _positions([raw], path, k)
        else:
            parts = f" with {len(raw)} parts" if kind == "MultiLineString" and isinstance(raw, list) else ""
            raise ChannelFileError(f"{path}: feature {k}: geometry type {kind!r}{parts} is not usable; a channel "
                                   "is made of LineStrings (margins, centerline) and Points (buoys)")
        out.append(_feature(path, k, str(kind), coords, props))
    return out, properties


def _check_points(line_points: int, total: int, path: Path, k: int) -> None:
    """Refuse a feature of more than MAX_LINE_POINTS positions, or a file of more than that many in all, before
    its positions are converted."""
    if line_points > MAX_LINE_POINTS:
        raise ChannelFileError(f"{path}: feature {k}: {line_points:,} positions, above the limit of "
                               f"{MAX_LINE_POINTS:,} points per line (MAX_LINE_POINTS); simplify the line first")
    if total > MAX_LINE_POINTS:
        raise ChannelFileError(f"{path}: feature {k}: more than {MAX_LINE_POINTS:,} positions in the file "
                               "(MAX_LINE_POINTS); simplify the lines first")


def _positions(raw: object, path: Path, k: int) -> np.ndarray:
    """RFC 7946 positions ``[lon, lat(, alt)]`` as a (K, 2) float array, range-checked."""
    if not isinstance(raw, list) or not raw:
        raise ChannelFileError(f"{path}: feature {k}: coordinates must be a non-empty list of positions")
    pairs = []
    for j, position in enumerate(raw):
        if not (isinstance(position, list) and len(position) in (2, 3) and all(is_number(v) for v in position)):
            raise ChannelFileError(f"{path}: feature {k}: position {j} must be [longitude, latitude] numbers, got "
                                   f"{describe(position)}")
        lon, lat = finite_float(position[0]), finite_float(position[1])
        if lon is None or lat is None:  # NaN, inf, or an integer too large for a float (400 digits)
            raise ChannelFileError(f"{path}: feature {k}: position {j} is not a pair of finite numbers: "
                                   f"{describe(position)}")
        pairs.append((lon, lat))
    return _checked_lonlat(np.array(pairs), f"{path}: feature {k}")


def _checked_lonlat(coords: np.ndarray, where: str) -> np.ndarray:
    for j, (lon, lat) in enumerate(coords):
        if not (math.isfinite(lon) and math.isfinite(lat)):
            raise ChannelFileError(f"{where}: position {j} is not finite: [{lon}, {lat}]")
        if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
            hint = (" (these look like projected metres: RFC 7946 positions are [longitude, latitude] in WGS 84)"
                    if max(abs(lon), abs(lat)) > 360.0 else " (RFC 7946 positions are [longitude, latitude])")
            raise ChannelFileError(f"{where}: position {j} [{lon:g}, {lat:g}] is outside longitude [-180, 180], "
                                   f"latitude [-90, 90]{hint}")
    return coords


def _feature(path: Path, k: int, kind: str, coords: np.ndarray, props: dict[str, Any]) -> LineFeature:
    role = props.get("role", props.get("kind"))  # "kind": what navsim's export wrote before "role"
    if role is not None and not isinstance(role, str):
        raise ChannelFileError(f"{path}: feature {k}: role must be a string, got {describe(role)}")
    order = props.get("order", props.get("index"))
    if order is not None and not (is_number(order) and math.isfinite(order)):
        raise ChannelFileError(f"{path}: feature {k}: order must be a number, got {describe(order)}")
    return LineFeature(k, kind, coords, role, None if order is None else float(order))


def _read_ogr(path: Path) -> list[LineFeature]:
    """A Shapefile, GeoPackage, ... layer through pyogrio (the first layer), reprojected to WGS 84 lon/lat."""
    try:
        import pyogrio
    except ImportError:
        raise NavsimError(f"{path}: reading {path.suffix or 'this'} files needs pyogrio: pip install navsim[gis] "
                          f"(GeoJSON, {', '.join(GEOJSON_SUFFIXES)}, needs nothing more)") from None
    import shapely

    if not path.exists():
        raise ChannelFileError(f"{path}: no such GIS file")
    check_regular_file(path, ChannelFileError, "GIS file", MAX_INPUT_FILE_BYTES)
    try:
        meta, _, wkb, field_data = pyogrio.raw.read(path)
    except Exception as exc:  # noqa: BLE001 - GDAL raises many kinds; each becomes one line naming the file
        raise ChannelFileError(f"{path}: not readable by pyogrio/GDAL ({' '.join(str(exc).split())[:120]})") from None
    if not meta.get("crs"):
        raise ChannelFileError(f"{path}: the layer has no coordinate reference system (a Shapefile needs its .prj)")
    pyproj = _pyproj()
    try:
        layer_crs = pyproj.CRS.from_user_input(meta["crs"])
    except pyproj.exceptions.CRSError as exc:
        raise ChannelFileError(f"{path}: the layer's CRS is not one pyproj knows ({' '.join(str(exc).split())[:120]})"
                               ) from None
    to_lonlat = transformer(layer_crs, "EPSG:4326", str(path), "the layer's CRS", str(meta["crs"]))
    names = list(meta.get("fields", []))
    _check_feature_count(path, len(wkb))
    out = []
    total = 0
    for k, blob in enumerate(wkb):
        geometry = shapely.from_wkb(blob) if blob is not None else None
        if geometry is not None:
            count = int(shapely.get_num_coordinates(geometry))
            total += count
            _check_points(count, total, path, k)
        if geometry is None:
            raise ChannelFileError(f"{path}: feature {k}: has no geometry (LineString or Point expected)")
        kind = geometry.geom_type
        if kind == "MultiLineString" and len(geometry.geoms) == 1:
            geometry, kind = geometry.geoms[0], "LineString"
        if kind not in ("LineString", "Point"):
            raise ChannelFileError(f"{path}: feature {k}: geometry type {kind!r} is not usable; a channel is made "
                                   "of LineStrings (margins, centerline) and Points (buoys)")
        xy = shapely.get_coordinates(geometry)
        lon, lat = to_lonlat.transform(xy[:, 0], xy[:, 1])
        coords = _checked_lonlat(np.column_stack([lon, lat]), f"{path}: feature {k}")
        props = {}
        for name, column in zip(names, field_data, strict=False):
            value = column[k]
            props[name] = value.item() if hasattr(value, "item") else value
        if props.get("role") == "":
            props["role"] = None
        out.append(_feature(path, k, kind, coords, props))
    return out
