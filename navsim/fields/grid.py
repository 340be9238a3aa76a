"""Regular-grid vector fields (current, wind) and their packing for the batched simulator.

Conventions (as in the paper, sec. II-C): x east, y north, metres. A field value is a *velocity vector*
(east, north) in m/s of the medium: water velocity for current (the direction it flows *towards*), air
velocity for wind (the direction it blows *towards*; a wind "from 000" has a negative north component).
Convert nautical "from" directions once, at input (:func:`wind_vector_from`).

Interpolation is bilinear between nodes and clamped to the edge values outside the grid extent, so a
vessel leaving the grid sees the nearest edge value. A 1 x 1 grid is a uniform field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navsim.errors import SimulationInputError

KNOT_MPS = 1852.0 / 3600.0  # 1 kn in m/s (exact, by definition of the nautical mile)

#: Columns of the packed metadata array, one row per field.
META_X0, META_Y0, META_DX, META_DY, META_NX, META_NY = range(6)
META_COLUMNS = 6


@dataclass(frozen=True)
class FieldGrid:
    """A vector field on a regular grid.

    ``values[j, i]`` is the (east, north) velocity in m/s at node ``(x0 + i*dx, y0 + j*dy)``; shape (ny, nx, 2).
    """

    x0: float
    y0: float
    dx: float
    dy: float
    values: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        v = np.asarray(self.values, dtype=np.float64)
        if v.ndim != 3 or v.shape[2] != 2 or v.shape[0] < 1 or v.shape[1] < 1:
            raise SimulationInputError(f"field {self.name!r}: values must have shape (ny, nx, 2), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise SimulationInputError(f"field {self.name!r}: values contain NaN or inf")
        if not (math.isfinite(self.dx) and math.isfinite(self.dy) and self.dx > 0 and self.dy > 0):
            raise SimulationInputError(
                f"field {self.name!r}: grid spacing must be finite and positive (dx={self.dx}, dy={self.dy})"
            )
        object.__setattr__(self, "values", v)

    @property
    def nx(self) -> int:
        return int(self.values.shape[1])

    @property
    def ny(self) -> int:
        return int(self.values.shape[0])

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) in metres."""
        return (self.x0, self.x0 + (self.nx - 1) * self.dx, self.y0, self.y0 + (self.ny - 1) * self.dy)

    @classmethod
    def uniform(cls, east_mps: float, north_mps: float, name: str = "") -> FieldGrid:
        """A spatially constant field."""
        return cls(0.0, 0.0, 1.0, 1.0, np.array([[[east_mps, north_mps]]], dtype=np.float64), name=name)

    def sample(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear value at points (x, y) (m); returns shape (..., 2) in m/s."""
        packed = FieldSet([self])
        return packed.sample_numpy(np.zeros(np.shape(x), dtype=np.int64), x, y)[0]


def wind_vector_from(speed_kn: float, from_deg: float) -> tuple[float, float]:
    """Air velocity (east, north) in m/s for a wind of ``speed_kn`` coming *from* ``from_deg`` (nautical)."""
    speed = speed_kn * KNOT_MPS
    towards = math.radians(from_deg + 180.0)
    return speed * math.sin(towards), speed * math.cos(towards)


def current_vector_towards(speed_kn: float, towards_deg: float) -> tuple[float, float]:
    """Water velocity (east, north) in m/s for a current of ``speed_kn`` setting *towards* ``towards_deg``."""
    speed = speed_kn * KNOT_MPS
    rad = math.radians(towards_deg)
    return speed * math.sin(rad), speed * math.cos(rad)


class FieldSet:
    """Several grids packed into one padded array, so one batch can mix scenarios.

    ``data`` has shape (F, NY, NX, 2) (padded to the largest grid) and ``meta`` (F, 6) holds
    x0, y0, dx, dy, nx, ny per field. Vessels name their field by its index in this set.
    """

    def __init__(self, grids: list[FieldGrid]):
        if not grids:
            raise SimulationInputError("a FieldSet needs at least one field")
        self.grids = list(grids)
        ny = max(g.ny for g in grids)
        nx = max(g.nx for g in grids)
        self.data = np.zeros((len(grids), ny, nx, 2), dtype=np.float64)
        self.meta = np.zeros((len(grids), META_COLUMNS), dtype=np.float64)
        for k, g in enumerate(grids):
            self.data[k, : g.ny, : g.nx] = g.values
            self.meta[k] = (g.x0, g.y0, g.dx, g.dy, g.nx, g.ny)

    def __len__(self) -> int:
        return len(self.grids)

    def index_of(self, name: str) -> int:
        for k, g in enumerate(self.grids):
            if g.name == name:
                return k
        raise SimulationInputError(f"no field named {name!r}; known: {', '.join(g.name for g in self.grids)}")

    def check_ids(self, ids: np.ndarray, what: str = "field id") -> None:
        """Raise if any id is outside [0, len(self))."""
        ids = np.asarray(ids)
        bad = (ids < 0) | (ids >= len(self))
        if np.any(bad):
            first = int(np.flatnonzero(bad)[0])
            raise SimulationInputError(
                f"unknown {what} {int(ids.flat[first])} for vessel {first}: the set holds {len(self)} field(s)"
            )

    def sample_numpy(self, ids: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reference bilinear sampling (float64, vectorised over points).

        Returns ``(value, gradient)``: value (..., 2) m/s and gradient (..., 2, 2) with
        ``gradient[..., c, 0] = d value_c / dx`` and ``gradient[..., c, 1] = d value_c / dy`` (1/s).
        The gradient is that of the bilinear interpolant; it is zero along an axis where the point is
        clamped to the edge or the grid has a single node.
        """
        ids = np.asarray(ids, dtype=np.int64)
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        m = self.meta[ids]
        x0, y0, dx, dy = m[..., 0], m[..., 1], m[..., 2], m[..., 3]
        nx, ny = m[..., 4].astype(np.int64), m[..., 5].astype(np.int64)
        fx, ix, gx = _axis_weights(x, x0, dx, nx)
        fy, iy, gy = _axis_weights(y, y0, dy, ny)
        ix1 = np.minimum(ix + 1, nx - 1)
        iy1 = np.minimum(iy + 1, ny - 1)
        v00 = self.data[ids, iy, ix]
        v10 = self.data[ids, iy, ix1]
        v01 = self.data[ids, iy1, ix]
        v11 = self.data[ids, iy1, ix1]
        fx_ = fx[..., None]
        fy_ = fy[..., None]
        value = (1 - fy_) * ((1 - fx_) * v00 + fx_ * v10) + fy_ * ((1 - fx_) * v01 + fx_ * v11)
        ddx = ((1 - fy_) * (v10 - v00) + fy_ * (v11 - v01)) * (gx / dx)[..., None]
        ddy = ((1 - fx_) * (v01 - v00) + fx_ * (v11 - v10)) * (gy / dy)[..., None]
        gradient = np.stack([ddx, ddy], axis=-1)
        return value, gradient


def _axis_weights(p: np.ndarray, p0: np.ndarray, dp: np.ndarray, n: np.ndarray):
    """Cell index, fractional position and a 0/1 gradient mask along one axis (clamped at the edges)."""
    t = (p - p0) / dp
    inside = (t >= 0.0) & (t <= n - 1) & (n > 1)
    t_clamped = np.clip(t, 0.0, np.maximum(n - 1, 0).astype(np.float64))
    i = np.minimum(np.floor(t_clamped).astype(np.int64), np.maximum(n - 2, 0))
    f = np.where(n > 1, t_clamped - i, 0.0)
    return f, i, inside.astype(np.float64)
