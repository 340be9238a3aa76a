"""The bilinear field samplers of the physics kernels (``ti.func``s): current/wind fields and the depth set; and
what the kernels read of the depth set around the hull (:func:`depth_probes`: the bank section, the under-keel
clearance points).

Layouts: grids (F, NY, NX, 2) and meta (F, 6) from :class:`navsim.fields.FieldSet`; depth grids (FD, NY, NX, 2)
and meta (FD, DEPTH_META_WIDTH) of the bathymetry set (depth in m in component 0, + down; the column weight in 1).
"""

from functools import cache
from types import SimpleNamespace

import numpy as np

from navsim.fields.grid import FieldSet
from navsim.physics import confined as CW  # noqa: N812
from navsim.physics.params import DEPTH_COLUMNS, TABLE_OFFSET, P
from navsim.runtime import ti

#: the depth set's meta has the field meta's six columns and then the reciprocal grid spacings (1/m), and 1 where
#: the field has no dry node (every depth > confined.BANK_DRY_DEPTH_M): the bank section then skips its search for
#: land (0 always searches; :func:`depth_field_meta` fills it)
DM_INV_DX, DM_INV_DY, DM_ALL_WET = 6, 7, 8
DEPTH_META_WIDTH = 9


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


def depth_field_meta(bathymetry: FieldSet) -> np.ndarray:
    """The (FD, DEPTH_META_WIDTH) float64 meta of a depth set as the kernels read it (see DM_*)."""
    meta = np.zeros((len(bathymetry), DEPTH_META_WIDTH))
    meta[:, :6] = bathymetry.meta
    meta[:, DM_INV_DX] = 1.0 / bathymetry.meta[:, 2]
    meta[:, DM_INV_DY] = 1.0 / bathymetry.meta[:, 3]
    for k, (nx, ny) in enumerate(bathymetry.meta[:, 4:6].astype(int)):  # the grid's own nodes, not its padding
        meta[k, DM_ALL_WET] = float(np.all(bathymetry.data[k, :ny, :nx, 0] > CW.BANK_DRY_DEPTH_M))
    return meta


@cache
def depth_probes(real_name: str = "float32") -> SimpleNamespace:
    """Build (once per process and dtype) the ``ti.func``s that read the depth set around one hull (state s: x, y,
    psi, u, v, ...; params p of :mod:`navsim.physics.params`)."""
    real = {"float32": ti.f32, "float64": ti.f64}[real_name]
    fields = field_samplers(real_name)
    sample_depth = fields.sample_depth
    sample_columns = fields.sample_columns
    ncol = len(DEPTH_COLUMNS)
    n_nodes = CW.BANK_NODES_PER_SIDE

    @ti.func
    def bank_nodes_offset(p: ti.template()) -> ti.i32:
        """Where the bank nodes (-ln(1 - s_k), w_k pairs; params.BANK_NODE_OFFSET) start in the vector."""
        return TABLE_OFFSET + ti.cast(p[P["table_rows"]], ti.i32) * ncol

    @ti.func
    def bank_geometry(s, cur, p: ti.template(), dgrid: ti.template(), dmeta: ti.template(), did: ti.i32):
        """1/d2b of the section through midship perpendicular to the heading (confined.bank_section; each side
        ends at its first dry node, confined.wet_before_land), and 1 when a side was limited to its validity
        floor. Evaluated once per control interval (kernels.sections)."""
        inv_d2b = ti.cast(0.0, real)
        limited = 0
        sn = ti.sin(s[2])
        cs = ti.cos(s[2])
        u_r = s[3] - (cur[0] * sn + cur[1] * cs)
        v_r = s[4] - (cur[0] * cs - cur[1] * sn)
        T = p[P["draft"]]
        B = p[P["beam"]]
        depth = sample_depth(dgrid, dmeta, did, s[0], s[1])
        fnh = ti.min(ti.sqrt(u_r * u_r + v_r * v_r) / ti.sqrt(CW.GRAVITY * ti.max(depth, 1e-3)),
                     CW.SQUAT_MAX_DEPTH_FROUDE)
        reach = B * (CW.BANK_REACH_FROUDE * fnh + CW.BANK_REACH_BASE)
        a = CW.BANK_LATERAL_DECAY / reach
        a_inv = reach / CW.BANK_LATERAL_DECAY
        b = 1.0 / (CW.BANK_VERTICAL_DECAY_DRAFTS * T)
        port = ti.cast(0.0, real)
        stbd = ti.cast(0.0, real)
        nodes_at = bank_nodes_offset(p)
        # two serial loops outward (the kernel stays small): each side's first dry node (n_nodes: none), then the
        # weights before it (measured faster than one loop carrying a wet flag: docs/design_notes.md)
        first_p = n_nodes
        first_s = n_nodes
        if dmeta[did, DM_ALL_WET] < 0.5:
            for k in range(n_nodes):
                off = p[nodes_at + 2 * k] * a_inv
                hp = sample_depth(dgrid, dmeta, did, s[0] - off * cs, s[1] + off * sn)
                hs = sample_depth(dgrid, dmeta, did, s[0] + off * cs, s[1] - off * sn)
                first_p = ti.min(first_p, ti.select(hp > CW.BANK_DRY_DEPTH_M, n_nodes, k))
                first_s = ti.min(first_s, ti.select(hs > CW.BANK_DRY_DEPTH_M, n_nodes, k))
        for k in range(n_nodes):
            off = p[nodes_at + 2 * k] * a_inv
            w = p[nodes_at + 2 * k + 1]
            cp = sample_columns(dgrid, dmeta, did, s[0] - off * cs, s[1] + off * sn)
            cq = sample_columns(dgrid, dmeta, did, s[0] + off * cs, s[1] - off * sn)
            port += ti.select(k < first_p, w * cp, 0.0)
            stbd += ti.select(k < first_s, w * cq, 0.0)
        chi_ship = (2.0 / a) * (1.0 - ti.exp(-0.5 * a * B)) * (1.0 - ti.exp(-b * T)) / b
        chi_ocean = 2.0 / (a * b)
        floor = CW.BANK_MIN_SIDE_TO_SHIP * chi_ship
        chi_p = port / (a * b) - 0.5 * chi_ship
        chi_s = stbd / (a * b) - 0.5 * chi_ship
        if chi_p < floor or chi_s < floor:
            limited = 1
        chi_p = ti.max(chi_p, floor)
        chi_s = ti.max(chi_s, floor)
        inv_d2b = 0.5 * (chi_ocean - chi_ship) * (1.0 / chi_p - 1.0 / chi_s)
        return inv_d2b, limited

    @ti.func
    def clearance(s, p: ti.template(), dgrid: ti.template(), dmeta: ti.template(), did: ti.i32, bow: real,
                  stern: real, sn: real, cs: real):
        """The smallest under-keel clearance (m) of the hull points confined.UKC_POINTS (keel and bilge corners at
        both perpendiculars; sn, cs: the sine and cosine of the heading) for the bow and stern sinkage (m)."""
        L = p[P["lpp"]]
        B = p[P["beam"]]
        T = p[P["draft"]]
        ukc = ti.cast(1e30, real)
        for j in ti.static(range(len(CW.UKC_POINTS))):
            px = s[0] + CW.UKC_POINTS[j][0] * L * sn
            py = s[1] + CW.UKC_POINTS[j][0] * L * cs
            if ti.static(CW.UKC_POINTS[j][1] != 0.0):
                px += CW.UKC_POINTS[j][1] * B * cs
                py -= CW.UKC_POINTS[j][1] * B * sn
            sink = stern
            if ti.static(CW.UKC_POINTS[j][0] > 0.0):
                sink = bow
            ukc = ti.min(ukc, sample_depth(dgrid, dmeta, did, px, py) - T - sink)
        return ukc

    return SimpleNamespace(bank_geometry=bank_geometry, clearance=clearance)
