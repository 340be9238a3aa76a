"""The observation ``ti.func``s of the fused environment step (:mod:`navsim.env.kernels`): the paper's seven
scaled features (paper III-B) and the extended set's (:data:`navsim.env.spec.EXTENDED_OBS_NAMES`).
"""

import math
from functools import cache
from types import SimpleNamespace

from navsim.env.spec import CURRENT_PREVIEW_M, EXTENDED_DIVIDING_FACTORS, OBS_DIM
from navsim.geometry import H_DIFF, H_N_SEG, geometry_funcs
from navsim.physics.samplers import field_samplers
from navsim.runtime import ti


@cache
def observation_funcs(real_name: str = "float32", obs_dim: int = OBS_DIM) -> SimpleNamespace:
    """Build (once per dtype and observation width) ``wrap`` and ``observe`` for ``real`` = f32/f64."""
    phys = field_samplers(real_name)
    geo = geometry_funcs(real_name)
    real = {"float32": ti.f32, "float64": ti.f64}[real_name]
    PI = math.pi
    scale = tuple(float(x) for x in EXTENDED_DIVIDING_FACTORS)
    extended = obs_dim > OBS_DIM

    @ti.func
    def wrap(a: real) -> real:
        """Wrap an angle to [-pi, pi) (the convention of channels.geometry.wrap_angle)."""
        return a - 2.0 * PI * ti.floor((a + PI) / (2.0 * PI))

    @ti.func
    def observe(i: ti.i32, k: ti.i32, state: ti.template(), field_ids: ti.template(), grids: ti.template(),
                meta: ti.template(), gf: ti.template(), gi: ti.template(), hb: ti.i32, loa: real, beam: real,
                out: ti.template(), col: ti.i32):
        """Write the scaled observation of vessel i relative to path segment k into out[i, col:col+obs_dim];
        ``loa`` and ``beam`` (m): the hull the margin clearance of the extended set measures."""
        x = state[i, 0]
        y = state[i, 1]
        psi = state[i, 2]
        u = state[i, 3]
        v = state[i, 4]
        sn = ti.sin(psi)
        cs = ti.cos(psi)
        cross, along, dist_end = geo.segment_frame(gf, gi, hb, k, x, y)
        vx = u * sn + v * cs
        vy = u * cs - v * sn
        cog = psi
        if vx * vx + vy * vy > 1e-8:
            cog = ti.atan2(vx, vy)
        cog_error = wrap(geo.segment_heading(gf, gi, hb, k) - cog)
        wind, _ = phys.sample_field(grids, meta, field_ids[i, 1], x, y)
        cur, _g = phys.sample_field(grids, meta, field_ids[i, 0], x, y)
        out[i, col + 0] = cross / scale[0]
        out[i, col + 1] = cog_error / scale[1]
        out[i, col + 2] = state[i, 5] / scale[2]
        out[i, col + 3] = (wind[0] * cs - wind[1] * sn) / scale[3]
        out[i, col + 4] = (cur[0] * cs - cur[1] * sn) / scale[4]
        out[i, col + 5] = dist_end / scale[5]
        out[i, col + 6] = geo.next_segment_diff(gf, gi, hb, k) / scale[6]
        if ti.static(extended):
            dl, dr, _col = geo.margin_clearance(gf, gi, hb, k, x, y, psi, loa, beam)
            n_seg = gi[hb + H_N_SEG]
            len1 = ti.cast(0.0, real)
            turn1 = ti.cast(0.0, real)
            len2 = ti.cast(0.0, real)
            turn2 = ti.cast(0.0, real)
            if k + 1 < n_seg:
                len1 = geo.segment_length(gf, gi, hb, k + 1)
                turn1 = gf[gi[hb + H_DIFF] + k + 1]
            if k + 2 < n_seg:
                len2 = geo.segment_length(gf, gi, hb, k + 2)
                turn2 = gf[gi[hb + H_DIFF] + k + 2]
            h = geo.segment_heading(gf, gi, hb, k)
            ahead, _ga = phys.sample_field(grids, meta, field_ids[i, 0], x + CURRENT_PREVIEW_M * ti.sin(h),
                                           y + CURRENT_PREVIEW_M * ti.cos(h))
            out[i, col + 7] = dl / scale[7]
            out[i, col + 8] = dr / scale[8]
            out[i, col + 9] = len1 / scale[9]
            out[i, col + 10] = turn1 / scale[10]
            out[i, col + 11] = len2 / scale[11]
            out[i, col + 12] = turn2 / scale[12]
            out[i, col + 13] = ((ahead[0] - cur[0]) * cs - (ahead[1] - cur[1]) * sn) / scale[13]

    return SimpleNamespace(wrap=wrap, observe=observe)
