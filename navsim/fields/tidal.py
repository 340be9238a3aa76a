"""Synthetic flood/ebb current pattern along a channel centreline, and uniform fields.

**This is a synthetic pattern, not a hydrodynamic model.** It reproduces the features the paper's
scenarios are defined by (a speed given at the main curve, a set that reverses between flood and ebb,
incidence that changes leg by leg because the channel bends) with a few explicit parameters; it knows
nothing of bathymetry, continuity or tidal phase. To use a real model's output, see
:mod:`navsim.fields.external`. Formulas and parameters: ``navsim/fields/README.md``; the pattern is our own
synthetic specification, fitted to the scenarios of the paper's sec. IV-B and Table 3.

Frames: x east, y north, metres; values are water velocity (east, north) in m/s; directions are
nautical degrees clockwise from north, current given as the direction it sets *towards*.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from channels.limits import GRID_RESOLUTION_RANGE_M, MAX_GRID_CELLS, MAX_GRID_MARGIN_M
from navsim.errors import SimulationInputError
from navsim.fields.grid import KNOT_MPS, FieldGrid, current_vector_towards, wind_vector_from

__all__ = [
    "DEFAULT_MAX_NODES",
    "DirectionSpec",
    "centerline_stations",
    "project_onto_polyline",
    "direction_at_station",
    "synthetic_tidal_current",
    "uniform_current",
    "uniform_wind",
]

#: Largest grid (nx * ny nodes) :func:`synthetic_tidal_current` builds unless told otherwise (at most
#: ``channels.limits.MAX_GRID_CELLS``; smaller, for the node-to-centreline projection's time).
DEFAULT_MAX_NODES = min(2_000_000, MAX_GRID_CELLS)

#: A direction in degrees, or a table of ``(station_m, deg)`` pairs (piecewise linear in station).
DirectionSpec = float | Sequence[tuple[float, float]]

# Work per chunk of the node-to-segment projection (nodes x segments), to bound temporary memory.
_CHUNK_WORK = 2_000_000


def _as_polyline(centerline_xy: np.ndarray, what: str = "centerline") -> np.ndarray:
    pts = np.asarray(centerline_xy, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
        raise SimulationInputError(
            f"{what} must have shape (K, 2) with K >= 2 (x east, y north in m), got {pts.shape}"
        )
    if not np.all(np.isfinite(pts)):
        raise SimulationInputError(f"{what} contains NaN or inf")
    if not np.sum(np.hypot(*np.diff(pts, axis=0).T)) > 0.0:
        raise SimulationInputError(f"{what} has zero length")
    return pts


def centerline_stations(centerline_xy: np.ndarray) -> np.ndarray:
    """Cumulative along-track distance (m) of each centreline vertex, starting at 0 at the first one."""
    pts = _as_polyline(centerline_xy)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    return np.concatenate([[0.0], np.cumsum(seg)])


def project_onto_polyline(points_xy: np.ndarray, polyline_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest point of a polyline for many points at once.

    ``points_xy`` has shape (..., 2) and ``polyline_xy`` (K, 2), both in metres. Returns
    ``(station_m, distance_m)``, each of shape (...): the along-track station of the nearest polyline
    point (0 at the first vertex) and the distance to it. Where two segments are equally near, the
    first one wins. Vectorised over points, in chunks to bound memory.
    """
    line = _as_polyline(polyline_xy, "polyline")
    pts = np.asarray(points_xy, dtype=np.float64)
    if pts.shape[-1:] != (2,):
        raise SimulationInputError(f"points must have shape (..., 2), got {pts.shape}")
    flat = pts.reshape(-1, 2)
    a = line[:-1]
    d = np.diff(line, axis=0)
    seg_len2 = np.einsum("ij,ij->i", d, d)
    safe_len2 = np.where(seg_len2 > 0.0, seg_len2, 1.0)
    s0 = np.concatenate([[0.0], np.cumsum(np.sqrt(seg_len2))])[:-1]
    station = np.empty(flat.shape[0])
    dist = np.empty(flat.shape[0])
    chunk = max(1, _CHUNK_WORK // a.shape[0])
    for start in range(0, flat.shape[0], chunk):
        p = flat[start : start + chunk, None, :]  # (C, 1, 2)
        rel = p - a[None]  # (C, S, 2)
        t = np.clip(np.einsum("csk,sk->cs", rel, d) / safe_len2, 0.0, 1.0)
        off = rel - t[..., None] * d[None]
        d2 = np.einsum("csk,csk->cs", off, off)
        k = np.argmin(d2, axis=1)
        rows = np.arange(k.shape[0])
        station[start : start + chunk] = s0[k] + t[rows, k] * np.sqrt(seg_len2[k])
        dist[start : start + chunk] = np.sqrt(d2[rows, k])
    return station.reshape(pts.shape[:-1]), dist.reshape(pts.shape[:-1])


def _direction_table(towards_deg: DirectionSpec, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(stations, unwrapped degrees) of a direction spec; a constant is a one-row table."""
    if np.ndim(towards_deg) == 0:
        deg = float(towards_deg)  # type: ignore[arg-type]
        if not math.isfinite(deg):
            raise SimulationInputError(f"{what} must be finite, got {deg}")
        return np.array([0.0]), np.array([deg])
    try:
        table = np.asarray(towards_deg, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise SimulationInputError(
            f"{what} must be a number or a list of (station_m, deg) pairs: {exc}"
        ) from None
    if table.ndim != 2 or table.shape[1] != 2 or table.shape[0] < 1:
        raise SimulationInputError(
            f"{what} must be a number or a list of (station_m, deg) pairs, got shape {table.shape}"
        )
    if not np.all(np.isfinite(table)):
        raise SimulationInputError(f"{what} contains NaN or inf")
    stations, deg = table[:, 0], table[:, 1]
    if np.any(np.diff(stations) <= 0.0):
        raise SimulationInputError(f"{what}: stations must be strictly increasing, got {stations.tolist()}")
    # Join consecutive entries by the shorter turn (350 -> 10 turns through north, not through south).
    steps = (np.diff(deg) + 180.0) % 360.0 - 180.0
    return stations, np.concatenate([[deg[0]], deg[0] + np.cumsum(steps)])


def direction_at_station(towards_deg: DirectionSpec, station_m: np.ndarray) -> np.ndarray:
    """Direction (deg, nautical) at each station (m) from a constant or a ``(station_m, deg)`` table.

    A table is interpolated linearly in station, consecutive entries joined by the shorter turn, and
    held constant before the first and after the last station. Result in [0, 360).
    """
    stations, deg = _direction_table(towards_deg, "towards_deg")
    s = np.asarray(station_m, dtype=np.float64)
    out = np.full(s.shape, deg[0]) if deg.size == 1 else np.interp(s, stations, deg)
    return np.mod(out, 360.0)


def _check(cond: bool, message: str) -> None:
    if not cond:
        raise SimulationInputError(message)


def synthetic_tidal_current(
    centerline_xy: np.ndarray,
    *,
    tide: str,
    reference_speed_kn: float,
    towards_deg: DirectionSpec,
    reference_station_m: float,
    decay_length_m: float,
    min_speed_ratio: float,
    current_scale: float = 1.0,
    resolution_m: float = 50.0,
    margin_m: float = 2000.0,
    outside_fade_m: float = 1000.0,
    unfaded_half_width_m: float = 150.0,
    ebb_towards_deg: DirectionSpec | None = None,
    max_nodes: int = DEFAULT_MAX_NODES,
    name: str = "",
) -> FieldGrid:
    """SYNTHETIC flood/ebb current on a regular grid around a channel centreline (not a hydrodynamic model).

    Each node takes the station ``s`` (m along the centreline from its first vertex) and distance ``d``
    (m) of its nearest centreline point. Speed (m/s)::

        U(s, d) = c * U_ref * [r + (1 - r) * exp(-((s - s_ref) / L)**2)] * f(d)
        f(d)    = 1 - 0.5 * clip((d - w) / D, 0, 1)

    with ``U_ref = reference_speed_kn`` (kn, converted), ``c = current_scale``, ``r = min_speed_ratio``,
    ``s_ref = reference_station_m``, ``L = decay_length_m``, ``w = unfaded_half_width_m`` and
    ``D = outside_fade_m``: on the centreline at the reference station (the main curve) the speed is
    exactly ``c * U_ref``, weaker away from it (down to ``r`` of it), and it fades linearly to half
    outside the channel.

    Direction: flood sets towards ``towards_deg`` (degrees, or ``(station_m, deg)`` pairs interpolated in
    the node's station). Ebb sets towards ``ebb_towards_deg`` when given, else the reversed flood
    (``towards_deg + 180`` for the same table), so by default ebb = -flood node by node.

    The grid covers the centreline's bounding box plus ``margin_m`` on every side, at ``resolution_m``
    spacing, with nodes on integer multiples of ``resolution_m`` (so a centreline point on such a
    multiple is a node). Raises :class:`SimulationInputError` on bad parameters or when the grid would
    exceed ``max_nodes`` nodes.
    """
    line = _as_polyline(centerline_xy)
    kind = str(tide).strip().lower()
    _check(kind in ("flood", "ebb"), f"tide must be 'flood' or 'ebb', got {tide!r}")
    params = {
        "reference_speed_kn": reference_speed_kn,
        "reference_station_m": reference_station_m,
        "decay_length_m": decay_length_m,
        "min_speed_ratio": min_speed_ratio,
        "current_scale": current_scale,
        "resolution_m": resolution_m,
        "margin_m": margin_m,
        "outside_fade_m": outside_fade_m,
        "unfaded_half_width_m": unfaded_half_width_m,
    }
    for key, value in params.items():
        try:
            ok = math.isfinite(float(value))
        except (TypeError, ValueError):
            ok = False
        _check(ok, f"{key} must be a finite number, got {value!r}")
    _check(reference_speed_kn >= 0.0, f"reference_speed_kn must be >= 0, got {reference_speed_kn}")
    _check(current_scale >= 0.0, f"current_scale must be >= 0, got {current_scale}")
    _check(decay_length_m > 0.0, f"decay_length_m must be > 0, got {decay_length_m}")
    _check(0.0 <= min_speed_ratio <= 1.0, f"min_speed_ratio must be in [0, 1], got {min_speed_ratio}")
    _check(resolution_m > 0.0, f"resolution_m must be > 0, got {resolution_m}")
    _check(margin_m >= 0.0, f"margin_m must be >= 0, got {margin_m}")
    _check(outside_fade_m > 0.0, f"outside_fade_m must be > 0, got {outside_fade_m}")
    _check(unfaded_half_width_m >= 0.0, f"unfaded_half_width_m must be >= 0, got {unfaded_half_width_m}")

    if kind == "flood":
        direction, sign, what = towards_deg, 1.0, "towards_deg"
    elif ebb_towards_deg is not None:
        direction, sign, what = ebb_towards_deg, 1.0, "ebb_towards_deg"
    else:  # the reversed flood, negated exactly rather than turned by 180 degrees
        direction, sign, what = towards_deg, -1.0, "towards_deg"
    stations, deg = _direction_table(direction, what)

    low, high = GRID_RESOLUTION_RANGE_M
    _check(low <= resolution_m <= high, f"resolution_m must be in [{low:g}, {high:g}] m, got {resolution_m}")
    _check(margin_m <= MAX_GRID_MARGIN_M, f"margin_m must be at most {MAX_GRID_MARGIN_M:g} m, got {margin_m}")
    lo_f = np.floor((line.min(axis=0) - margin_m) / resolution_m)
    hi_f = np.ceil((line.max(axis=0) + margin_m) / resolution_m)
    nx_f, ny_f = (hi_f - lo_f + 1.0).tolist()  # counted in floats: the int64 cast below cannot overflow
    if not nx_f * ny_f <= max_nodes:
        raise SimulationInputError(
            f"synthetic current {name!r}: a {nx_f:.0f} x {ny_f:.0f} grid at resolution_m={resolution_m} with "
            f"margin_m={margin_m} exceeds max_nodes={max_nodes}; use a coarser resolution or a smaller margin"
        )
    lo, hi = lo_f.astype(np.int64), hi_f.astype(np.int64)
    nx, ny = (hi - lo + 1).tolist()
    if nx * ny > max_nodes:
        raise SimulationInputError(
            f"synthetic current {name!r}: a {nx} x {ny} grid ({nx * ny} nodes) at "
            f"resolution_m={resolution_m} with margin_m={margin_m} exceeds max_nodes={max_nodes}; "
            "use a coarser resolution or a smaller margin"
        )
    x0, y0 = float(lo[0] * resolution_m), float(lo[1] * resolution_m)
    gx = x0 + resolution_m * np.arange(nx)
    gy = y0 + resolution_m * np.arange(ny)
    nodes = np.stack(np.meshgrid(gx, gy, indexing="xy"), axis=-1)  # (ny, nx, 2)
    s, d = project_onto_polyline(nodes, line)

    u_ref = current_scale * reference_speed_kn * KNOT_MPS
    bell = np.exp(-(((s - reference_station_m) / decay_length_m) ** 2))
    along = min_speed_ratio + (1.0 - min_speed_ratio) * bell
    fade = 1.0 - 0.5 * np.clip((d - unfaded_half_width_m) / outside_fade_m, 0.0, 1.0)
    speed = sign * u_ref * along * fade
    theta = np.deg2rad(np.full(s.shape, deg[0]) if deg.size == 1 else np.interp(s, stations, deg))
    values = np.stack([speed * np.sin(theta), speed * np.cos(theta)], axis=-1)
    label = name or f"synthetic {kind} {reference_speed_kn:g} kn"
    return FieldGrid(x0, y0, float(resolution_m), float(resolution_m), values, name=label)


def uniform_current(speed_kn: float, towards_deg: float, name: str = "") -> FieldGrid:
    """Spatially uniform current (1 x 1 grid) of ``speed_kn`` setting *towards* ``towards_deg`` (nautical)."""
    _check(math.isfinite(speed_kn) and math.isfinite(towards_deg), "current speed/direction must be finite")
    east, north = current_vector_towards(speed_kn, towards_deg)
    return FieldGrid.uniform(east, north, name=name or f"current {speed_kn:g} kn towards {towards_deg:g}")


def uniform_wind(speed_kn: float, from_deg: float, name: str = "") -> FieldGrid:
    """Spatially uniform wind (1 x 1 grid) of ``speed_kn`` coming *from* ``from_deg`` (nautical)."""
    _check(math.isfinite(speed_kn) and math.isfinite(from_deg), "wind speed and direction must be finite")
    east, north = wind_vector_from(speed_kn, from_deg)
    return FieldGrid.uniform(east, north, name=name or f"wind {speed_kn:g} kn from {from_deg:g}")
