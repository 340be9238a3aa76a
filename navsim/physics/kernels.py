"""Taichi kernels of the 3-DOF model: one fused kernel advances N vessels by a control interval.

The outer loop runs over vessels (parallelised by Taichi), the RK4 substep loop runs inside it, and the
force models are ``ti.func``s inlined into the kernel, so a control interval costs one kernel launch. The equations
are those of :mod:`navsim.physics.reference` (the float64 numpy check), restated for one vessel per thread.

Built per float type and set of restricted-water terms by :func:`physics_kernels` (PAPER_TERMS: the paper's
model); arrays are ``ti.ndarray``s, so one compiled kernel serves every batch size. Layouts: state (N, 8) = x, y,
psi, u, v, r, delta, valid; command (N, 2) = delta_cmd (rad), rps; field_ids (N, 3) int32 = current, wind, depth
field; params: :mod:`navsim.physics.params`; grids: :mod:`navsim.physics.samplers`; diag (N, DIAG_WIDTH).
"""

import math
from functools import cache
from types import SimpleNamespace

from navsim.physics import confined as CW  # noqa: N812
from navsim.physics.params import DC, DEPTH_COLUMNS, TABLE_OFFSET, P
from navsim.physics.samplers import depth_probes, field_samplers
from navsim.physics.squat_kernels import squat_funcs
from navsim.runtime import ti
from navsim.timing import CONTROL_INTERVAL_S

STATE_WIDTH = 8  # x, y, psi, u, v, r, delta, valid
VALID = 7
#: diag columns: the smallest under-keel clearance of the hull points (confined.UKC_POINTS: keel and bilge corners
#: at the forward and aft perpendiculars) during the last advance (m), the number of RK4 steps in which a
#: restricted-water input was limited (cumulative until reset), the depth under midship (m), the bow and stern
#: sinkage (m, + down) at the end of the last advance, the PIANC type of the section the squat used
#: (squat.SECTION_*: 0 unrestricted, 1 trench, 2 canal) and its blockage S (Römisch's squat; -1: no squat)
D_MIN_UKC, D_LIMITED, D_DEPTH, D_SINK_BOW, D_SINK_STERN, D_SECTION, D_BLOCKAGE = range(7)
DIAG_WIDTH = 7
NO_UKC = 1e9  # diag[D_MIN_UKC] of a model without under-keel clearance (the paper's)


@cache
def physics_kernels(real_name: str = "float32", terms: CW.PhysicsTerms = CW.PAPER_TERMS) -> SimpleNamespace:
    """Build (once per process, dtype and set of terms) the Taichi functions and kernels for ``real`` = f32/f64."""
    real = {"float32": ti.f32, "float64": ti.f64}[real_name]
    vec7 = ti.types.vector(7, real)
    ncol = len(DEPTH_COLUMNS)
    vecc = ti.types.vector(ncol, real)
    PI = math.pi
    G = CW.GRAVITY
    restricted = terms.restricted
    bank = terms.bank_effect
    squat = terms.squat
    resistance = terms.shallow_resistance
    sq = squat_funcs(real_name, squat)

    fields = field_samplers(real_name)
    sample_field = fields.sample_field
    sample_depth = fields.sample_depth
    probes = depth_probes(real_name)
    bank_geometry = probes.bank_geometry  # confined.bank_section
    clearance = probes.clearance  # confined.UKC_POINTS

    @ti.func
    def depth_coefficients(p: ti.template(), depth: real):
        """The depth-dependent parameters (DEPTH_COLUMNS) at ``depth`` (m): the table row interpolated in T/h;
        and 1 when the depth is below the factors' range (limited to it)."""
        c = vecc(0.0)
        limited = 0
        if ti.static(restricted):
            dtau = p[P["table_dtau"]]
            rows = ti.cast(p[P["table_rows"]], ti.i32)
            tau = p[P["draft"]] / ti.max(depth, 1e-3)
            tau_max = dtau * (rows - 1)
            if tau > tau_max:
                tau = tau_max
                limited = 1
            t = tau / dtau
            k = ti.min(ti.cast(ti.floor(t), ti.i32), rows - 2)
            f = t - k
            base = TABLE_OFFSET + k * ncol
            for j in ti.static(range(ncol)):
                c[j] = p[base + j] + f * (p[base + ncol + j] - p[base + j])
        else:
            for j in ti.static(range(ncol)):
                c[j] = p[P[DEPTH_COLUMNS[j]]]
        return c, limited

    @ti.func
    def derivatives(s, delta_cmd: real, rps: real, p: ti.template(), cur, g, wind, depth: real, c, dterms,
                    inv_d2b: real):
        """State derivative of one vessel (same equations as reference.derivatives) at the step's depth (m), its
        depth-table row ``c`` and squat and resistance terms ``dterms`` (squat_kernels.step_terms); whether a
        restricted-water input was limited (0/1), and the bow and stern sinkage (m)."""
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
        T = p[P["draft"]]
        U = ti.sqrt(u_r * u_r + v_r * v_r)
        Uc = ti.max(U, p[P["u_clamp"]])
        vp = v_r / Uc
        rp = r_r * L / Uc
        beta = ti.atan2(-v_r, u_r)

        limited = 0
        r0 = p[P["R0"]]
        sink_bow = ti.cast(0.0, real)
        sink_stern = ti.cast(0.0, real)
        if ti.static(squat):  # Römisch (1989) on the step's section (squat.romisch_squat_m)
            sink_bow, sink_stern, ls = sq.sinkage(p, U, dterms)
            limited = ti.max(limited, ls)
        if ti.static(resistance):  # Lackenby within its range, the FHR depth law below
            r0 = r0 * sq.resistance_factor(U, dterms)

        q = 0.5 * rho * L * T * U * U
        vp2 = vp * vp
        rp2 = rp * rp
        X_H = q * (-r0 + c[DC["Xvv"]] * vp2 + c[DC["Xvr"]] * vp * rp + c[DC["Xrr"]] * rp2
                   + c[DC["Xvvvv"]] * vp2 * vp2)
        Y_H = q * (c[DC["Yv"]] * vp + c[DC["Yr"]] * rp + c[DC["Yvvv"]] * vp2 * vp + c[DC["Yvvr"]] * vp2 * rp
                   + c[DC["Yvrr"]] * vp * rp2 + c[DC["Yrrr"]] * rp2 * rp)
        N_H = q * L * (c[DC["Nv"]] * vp + c[DC["Nr"]] * rp + c[DC["Nvvv"]] * vp2 * vp + c[DC["Nvvr"]] * vp2 * rp
                       + c[DC["Nvrr"]] * vp * rp2 + c[DC["Nrrr"]] * rp2 * rp)

        beta_p = beta - p[P["xP"]] * rp
        c2 = p[P["C2_neg"]]
        if beta_p > 0.0:
            c2 = p[P["C2_pos"]]
        one_minus_wp = (1.0 - c[DC["wP0"]]) * (1.0 + (1.0 - ti.exp(-p[P["C1"]] * ti.abs(beta_p))) * (c2 - 1.0))
        u_p = u_r * one_minus_wp
        dp = p[P["dp"]]
        J = ti.cast(0.0, real)
        if rps > 1e-9:
            J = u_p / (rps * dp)
        KT = p[P["k0"]] + p[P["k1"]] * J + p[P["k2"]] * J * J
        X_P = (1.0 - c[DC["tP"]]) * rho * rps * rps * dp * dp * dp * dp * KT

        eta = p[P["eta"]]
        kappa = p[P["kappa"]]
        slip = ti.sqrt(ti.max(u_p * u_p + 8.0 * ti.max(KT, 0.0) * rps * rps * dp * dp / PI, 0.0))
        jet = u_p + kappa * (slip - u_p)
        u_R = p[P["epsilon"]] * ti.sqrt(eta * jet * jet + (1.0 - eta) * u_p * u_p)
        beta_R = beta - p[P["lR"]] * rp
        gamma_R = c[DC["gammaR_pos"]]
        if beta_R < 0.0:
            gamma_R = c[DC["gammaR_neg"]]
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

        Y_B = ti.cast(0.0, real)
        N_B = ti.cast(0.0, real)
        if ti.static(bank):  # Lataire et al. (2009), confined.bank_forces; the geometry (1/d2b) is the step's
            ukc_eff = (depth - ti.max(ti.max(sink_bow, sink_stern), 0.0) - T) / T
            if ukc_eff < CW.BANK_MIN_EFFECTIVE_UKC:
                ukc_eff = CW.BANK_MIN_EFFECTIVE_UKC
                limited = 1
            tau_b = 1.0 / ukc_eff
            thrust = ti.max(rho * rps * rps * dp * dp * dp * dp * KT, 0.0)
            jet = ti.sqrt(8.0 * thrust / (rho * PI * dp * dp)) / ti.sqrt(G * L)
            qb = 0.5 * rho * U * U * L * T
            Y_B = -qb * inv_d2b * ((p[P["bank_y1"]] * jet + p[P["bank_y2"]]) * tau_b
                                   + p[P["bank_y3"]] * jet + p[P["bank_y4"]])
            N_B = qb * L * inv_d2b * tau_b * ti.max(p[P["bank_n1"]] + p[P["bank_n2"]] * U / ti.sqrt(G * L), 0.0)

        m = p[P["m"]]
        mx = p[P["mx"]]
        my = p[P["my"]]
        mxg = p[P["xg_m_mass"]]
        rhs_x = X_H + X_P + X_R + X_W + m * v * r + mxg * r * r + my * v_r * r + mx * u_c_dot
        rhs_y = Y_H + Y_R + Y_W + Y_B - m * u * r - mx * u_r * r + my * v_c_dot
        rhs_n = N_H + N_R + N_W + N_B - mxg * u * r
        u_dot = rhs_x * p[P["inv_m11"]]
        v_dot = p[P["i22"]] * rhs_y + p[P["i23"]] * rhs_n
        r_dot = p[P["i23"]] * rhs_y + p[P["i33"]] * rhs_n
        rate = p[P["delta_rate_max"]]
        delta_dot = ti.min(ti.max((delta_cmd - delta) / p[P["delta_tau"]], -rate), rate)
        return vec7(x_dot, y_dot, r, u_dot, v_dot, r_dot, delta_dot), limited, sink_bow, sink_stern

    @ti.func
    def stage(s, delta_cmd: real, rps: real, cid: ti.i32, wid: ti.i32, p: ti.template(), grids: ti.template(),
              meta: ti.template(), depth: real, c, dterms, inv_d2b: real):
        cur, grad = sample_field(grids, meta, cid, s[0], s[1])
        wind, _ = sample_field(grids, meta, wid, s[0], s[1])
        return derivatives(s, delta_cmd, rps, p, cur, grad, wind, depth, c, dterms, inv_d2b)

    @ti.func
    def midpoint_pose(s, h: real, sn: real, cs: real):
        """x, y, psi of state s (sn, cs: the sine and cosine of its heading) moved on by h/2 seconds at its own
        ground velocity and yaw rate (reference.midpoint_pose)."""
        mid = s
        mid[0] = s[0] + 0.5 * h * (s[3] * sn + s[4] * cs)
        mid[1] = s[1] + 0.5 * h * (s[3] * cs - s[4] * sn)
        mid[2] = s[2] + 0.5 * h * s[5]
        return mid

    @ti.func
    def sections(s, cid: ti.i32, p: ti.template(), grids: ti.template(), meta: ti.template(), dgrid: ti.template(),
                 dmeta: ti.template(), did: ti.i32, hold: real):
        """What the next ``hold`` seconds (at most a control interval) hold, taken at their predicted midpoint pose:
        the depth under midship (m) and its depth-table row, the bank geometry (1/d2b), the squat section (its type
        and blockage) and the squat and resistance terms of that depth (squat_kernels.step_terms); and 1 when one
        was limited."""
        inv = ti.cast(0.0, real)
        lb = 0
        mid = midpoint_pose(s, hold, ti.sin(s[2]), ti.cos(s[2]))
        depth = sample_depth(dgrid, dmeta, did, mid[0], mid[1])
        c, lc = depth_coefficients(p, depth)
        if ti.static(bank):
            cur0, _g0 = sample_field(grids, meta, cid, mid[0], mid[1])
            inv, lb = bank_geometry(mid, cur0, p, dgrid, dmeta, did)
        phi, vcr, kind, blockage, ls = sq.section(mid, p, dgrid, dmeta, did)
        dterms = sq.vec8(0.0)
        if ti.static(squat or resistance):
            dterms = sq.step_terms(p, depth, phi, vcr)
        return depth, c, inv, dterms, kind, blockage, ti.max(ti.max(lb, ls), lc)

    @ti.func
    def rk4(s, delta_cmd: real, rps: real, cid: ti.i32, wid: ti.i32, p: ti.template(), grids: ti.template(),
            meta: ti.template(), h: real, depth: real, c, dterms, inv: real):
        """One RK4 step of h seconds; current and wind sampled at every stage, the depth, its table row ``c``, the
        squat and resistance terms and the bank geometry ``inv`` (1/d2b) those :func:`sections` holds; the rudder
        angle clipped after the step. Also returns whether any stage was limited and the sinkage (bow, stern; m) of
        the last stage."""
        limited = 0
        k = vec7(0.0)  # the stages as a loop, not unrolled: the force model is compiled once, not four times
        weighted = vec7(0.0)  # k1 + 2 k2 + 2 k3 + k4
        bow, stern = ti.cast(0.0, real), ti.cast(0.0, real)
        for i in range(4):
            x = s + ti.select(i == 3, h, 0.5 * h) * k  # k = 0 at i = 0: x = s
            k, lim, bow, stern = stage(x, delta_cmd, rps, cid, wid, p, grids, meta, depth, c, dterms, inv)
            weighted += ti.select(i == 0 or i == 3, 1.0, 2.0) * k
            limited = ti.max(limited, lim)
        out = s + (h / 6.0) * weighted
        dmax = p[P["delta_max"]]
        out[6] = ti.min(ti.max(out[6], -dmax), dmax)
        return out, limited, bow, stern

    @ti.func
    def is_finite(x: real) -> ti.i32:
        return (x == x) and ti.abs(x) < 1e30

    @ti.func
    def load_state(state: ti.template(), i: ti.i32) -> vec7:
        return vec7(state[i, 0], state[i, 1], state[i, 2], state[i, 3], state[i, 4], state[i, 5], state[i, 6])

    @ti.func
    def advance_one(i: ti.i32, state: ti.template(), command: ti.template(),
                    field_ids: ti.template(), p: ti.template(), grids: ti.template(),
                    meta: ti.template(), dgrid: ti.template(), dmeta: ti.template(), diag: ti.template(),
                    n_substeps: ti.i32, h: real):
        """Advance vessel i in place by n_substeps RK4 steps; a non-finite state or command marks it invalid.
        In restricted water diag[i] gets the smallest UKC of the steps (keel and bilge corners at both
        perpendiculars) and counts limited steps."""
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
                did = field_ids[i, 2]
                min_ukc = ti.cast(NO_UKC, real)
                n_limited = 0
                bow = ti.cast(0.0, real)
                stern = ti.cast(0.0, real)
                depth, inv, kind, blockage, lim_sections = ti.cast(0.0, real), ti.cast(0.0, real), \
                    ti.cast(-1.0, real), ti.cast(-1.0, real), 0
                c, _ = depth_coefficients(p, depth)  # the paper's model: the vector's own, for every step
                dterms = sq.vec8(0.0)
                hold_steps = ti.max(ti.cast(CONTROL_INTERVAL_S / h + 0.5, ti.i32), 1)  # steps of one hold
                for step in range(n_substeps):
                    if ti.static(restricted):  # held over a control interval (reference.section_hold_steps)
                        if step % hold_steps == 0:
                            depth, c, inv, dterms, kind, blockage, lim_sections = sections(
                                s, cid, p, grids, meta, dgrid, dmeta, did, ti.min(hold_steps, n_substeps - step) * h)
                    s, lim, bow, stern = rk4(s, dc, rps, cid, wid, p, grids, meta, h, depth, c, dterms, inv)
                    if ti.static(restricted):
                        min_ukc = ti.min(min_ukc, clearance(s, p, dgrid, dmeta, did, bow, stern, ti.sin(s[2]),
                                                            ti.cos(s[2])))
                        n_limited += ti.max(lim, lim_sections)
                if ti.static(restricted):
                    diag[i, D_MIN_UKC] = min_ukc
                    diag[i, D_LIMITED] += ti.cast(n_limited, real)
                    diag[i, D_DEPTH] = sample_depth(dgrid, dmeta, did, s[0], s[1])
                    diag[i, D_SINK_BOW] = bow
                    diag[i, D_SINK_STERN] = stern
                    diag[i, D_SECTION] = kind
                    diag[i, D_BLOCKAGE] = blockage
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
                dgrid: ti.types.ndarray(), dmeta: ti.types.ndarray(), diag: ti.types.ndarray(),
                n_substeps: ti.i32, h: real):
        """Advance every vessel by n_substeps * h seconds (one control interval)."""
        for i in range(state.shape[0]):
            advance_one(i, state, command, field_ids, p, grids, meta, dgrid, dmeta, diag, n_substeps, h)

    @ti.kernel
    def advance_serial(state: ti.types.ndarray(), command: ti.types.ndarray(), field_ids: ti.types.ndarray(),
                       p: ti.types.ndarray(), grids: ti.types.ndarray(), meta: ti.types.ndarray(),
                       dgrid: ti.types.ndarray(), dmeta: ti.types.ndarray(), diag: ti.types.ndarray(),
                       n_substeps: ti.i32, h: real):
        """:func:`advance` as one serial loop (no thread-pool dispatch; navsim.runtime.serial_launch)."""
        ti.loop_config(serialize=True)
        for i in range(state.shape[0]):
            advance_one(i, state, command, field_ids, p, grids, meta, dgrid, dmeta, diag, n_substeps, h)

    return SimpleNamespace(real=real, vec7=vec7, terms=terms, sample_field=sample_field, sample_depth=sample_depth,
                           bank_geometry=bank_geometry, squat_section=sq.section, derivatives=derivatives, rk4=rk4,
                           advance_one=advance_one,
                           advance=advance, advance_serial=advance_serial,
                           load_state=load_state)
