"""Generator of the built-in channel files in ``channels/data``.

The committed TOML files are the source of truth; this script records how they were made and can
rebuild them (``python -m channels.build_data``, add ``--check`` to compare without writing).

Each channel is described by its points of intersection (PI, the corners of the straight legs) and a
radius per interior PI. The centerline is the straight legs joined by circular arcs tangent to both
legs, the arcs sampled every ``arc_step_m`` at most; the margins are the exact offsets of that curve by
half the width (straight lines and concentric arcs), sampled at the same vertices.

Frame: x east, y north, metres; headings nautical (clockwise from north).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from channels.geometry import wrap_angle
from channels.model import WAYPOINT_SPACING_M

DATA_DIR = Path(__file__).resolve().parent / "data"

#: Maximum arc length between two centerline vertices on a bend, m.
ARC_STEP_M = 25.0


@dataclass(frozen=True)
class RouteSpec:
    """Everything needed to write one channel file."""

    file_stem: str
    name: str
    title: str
    source: str
    provenance: str
    notes: str
    pis: Sequence[tuple[float, float]]
    radii_m: Sequence[float]
    width_m: float
    min_depth_m: float
    waypoint_spacing_m: float = WAYPOINT_SPACING_M
    header: str = ""
    frame: dict[str, object] | None = None
    tidal_current: dict[str, object] | None = None
    bathymetry: dict[str, object] | None = None


def _unit_left_normal(heading_rad: float) -> np.ndarray:
    """Unit vector to port of a nautical heading, (east, north)."""
    return np.array([-math.cos(heading_rad), math.sin(heading_rad)])


def _heading(a: np.ndarray, b: np.ndarray) -> float:
    """Nautical heading from a to b, rad in [0, 2 pi)."""
    return math.atan2(b[0] - a[0], b[1] - a[1]) % (2.0 * math.pi)


def route_centerline(
    pis: Sequence[tuple[float, float]], radii_m: Sequence[float], arc_step_m: float = ARC_STEP_M
) -> tuple[np.ndarray, np.ndarray]:
    """Centerline vertices (K, 2) and their nautical headings (K,) in rad for legs joined by tangent arcs.

    ``radii_m[j]`` is the arc radius at the interior PI ``j + 1``. Raises ``ValueError`` when two
    tangent lengths overlap on a leg.
    """
    points = [np.asarray(p, dtype=np.float64) for p in pis]
    if len(radii_m) != len(points) - 2:
        raise ValueError(f"need one radius per interior PI: {len(points) - 2}, got {len(radii_m)}")
    leg_headings = [_heading(points[i], points[i + 1]) for i in range(len(points) - 1)]
    leg_lengths = [float(np.hypot(*(points[i + 1] - points[i]))) for i in range(len(points) - 1)]
    vertices: list[np.ndarray] = [points[0]]
    headings: list[float] = [leg_headings[0]]
    used = [0.0] * len(leg_lengths)
    for j, radius in enumerate(radii_m):
        pi, h_in, h_out = points[j + 1], leg_headings[j], leg_headings[j + 1]
        deflection = float(wrap_angle(h_out - h_in))
        tangent = radius * math.tan(abs(deflection) / 2.0)
        used[j] += tangent
        used[j + 1] += tangent
        if used[j] > leg_lengths[j] + 1e-9:
            raise ValueError(f"bend at PI{j + 1}: tangents overlap on leg {j + 1}")
        u_in = np.array([math.sin(h_in), math.cos(h_in)])
        tc = pi - u_in * tangent
        side = 1.0 if deflection > 0 else -1.0  # starboard turn: centre to starboard
        centre = tc - side * radius * _unit_left_normal(h_in)
        n_steps = max(1, math.ceil(radius * abs(deflection) / arc_step_m))
        for k in range(n_steps + 1):
            h = h_in + deflection * k / n_steps
            vertices.append(centre + side * radius * _unit_left_normal(h))
            headings.append(h % (2.0 * math.pi))
    if used[-1] > leg_lengths[-1] + 1e-9:
        raise ValueError("last bend: tangent longer than the last leg")
    vertices.append(points[-1])
    headings.append(leg_headings[-1])
    return np.array(vertices), np.array(headings)


def route_margins(vertices: np.ndarray, headings_rad: np.ndarray, width_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Left (port) and right (starboard) margins offset by width/2 along the vertex normals, (K, 2) each."""
    normals = np.stack([-np.cos(headings_rad), np.sin(headings_rad)], axis=1)
    half = width_m / 2.0
    return vertices + half * normals, vertices - half * normals


def _toml_string(text: str) -> str:
    if "\n" in text:
        return '"""\n' + text.replace("\\", "\\\\").replace('"""', '\\"""') + '"""'
    return json.dumps(text, ensure_ascii=False)  # a basic string: quotes, backslashes and control characters escaped


def toml_value(value: object) -> str:
    """A TOML value (string, bool, number or list of them) as text."""
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _polyline_toml(key: str, points: np.ndarray) -> str:
    rows = ",\n".join(f"  [{x:.3f}, {y:.3f}]" for x, y in points)
    return f"{key} = [\n{rows},\n]\n"


def render(spec: RouteSpec, arc_step_m: float = ARC_STEP_M) -> str:
    """The TOML text of one channel file."""
    vertices, headings = route_centerline(spec.pis, spec.radii_m, arc_step_m)
    left, right = route_margins(vertices, headings, spec.width_m)
    metadata = {key: getattr(spec, key) for key in ("name", "title", "source", "provenance", "notes")}
    return channel_toml(metadata, min_depth_m=spec.min_depth_m, waypoint_spacing_m=spec.waypoint_spacing_m,
                        centerline=vertices, left_margin=left, right_margin=right, header=spec.header,
                        frame=spec.frame, tidal_current=spec.tidal_current, bathymetry=spec.bathymetry)


def channel_toml(metadata: dict[str, str], *, min_depth_m: float, waypoint_spacing_m: float,
                 centerline: np.ndarray, left_margin: np.ndarray, right_margin: np.ndarray, header: str = "",
                 frame: dict[str, object] | None = None, tidal_current: dict[str, object] | None = None,
                 bathymetry: dict[str, object] | None = None) -> str:
    """The TOML text of a channel file (format: ``channels/README.md``): ``header`` comment lines, the top-level
    ``metadata`` keys in order, the optional tables, then ``[geometry]`` with the polylines (local frame, m,
    written to the millimetre)."""
    lines = [header.rstrip() + "\n\n" if header else ""]
    for key, value in metadata.items():
        lines.append(f"{key} = {toml_value(value)}\n")
    for table, values in (("frame", frame), ("tidal_current", tidal_current), ("bathymetry", bathymetry)):
        if values is not None:
            lines.append(f"\n[{table}]\n")
            lines.extend(f"{k} = {toml_value(v)}\n" for k, v in values.items())
    lines.append("\n[geometry]\n")
    lines.append(f"min_depth_m = {min_depth_m!r}\n")
    lines.append(f"waypoint_spacing_m = {waypoint_spacing_m!r}\n")
    lines.append(_polyline_toml("centerline", centerline))
    lines.append(_polyline_toml("left_margin", left_margin))
    lines.append(_polyline_toml("right_margin", right_margin))
    return "".join(lines)


_GENERATED = (
    "# Generated by `python -m channels.build_data` (channels/build_data.py): straight legs between the PIs\n"
    "# joined by circular arcs tangent to both legs, arcs sampled every <= 25 m; margins are the exact offsets\n"
    "# of that curve by half the width. Edit this file by hand if you like: it, not the script, is the source.\n"
    "# Frame: x east, y north, metres; margins ordered from the entrance to the end, left = port side."
)

PORTO_SUDESTE = RouteSpec(
    file_stem="porto_sudeste",
    name="porto-sudeste",
    title="Porto Sudeste access channel, Sepetiba Bay (approximate reconstruction)",
    source=(
        "Reconstructed from the published description in the navsim reference paper, sec. IV-A (legs 058/085/030 deg, "
        "~16 km, min width 206 m, min depth 19 m, bend R = 1600 m) and our own fit to the GSHHG land mask "
        "(Wessel & Smith 1996, J. Geophys. Res. 101(B4):8741-8743); not chart data"
    ),
    provenance="approximate",
    notes=(
        "APPROXIMATE RECONSTRUCTION from the paper's published description, NOT chart data, NOT FOR NAVIGATION.\n"
        "PI0 (0, 0) entrance NW of Jaguanum; PI1 (4876.3, 3047.0), bend 1 058->085 deg, R = 1600 m (assumed);\n"
        "PI2 (11600.6, 3635.3), main curve 085->030 deg, R = 1600 m (paper); PI3 (13350.6, 6666.4) end, off the\n"
        "berth area. PI-PI legs 5750/6750/3500 m (assumed split); curvilinear length 15 856 m. Width 206 m\n"
        "centred on every straight and arc (no bend widening). Depth 19 m CD (20 m is the post-2022 variant).\n"
        "Tidal pattern (our synthetic spec for the paper's sec. IV-B): flood sets ~075 deg, ebb ~255 deg, turning\n"
        "a few degrees with the bay along the channel; peak speed at the main-curve apex (station 12 420 m).\n"
    ),
    header=(
        "# Porto Sudeste access channel: APPROXIMATE RECONSTRUCTION, not chart data, not for navigation.\n" + _GENERATED
    ),
    pis=((0.0, 0.0), (4876.3, 3047.0), (11600.6, 3635.3), (13350.6, 6666.4)),
    radii_m=(1600.0, 1600.0),
    width_m=206.0,
    min_depth_m=19.0,
    frame={
        "crs": "EPSG:32723",
        "origin_easting_m": 605845.0,
        "origin_northing_m": 7456261.0,
        "origin_lat_deg": -22.99861,
        "origin_lon_deg": -43.96723,
    },
    bathymetry={
        "dredged_depth_m": 19.0,
        "outside_depth_m": 11.0,
        "bank_slope": 5.0,
        "grid_resolution_m": 25.0,
        "grid_margin_m": 1000.0,
        "notes": ("Dredged 19 m CD between the margins (paper IV-A). ASSUMED, not chart data: 11 m CD of natural "
                  "depth outside the trench (Sepetiba Bay, 10-12 m) and 1:5 side slopes."),
    },
    tidal_current={
        "flood_towards_deg": [[0.0, 70.0], [12420.0, 75.0], [15800.0, 80.0]],
        "ebb_towards_deg": [[0.0, 250.0], [12420.0, 255.0], [15800.0, 260.0]],
        "reference_station_m": 12420.0,
        "decay_length_m": 2500.0,
        "min_speed_ratio": 0.4,
        "grid_resolution_m": 50.0,
        "grid_margin_m": 1000.0,
    },
)

STRAIGHT = RouteSpec(
    file_stem="straight",
    name="straight",
    title="Straight test channel, 5 km towards 045 deg",
    source="Synthetic test geometry (navsim)",
    provenance="synthetic",
    notes="A 5 000 m straight channel heading 045 deg, 206 m wide (the Porto Sudeste width), 19 m deep.\n",
    header="# Straight synthetic test channel.\n" + _GENERATED,
    pis=((0.0, 0.0), (5000.0 * math.sin(math.radians(45.0)), 5000.0 * math.cos(math.radians(45.0)))),
    radii_m=(),
    width_m=206.0,
    min_depth_m=19.0,
)

S_CURVE = RouteSpec(
    file_stem="s_curve",
    name="s-curve",
    title="S-curve test channel: two opposite 90 deg turns, R = 1600 m",
    source="Synthetic test geometry after the paper's Fig. 4 experiment (navsim)",
    provenance="synthetic",
    notes=(
        "Straight 1950 m north, 90 deg turn to starboard (R = 1600 m, arc 2513.3 m), straight 1300 m east,\n"
        "90 deg turn to port (R = 1600 m), straight 1950 m north. Total 10 226.5 m; width 250 m; depth 19 m.\n"
        "PIs (0, 0), (0, 3550), (4500, 3550), (4500, 7100).\n"
    ),
    header="# S-curve synthetic test channel (paper Fig. 4 experiment).\n" + _GENERATED,
    pis=((0.0, 0.0), (0.0, 3550.0), (4500.0, 3550.0), (4500.0, 7100.0)),
    radii_m=(1600.0, 1600.0),
    width_m=250.0,
    min_depth_m=19.0,
    # synthetic tide (so the paper's current scenarios run here too): flood towards 045 deg, across the
    # legs at 45 deg, ebb the reverse; reference station at the middle of the first bend
    tidal_current={"flood_towards_deg": 45.0, "ebb_towards_deg": 225.0, "reference_station_m": 3206.6,
                   "decay_length_m": 2500.0, "min_speed_ratio": 0.4, "grid_resolution_m": 50.0,
                   "grid_margin_m": 1000.0},
)

ROUTES = (PORTO_SUDESTE, STRAIGHT, S_CURVE)


def main(argv: Sequence[str] | None = None) -> int:
    """Write (or with ``--check`` compare) every built-in channel file; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the committed files, write nothing")
    parser.add_argument("--out", type=Path, default=DATA_DIR, help="output folder (default: channels/data)")
    args = parser.parse_args(argv)
    stale = []
    for spec in ROUTES:
        target = args.out / f"{spec.file_stem}.toml"
        text = render(spec)
        if args.check:
            if not target.exists() or target.read_text(encoding="utf-8") != text:
                stale.append(target)
        else:
            target.write_text(text, encoding="utf-8")
            print(f"wrote {target}")
    for target in stale:
        print(f"differs: {target}", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
