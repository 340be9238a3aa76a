"""Taichi kernels of the 3-DOF model: one fused kernel advances N vessels by a control interval.

The outer loop runs over vessels (parallelised by Taichi), the RK4 substep loop runs inside it, and the
force models are ``ti.func``s inlined into the kernel, so a control interval costs one kernel launch
(measured on this code's 2-core development machine: a launch costs tens of microseconds). The equations are those of
:mod:`navsim.physics.reference` (the float64 numpy check), restated for one vessel per thread.

Kernels are built per floating-point type by :func:`physics_kernels` (float32 by default, float64 for
validation); all arrays are ``ti.ndarray``s, so one compiled kernel serves every batch size.
Layouts: state (N, 8) = x, y, psi, u, v, r, delta, valid; command (N, 2) = delta_cmd (rad), rps;
field_ids (N, 2) int32 = current field, wind field; params (P,) from :mod:`navsim.physics.params`;
grids (F, NY, NX, 2) and meta (F, 6) from :class:`navsim.fields.FieldSet`.
"""


import math
from functools import cache
from types import SimpleNamespace

from navsim.physics.params import P
from navsim.runtime import ti

STATE_WIDTH = 8  # x, y, psi, u, v, r, delta, valid
VALID = 7


@cache
def physics_kernels(real_name: str = "float32") -> SimpleNamespace:
    """Build (once per process and dtype) the Taichi functions and kernels for ``real`` = f32 or f64."""
    real = {"float32": ti.f32, "float64": ti.f64}[real_name]
    vec7 = ti.types.vector(7, real)
    vec2 = ti.types.vector(2, real)
    mat2 = ti.types.matrix(2, 2, real)
    PI = math.pi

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
        ix1 = ti.min(ix + 1, nx - 1)
        iy1 = ti.min(iy + 1, ny - 1)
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
    def derivatives(s, delta_cmd: real, rps: real, p: ti.template(), cur, g, wind):
        """State derivative of one vessel (same equations as reference.derivatives)."""
        psi = s[2]
        u = s[3]
        v = s[4]
        r = s[5]
        delta = s[6]
        sn = ti.sin(psi)
        cs = ti.cos(psi)
        x_dot = u * sn + v * cs
        y_dot = u * cs - v * sn

        u_c = cur[0] * sn + cur[1] * cs
        v_c = cur[0] * cs - cur[1] * sn
        a_e = g[0, 0] * x_dot + g[0, 1] * y_dot
        a_n = g[1, 0] * x_dot + g[1, 1] * y_dot
        u_c_dot = r * v_c + a_e * sn + a_n * cs
        v_c_dot = -r * u_c + a_e * cs - a_n * sn
        dxi_e = g[0, 0] * sn + g[0, 1] * cs
        dxi_n = g[1, 0] * sn + g[1, 1] * cs
        r_c = (dxi_e * cs - dxi_n * sn) * p[P["current_yaw_gradient"]]

        u_r = u - u_c
        v_r = v - v_c
        r_r = r - r_c
        L = p[P["lpp"]]
        rho = p[P["rho"]]
        U = ti.sqrt(u_r * u_r + v_r * v_r)
        Uc = ti.max(U, p[P["u_clamp"]])
        vp = v_r / Uc
        rp = r_r * L / Uc
        beta = ti.atan2(-v_r, u_r)

        q = 0.5 * rho * L * p[P["draft"]] * U * U
        vp2 = vp * vp
        rp2 = rp * rp
        X_H = q * (-p[P["R0"]] + p[P["Xvv"]] * vp2 + p[P["Xvr"]] * vp * rp + p[P["Xrr"]] * rp2
                   + p[P["Xvvvv"]] * vp2 * vp2)
        Y_H = q * (p[P["Yv"]] * vp + p[P["Yr"]] * rp + p[P["Yvvv"]] * vp2 * vp + p[P["Yvvr"]] * vp2 * rp
                   + p[P["Yvrr"]] * vp * rp2 + p[P["Yrrr"]] * rp2 * rp)
        N_H = q * L * (p[P["Nv"]] * vp + p[P["Nr"]] * rp + p[P["Nvvv"]] * vp2 * vp + p[P["Nvvr"]] * vp2 * rp
                       + p[P["Nvrr"]] * vp * rp2 + p[P["Nrrr"]] * rp2 * rp)

        beta_p = beta - p[P["xP"]] * rp
        c2 = p[P["C2_neg"]]
        if beta_p > 0.0:
            c2 = p[P["C2_pos"]]
        one_minus_wp = (1.0 - p[P["wP0"]]) * (1.0 + (1.0 - ti.exp(-p[P["C1"]] * ti.abs(beta_p))) * (c2 - 1.0))
        u_p = u_r * one_minus_wp
        dp = p[P["dp"]]
        J = ti.cast(0.0, real)
        if rps > 1e-9:
            J = u_p / (rps * dp)
        KT = p[P["k0"]] + p[P["k1"]] * J + p[P["k2"]] * J * J
        X_P = (1.0 - p[P["tP"]]) * rho * rps * rps * dp * dp * dp * dp * KT

        eta = p[P["eta"]]
        kappa = p[P["kappa"]]
        slip = ti.sqrt(ti.max(u_p * u_p + 8.0 * ti.max(KT, 0.0) * rps * rps * dp * dp / PI, 0.0))
        jet = u_p + kappa * (slip - u_p)
        u_R = p[P["epsilon"]] * ti.sqrt(eta * jet * jet + (1.0 - eta) * u_p * u_p)
        beta_R = beta - p[P["lR"]] * rp
        gamma_R = p[P["gammaR_pos"]]
        if beta_R < 0.0:
            gamma_R = p[P["gammaR_neg"]]
        v_R = U * gamma_R * beta_R
        alpha_R = delta - ti.atan2(v_R, u_R)
        F_N = 0.5 * rho * p[P["area_rudder"]] * (u_R * u_R + v_R * v_R) * p[P["f_alpha"]] * ti.sin(alpha_R)
        cd = ti.cos(delta)
        X_R = -(1.0 - p[P["tR"]]) * F_N * ti.sin(delta)
        Y_R = -(1.0 + p[P["aH"]]) * F_N * cd
        N_R = -(p[P["xR"]] + p[P["aH"]] * p[P["xH"]]) * L * F_N * cd

        u_a = wind[0] * sn + wind[1] * cs - u
        v_a = wind[0] * cs - wind[1] * sn - v
        V2 = u_a * u_a + v_a * v_a
        gamma = ti.atan2(-v_a, -u_a)
        ga = ti.abs(gamma)
        sgn = ti.cast(1.0, real)
        if gamma < 0.0:
            sgn = -1.0
        cdl_af = p[P["CDl_stern"]]
        if ga < 0.5 * PI:
            cdl_af = p[P["CDl_bow"]]
        cdl = cdl_af * p[P["area_frontal"]] / p[P["area_lateral"]]
        s2 = ti.sin(2.0 * ga)
        denom = 1.0 - 0.5 * p[P["delta_B"]] * (1.0 - cdl / p[P["CDt"]]) * s2 * s2
        CX = -cdl_af * ti.cos(ga) / denom
        CY = p[P["CDt"]] * ti.sin(ga) / denom
        CN = (p[P["centroid_loa"]] - 0.18 * (ga - 0.5 * PI)) * CY
        qa = 0.5 * p[P["rho_air"]] * V2
        X_W = qa * p[P["area_frontal"]] * CX
        Y_W = -sgn * qa * p[P["area_lateral"]] * CY
        N_W = -sgn * qa * p[P["area_lateral"]] * p[P["loa"]] * CN

        m = p[P["m"]]
        mx = p[P["mx"]]
        my = p[P["my"]]
        mxg = p[P["xg_m_mass"]]
        rhs_x = X_H + X_P + X_R + X_W + m * v * r + mxg * r * r + my * v_r * r + mx * u_c_dot
        rhs_y = Y_H + Y_R + Y_W - m * u * r - mx * u_r * r + my * v_c_dot
        rhs_n = N_H + N_R + N_W - mxg * u * r
        u_dot = rhs_x * p[P["inv_m11"]]
        v_dot = p[P["i22"]] * rhs_y + p[P["i23"]] * rhs_n
        r_dot = p[P["i23"]] * rhs_y + p[P["i33"]] * rhs_n
        rate = p[P["delta_rate_max"]]
        delta_dot = ti.min(ti.max((delta_cmd - delta) / p[P["delta_tau"]], -rate), rate)
        return vec7(x_dot, y_dot, r, u_dot, v_dot, r_dot, delta_dot)

    @ti.func
    def stage(s, delta_cmd: real, rps: real, cid: ti.i32, wid: ti.i32, p: ti.template(),
              grids: ti.template(), meta: ti.template()):
        cur, grad = sample_field(grids, meta, cid, s[0], s[1])
        wind, _ = sample_field(grids, meta, wid, s[0], s[1])
        return derivatives(s, delta_cmd, rps, p, cur, grad, wind)

    @ti.func
    def rk4(s, delta_cmd: real, rps: real, cid: ti.i32, wid: ti.i32, p: ti.template(),
            grids: ti.template(), meta: ti.template(), h: real):
        """One RK4 step of h seconds; fields sampled at every stage; rudder angle clipped after the step."""
        k1 = stage(s, delta_cmd, rps, cid, wid, p, grids, meta)
        k2 = stage(s + 0.5 * h * k1, delta_cmd, rps, cid, wid, p, grids, meta)
        k3 = stage(s + 0.5 * h * k2, delta_cmd, rps, cid, wid, p, grids, meta)
        k4 = stage(s + h * k3, delta_cmd, rps, cid, wid, p, grids, meta)
        out = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        dmax = p[P["delta_max"]]
        out[6] = ti.min(ti.max(out[6], -dmax), dmax)
        return out

    @ti.func
    def is_finite(x: real) -> ti.i32:
        return (x == x) and ti.abs(x) < 1e30

    @ti.func
    def load_state(state: ti.template(), i: ti.i32) -> vec7:
        return vec7(state[i, 0], state[i, 1], state[i, 2], state[i, 3], state[i, 4], state[i, 5], state[i, 6])

    @ti.func
    def advance_one(i: ti.i32, state: ti.template(), command: ti.template(),
                    field_ids: ti.template(), p: ti.template(), grids: ti.template(),
                    meta: ti.template(), n_substeps: ti.i32, h: real):
        """Advance vessel i in place by n_substeps RK4 steps; a non-finite state or command marks it invalid."""
        if state[i, VALID] > 0.5:
            s = load_state(state, i)
            dc = command[i, 0]
            rps = command[i, 1]
            ok = is_finite(dc) and is_finite(rps)
            for k in ti.static(range(7)):
                ok = ok and is_finite(s[k])
            if ok:
                cid = field_ids[i, 0]
                wid = field_ids[i, 1]
                for _ in range(n_substeps):
                    s = rk4(s, dc, rps, cid, wid, p, grids, meta, h)
                for k in ti.static(range(7)):
                    ok = ok and is_finite(s[k])
            if ok:
                for k in ti.static(range(7)):
                    state[i, k] = s[k]
            else:
                state[i, VALID] = 0.0

    @ti.kernel
    def advance(state: ti.types.ndarray(), command: ti.types.ndarray(), field_ids: ti.types.ndarray(),
                p: ti.types.ndarray(), grids: ti.types.ndarray(), meta: ti.types.ndarray(),
                n_substeps: ti.i32, h: real):
        """Advance every vessel by n_substeps * h seconds (one control interval)."""
        for i in range(state.shape[0]):
            advance_one(i, state, command, field_ids, p, grids, meta, n_substeps, h)

    return SimpleNamespace(real=real, vec7=vec7, sample_field=sample_field, derivatives=derivatives,
                           rk4=rk4, advance_one=advance_one, advance=advance, load_state=load_state)
