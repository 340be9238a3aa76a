"""The bilinear field samplers of the physics kernels (``ti.func``s): current/wind fields and the depth set.

Layouts: grids (F, NY, NX, 2) and meta (F, 6) from :class:`navsim.fields.FieldSet`; depth grids (FD, NY, NX, 2)
and meta (FD, DEPTH_META_WIDTH) of the bathymetry set (depth in m in component 0, + down; the column weight in 1).
"""

from functools import cache
from types import SimpleNamespace

from navsim.runtime import ti

#: the depth set's meta has the field meta's six columns and then the reciprocal grid spacings (1/m)
DM_INV_DX, DM_INV_DY = 6, 7
DEPTH_META_WIDTH = 8


@cache
def field_samplers(real_name: str = "float32") -> SimpleNamespace:
    """Build (once per process and dtype) the sampler ``ti.func``s for ``real`` = f32/f64."""
    real = {"float32": ti.f32, "float64": ti.f64}[real_name]
    vec2 = ti.types.vector(2, real)
    mat2 = ti.types.matrix(2, 2, real)

    @ti.func
    def grid_cell(tx: real, ty: real, nx: ti.i32, ny: ti.i32):
        """The cell (ix, iy, ix + 1, iy + 1, clamped) and fractions (fx, fy) of grid coordinates (tx, ty), clamped to
        the grid: the bilinear stencil every field sampler uses."""
        tx = ti.min(ti.max(tx, 0.0), ti.cast(ti.max(nx - 1, 0), real))
        ty = ti.min(ti.max(ty, 0.0), ti.cast(ti.max(ny - 1, 0), real))
        ix = ti.min(ti.cast(ti.floor(tx), ti.i32), ti.max(nx - 2, 0))
        iy = ti.min(ti.cast(ti.floor(ty), ti.i32), ti.max(ny - 2, 0))
        fx = ti.cast(0.0, real)
        fy = ti.cast(0.0, real)
        if nx > 1:
            fx = tx - ix
        if ny > 1:
            fy = ty - iy
        return ix, iy, ti.min(ix + 1, nx - 1), ti.min(iy + 1, ny - 1), fx, fy

    @ti.func
    def sample_field(grids: ti.template(), meta: ti.template(), fid: ti.i32, px: real, py: real):
        """Bilinear value (east, north) and gradient [[dE/dx, dE/dy], [dN/dx, dN/dy]], clamped at edges."""
        x0 = meta[fid, 0]
        y0 = meta[fid, 1]
        dx = meta[fid, 2]
        dy = meta[fid, 3]
        nx = ti.cast(meta[fid, 4], ti.i32)
        ny = ti.cast(meta[fid, 5], ti.i32)
        tx = (px - x0) / dx
        ty = (py - y0) / dy
        gx = ti.cast(0.0, real)
        gy = ti.cast(0.0, real)
        if nx > 1 and tx >= 0.0 and tx <= nx - 1:
            gx = 1.0
        if ny > 1 and ty >= 0.0 and ty <= ny - 1:
            gy = 1.0
        ix, iy, ix1, iy1, fx, fy = grid_cell(tx, ty, nx, ny)
        value = vec2(0.0, 0.0)
        grad = mat2(0.0, 0.0, 0.0, 0.0)
        for c in ti.static(range(2)):
            v00 = grids[fid, iy, ix, c]
            v10 = grids[fid, iy, ix1, c]
            v01 = grids[fid, iy1, ix, c]
            v11 = grids[fid, iy1, ix1, c]
            value[c] = (1.0 - fy) * ((1.0 - fx) * v00 + fx * v10) + fy * ((1.0 - fx) * v01 + fx * v11)
            grad[c, 0] = ((1.0 - fy) * (v10 - v00) + fy * (v11 - v01)) * gx / dx
            grad[c, 1] = ((1.0 - fx) * (v01 - v00) + fx * (v11 - v10)) * gy / dy
        return value, grad

    @ti.func
    def sample_depth_field(dgrid: ti.template(), dmeta: ti.template(), fid: ti.i32, px: real, py: real,
                           component: ti.template()) -> real:
        """Bilinear value of ``component`` of depth field ``fid`` at (px, py), clamped at the grid's edges."""
        tx = (px - dmeta[fid, 0]) * dmeta[fid, DM_INV_DX]
        ty = (py - dmeta[fid, 1]) * dmeta[fid, DM_INV_DY]
        nx = ti.cast(dmeta[fid, 4], ti.i32)
        ny = ti.cast(dmeta[fid, 5], ti.i32)
        ix, iy, ix1, iy1, fx, fy = grid_cell(tx, ty, nx, ny)
        return ((1.0 - fy) * ((1.0 - fx) * dgrid[fid, iy, ix, component] + fx * dgrid[fid, iy, ix1, component])
                + fy * ((1.0 - fx) * dgrid[fid, iy1, ix, component] + fx * dgrid[fid, iy1, ix1, component]))

    @ti.func
    def sample_depth(dgrid: ti.template(), dmeta: ti.template(), fid: ti.i32, px: real, py: real) -> real:
        """Bilinear depth (m) of depth field ``fid`` at (px, py)."""
        return sample_depth_field(dgrid, dmeta, fid, px, py, 0)

    @ti.func
    def sample_columns(dgrid: ti.template(), dmeta: ti.template(), fid: ti.i32, px: real, py: real) -> real:
        """Bilinear column weight (component 1 of the depth field: confined.column_weight) at (px, py)."""
        return sample_depth_field(dgrid, dmeta, fid, px, py, 1)

    return SimpleNamespace(grid_cell=grid_cell, sample_field=sample_field, sample_depth_field=sample_depth_field,
                           sample_depth=sample_depth, sample_columns=sample_columns)
