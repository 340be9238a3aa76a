"""Channels from GIS files: GeoJSON (RFC 7946) and, through ``pip install navsim[gis]`` (pyogrio), Shapefile,
GeoPackage and the other formats GDAL reads (the reading is in :mod:`channels.gis_features`); the mapping between a
channel's local frame and WGS 84. The GeoJSON export is :mod:`channels.geojson`.

Input coordinates are WGS 84 longitude/latitude (RFC 7946 sec. 4: GeoJSON has no other CRS; a Shapefile or
GeoPackage layer in another CRS is reprojected to lon/lat first). They are projected with pyproj onto a
projected CRS in metres (``crs=``, else the CRS a navsim export names, else the UTM zone of the data's centroid)
and translated to an origin (``origin=``, else the export's origin, else the entrance: the first centerline
point, or the midpoint of the margins' first points), rounded to whole metres. The ``[frame]`` table written
records that CRS and origin, so ``local = projected - origin`` is reversible (``local_to_lonlat``).

Which feature is which (``channels/README.md``, "Import from GIS"): a ``role`` property ``left_margin``,
``right_margin`` or ``centerline`` on LineStrings, or on Points with an ``order`` (or ``index``) property
(buoys, joined in ascending order); Points with role ``waypoint`` (navsim's export) are ignored. Without any
``role``: exactly two LineStrings, taken as the margins (see :func:`classify`). A missing centerline is derived
from the margins (:func:`derive_centerline`). Every problem raises :class:`~channels.errors.ChannelFileError`
naming the file, the feature and the problem.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from channels.crs import projected_crs, transformer
from channels.errors import ChannelFileError
from channels.files import is_number
from channels.gis_features import LineFeature, read_features
from channels.limits import MAX_LINE_POINTS

__all__ = ["ROLES", "ImportedChannel", "classify", "derive_centerline", "frame_projection", "import_channel",
           "lonlat_to_local", "local_to_lonlat", "utm_crs"]

#: Roles a feature's ``role`` property may take (the channel file's polylines).
ROLES = ("left_margin", "right_margin", "centerline")
#: Roles that are recognised and skipped (derived data in navsim's own export).
IGNORED_ROLES = ("waypoint",)
#: Spacing of the derived centerline's points, m (as the built-in files' arcs).
DERIVED_STEP_M = 25.0


@dataclass
class ImportedChannel:
    """The result of :func:`import_channel`: the channel file text, the validated channel and what was chosen."""

    text: str
    channel: Any  # channels.model.Channel (imported lazily)
    crs: str
    crs_reason: str
    derived_centerline: bool
    defaults: list[str] = field(default_factory=list)


# ------------------------------------------------------------------ CRS and frame
def utm_crs(lon_deg: float, lat_deg: float) -> str:
    """The WGS 84 / UTM zone of a point: ``EPSG:326ZZ`` north of the equator, ``EPSG:327ZZ`` south (the regular
    6-degree zones; the Norway/Svalbard exceptions are not applied)."""
    zone = min(int(math.floor((lon_deg + 180.0) / 6.0)) + 1, 60)
    return f"EPSG:{32600 + zone if lat_deg >= 0 else 32700 + zone}"


def frame_projection(frame: Any, label: str) -> tuple[Any, float, float]:
    """(pyproj CRS, origin easting, origin northing) of a channel's ``[frame]``; a missing frame or origin is a
    ChannelFileError that says what to add."""
    if frame is None:
        raise ChannelFileError(f"{label}: frame: the channel has no [frame] table (crs and origin_easting_m/"
                               "origin_northing_m), so its local metres cannot be placed on the Earth")
    if frame.origin_easting_m is None or frame.origin_northing_m is None:
        raise ChannelFileError(f"{label}: frame: needs origin_easting_m/origin_northing_m to place the local frame")
    return projected_crs(frame.crs, label, "frame.crs"), float(frame.origin_easting_m), float(frame.origin_northing_m)


def local_to_lonlat(frame: Any, xy: np.ndarray, label: str) -> np.ndarray:
    """Local-frame points (..., 2) (x east, y north, m) as WGS 84 (lon, lat) in deg, through ``frame``."""
    crs, e0, n0 = frame_projection(frame, label)
    to_lonlat = transformer(crs, "EPSG:4326", label, "frame.crs", frame.crs)
    pts = np.asarray(xy, dtype=np.float64)
    lon, lat = to_lonlat.transform(pts[..., 0] + e0, pts[..., 1] + n0)
    return np.stack([np.asarray(lon), np.asarray(lat)], axis=-1)


def lonlat_to_local(frame: Any, lonlat: np.ndarray, label: str) -> np.ndarray:
    """WGS 84 (lon, lat) points (..., 2), deg, in the local frame of ``frame`` (x east, y north, m)."""
    crs, e0, n0 = frame_projection(frame, label)
    to_crs = transformer("EPSG:4326", crs, label, "frame.crs", frame.crs)
    pts = np.asarray(lonlat, dtype=np.float64)
    e, n = to_crs.transform(pts[..., 0], pts[..., 1])
    return np.stack([np.asarray(e) - e0, np.asarray(n) - n0], axis=-1)


# ------------------------------------------------------------------ classification
def classify(features: list[LineFeature], path: Path, project: Any) -> dict[str, np.ndarray]:
    """The polylines (projected, m) by role from ``features``; ``project(lonlat) -> (K, 2) metres``.

    With roles: LineStrings give a polyline each; Points of one role are buoys joined in ascending ``order``;
    ``waypoint`` Points are skipped; a role given twice, an unknown role or a feature without a role among
    features with roles is an error. Without any role (the fallback): exactly two LineStrings, the margins; the
    first one's first vertex is the entrance, the second is reversed if its end lies nearer to that entrance
    than its start, and the one to port looking towards the end (left + reversed right ordered clockwise) is
    the left margin.
    """
    usable = [f for f in features if f.role not in IGNORED_ROLES]
    if not usable:
        raise ChannelFileError(f"{path}: no LineString features (found {len(features)} feature(s)); a channel "
                               "needs its two margins")
    with_role = [f for f in usable if f.role is not None]
    if not with_role:
        return _fallback(usable, path, project)
    lines: dict[str, np.ndarray] = {}
    sources: dict[str, str] = {}
    buoys: dict[str, list[LineFeature]] = {}
    for f in usable:
        if f.role is None:
            raise ChannelFileError(f"{path}: {f.label}: has no 'role' property while others do; give every feature "
                                   f"a role ({', '.join(ROLES)}) or none")
        if f.role not in ROLES:
            raise ChannelFileError(f"{path}: {f.label}: unknown role {f.role!r}; known: {', '.join(ROLES)} "
                                   f"(and {', '.join(IGNORED_ROLES)} points, ignored)")
        if f.geometry_type == "Point":
            if f.order is None:
                raise ChannelFileError(f"{path}: {f.label}: a buoy needs an 'order' property (its place along "
                                       "the margin, from the entrance)")
            if f.role in lines:
                raise ChannelFileError(f"{path}: duplicate role {f.role!r}: {sources[f.role]} and {f.label}")
            buoys.setdefault(f.role, []).append(f)
            sources.setdefault(f.role, f.label)
            continue
        if f.role in lines or f.role in buoys:
            raise ChannelFileError(f"{path}: duplicate role {f.role!r}: {sources[f.role]} and {f.label}")
        lines[f.role] = project(f.coords)
        sources[f.role] = f.label
    for role, points in buoys.items():
        points = sorted(points, key=lambda p: p.order)
        for a, b in zip(points, points[1:], strict=False):
            if a.order == b.order:
                raise ChannelFileError(f"{path}: {role} buoys: {a.label} and {b.label} have the same order "
                                       f"{a.order:g}")
        if len(points) < 2:
            raise ChannelFileError(f"{path}: {role}: one buoy ({points[0].label}); a margin needs at least two")
        lines[role] = project(np.vstack([p.coords for p in points]))
    for role in ("left_margin", "right_margin"):
        if role not in lines:
            found = ", ".join(sources[r] for r in sorted(lines)) or "nothing"
            raise ChannelFileError(f"{path}: no {role} feature (found {found}); both margins are needed")
    return lines


def _fallback(features: list[LineFeature], path: Path, project: Any) -> dict[str, np.ndarray]:
    line_features = [f for f in features if f.geometry_type == "LineString"]
    points = [f for f in features if f.geometry_type == "Point"]
    if points or len(line_features) != 2:
        raise ChannelFileError(
            f"{path}: no 'role' property on any feature and {len(line_features)} LineString(s), {len(points)} "
            f"Point(s): without roles the file must hold exactly two LineStrings (the margins); otherwise give each "
            f"feature a role ({', '.join(ROLES)})")
    from shapely.geometry import Polygon

    a, b = project(line_features[0].coords), project(line_features[1].coords)
    if np.hypot(*(b[-1] - a[0])) < np.hypot(*(b[0] - a[0])):
        b = b[::-1]
    ring = Polygon(np.vstack([a, b[::-1]]))
    left, right = (b, a) if ring.exterior.is_ccw else (a, b)
    return {"left_margin": left, "right_margin": right}


def derive_centerline(left: np.ndarray, right: np.ndarray, step_m: float = DERIVED_STEP_M,
                      iterations: int = 3) -> np.ndarray:
    """A centerline from the margins (K, 2 each, m), about every ``step_m`` along the longer margin (and with at
    least as many points as either has): first the midpoints of the two margins resampled at the same fractions
    of their lengths, then ``iterations`` times each point replaced by the midpoint of its nearest points on the
    two margins, which moves it onto the line equidistant from both (in a bend the inner margin is shorter, so
    equal fractions alone drift towards the outer one)."""
    import shapely

    def resample(line: np.ndarray, fractions: np.ndarray) -> np.ndarray:
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
        t = fractions * s[-1]
        return np.column_stack([np.interp(t, s, line[:, 0]), np.interp(t, s, line[:, 1])])

    longest = max(float(np.sum(np.hypot(*np.diff(m, axis=0).T))) for m in (left, right))
    n = max(len(left), len(right), int(math.ceil(longest / step_m)) + 1)
    if n > MAX_LINE_POINTS:
        raise ChannelFileError(f"the centerline derived from the margins (every {step_m:g} m along {longest:,.0f} m) "
                               f"would have {n:,} points, above the limit of {MAX_LINE_POINTS:,} (MAX_LINE_POINTS); "
                               "give a centerline feature")
    fractions = np.linspace(0.0, 1.0, n)
    center = 0.5 * (resample(left, fractions) + resample(right, fractions))
    lines = [shapely.LineString(left), shapely.LineString(right)]
    for _ in range(iterations):
        points = shapely.points(center[1:-1])
        nearest = [shapely.get_coordinates(shapely.line_interpolate_point(line, shapely.line_locate_point(
            line, points))) for line in lines]
        center[1:-1] = 0.5 * (nearest[0] + nearest[1])
    keep = np.concatenate([[True], np.any(np.abs(np.diff(np.round(center, 3), axis=0)) > 0, axis=1)])
    return center[keep]


# ------------------------------------------------------------------ import
def _origin_text(text: str) -> tuple[float, float]:
    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        raise ChannelFileError(f"--origin: expected LAT,LON in degrees (e.g. -22.9986,-43.9672), got {text!r}"
                               ) from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise ChannelFileError(f"--origin: latitude {lat:g} / longitude {lon:g} out of range (LAT,LON order)")
    return lat, lon


def import_channel(path: str | os.PathLike[str], *, crs: str | None = None, origin: str | None = None,
                   name: str | None = None, depth_m: float | None = None, provenance: str | None = None,
                   waypoint_spacing_m: float | None = None, out_label: str | None = None) -> ImportedChannel:
    """A channel file (text and validated :class:`~channels.model.Channel`) from a GIS file (module docstring).

    ``crs``: the projected CRS of the local frame (default: the CRS a navsim export names, else the UTM zone of
    the data's centroid). ``origin``: ``"LAT,LON"`` of local (0, 0) (default: the export's origin, else the
    entrance), rounded to whole metres in that CRS. ``depth_m``: ``geometry.min_depth_m`` (default: the file's
    ``min_depth_m`` property; one of them is required). ``out_label`` names the file in validation messages.
    """
    import tomllib

    from channels.build_data import channel_toml
    from channels.loader import channel_from_document
    from channels.model import PROVENANCES, WAYPOINT_SPACING_M

    path = Path(path)
    features, props = read_features(path)
    all_lonlat = np.vstack([f.coords for f in features]) if features else np.zeros((0, 2))
    if not features:
        raise ChannelFileError(f"{path}: no features; a channel needs its two margins (LineStrings or buoy Points)")
    origin_props = props.get("origin") if isinstance(props.get("origin"), dict) else {}
    if crs is not None:
        crs_text, crs_reason = crs, "given with --crs"
    elif isinstance(props.get("crs"), str):
        crs_text, crs_reason = props["crs"], "the crs property of the file, a navsim export"
    else:
        lon_c, lat_c = (float(v) for v in all_lonlat.mean(axis=0))
        crs_text = utm_crs(lon_c, lat_c)
        crs_reason = f"UTM zone of the data's centroid ({lat_c:.4f}, {lon_c:.4f})"
    key = "--crs" if crs is not None else "crs"
    target = projected_crs(crs_text, str(path), key)
    to_crs = transformer("EPSG:4326", target, str(path), key, crs_text)
    to_lonlat = transformer(target, "EPSG:4326", str(path), key, crs_text)

    def project(lonlat: np.ndarray) -> np.ndarray:
        e, n = to_crs.transform(lonlat[:, 0], lonlat[:, 1])
        xy = np.column_stack([e, n])
        if not np.all(np.isfinite(xy)):
            raise ChannelFileError(f"{path}: some positions cannot be projected onto {crs_text} (outside its area)")
        return xy

    lines = classify(features, path, project)
    derived = "centerline" not in lines
    if derived:
        try:
            lines["centerline"] = derive_centerline(lines["left_margin"], lines["right_margin"])
        except ChannelFileError as exc:
            raise ChannelFileError(f"{path}: {exc}") from None
    if origin is not None:
        lat0, lon0 = _origin_text(origin)
        e0, n0 = (float(v) for v in project(np.array([[lon0, lat0]]))[0])
        origin_reason = "given with --origin, rounded to whole metres"
    elif crs is None and is_number(origin_props.get("easting_m")) and is_number(origin_props.get("northing_m")):
        e0, n0 = float(origin_props["easting_m"]), float(origin_props["northing_m"])
        origin_reason = "the origin property of the file, a navsim export"
    else:
        e0, n0 = (float(v) for v in lines["centerline"][0])
        origin_reason = "the entrance (first centerline point), rounded to whole metres"
    e0, n0 = float(round(e0)), float(round(n0))
    lon_o, lat_o = to_lonlat.transform(e0, n0)

    defaults: list[str] = []
    stem = path.stem.lower().replace("_", "-").replace(" ", "-")
    channel_name = name or (props.get("name") if isinstance(props.get("name"), str) else None) or stem
    if depth_m is None:
        if not (is_number(props.get("min_depth_m")) and math.isfinite(props["min_depth_m"])):
            raise ChannelFileError(f"{path}: no depth: give --depth-m (the channel's minimum depth, m below chart "
                                   "datum); the file has no min_depth_m property")
        depth_m = float(props["min_depth_m"])
    if provenance is None:
        provenance = props.get("provenance") if props.get("provenance") in PROVENANCES else None
        if provenance is None:
            provenance = "approximate"
            defaults.append('provenance = "approximate" (default; --provenance chart for charted data)')
    if waypoint_spacing_m is None:
        given = props.get("waypoint_spacing_m")
        waypoint_spacing_m = float(given) if is_number(given) and given > 0 else WAYPOINT_SPACING_M
        if not is_number(given):
            defaults.append(f"waypoint_spacing_m = {WAYPOINT_SPACING_M:g} (default, paper sec. IV-C)")
    if derived:
        defaults.append("centerline derived from the margins (the line midway between them, every 25 m)")
    title = props.get("title") if isinstance(props.get("title"), str) else f"{channel_name} (imported from {path.name})"
    source = props.get("source") if isinstance(props.get("source"), str) else f"GIS file {path.name}"
    notes = (f"Imported by `navsim channels import` from {path.name}.\nCRS {crs_text}: {crs_reason}.\n"
             f"Origin: {origin_reason}.\n" + "".join(f"Default: {d}.\n" for d in defaults))
    header = ("# Imported by `navsim channels import` (channels/gis.py) from " + path.name + ".\n"
              "# Frame: x east, y north, metres = the [frame] CRS's easting/northing minus the origin.")
    frame = {"crs": crs_text, "origin_easting_m": e0, "origin_northing_m": n0,
             "origin_lat_deg": round(float(lat_o), 7), "origin_lon_deg": round(float(lon_o), 7)}
    origin_xy = np.array([e0, n0])
    text = channel_toml(
        {"name": channel_name, "title": title, "source": source, "provenance": provenance, "notes": notes},
        min_depth_m=float(depth_m), waypoint_spacing_m=float(waypoint_spacing_m),
        centerline=lines["centerline"] - origin_xy, left_margin=lines["left_margin"] - origin_xy,
        right_margin=lines["right_margin"] - origin_xy, header=header, frame=frame)
    label = Path(f"{path} (imported as {out_label})") if out_label else path
    channel = channel_from_document(tomllib.loads(text), label)
    return ImportedChannel(text, channel, crs_text, crs_reason, derived, defaults)
