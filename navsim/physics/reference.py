"""Plain-numpy float64 reference of the 3-DOF model: an independent check of the Taichi kernel.

Vectorised over N vessels; it implements the same equations as :mod:`navsim.physics.kernels`, written
separately from them. State columns (``STATE_COLUMNS``): x (m, east), y (m, north), psi (rad, heading
clockwise from north), u (m/s, surge), v (m/s, sway to starboard, at midship), r (rad/s, yaw rate, clockwise
positive), delta (rad, effective rudder angle, positive = starboard turn).

Equations (the MMG standard method of Yasukawa & Yoshimura 2015, J. Mar. Sci. Technol. 20:37-52, with current
entering through the relative velocity as in Fossen 2021, Handbook of Marine Craft Hydrodynamics and Motion
Control; the paper's Eq. 4 with Y_rdot = 0 as in MMG):
    (M_RB + M_A) nu_dot = F_H(nu_r) + F_P(nu_r) + F_R(nu_r) + F_W(nu) - C_RB(nu) nu - C_A(nu_r) nu_r + M_A nu_c_dot
with nu_r = nu - nu_c the velocity relative to the water, the rigid-body terms in ground velocity and
nu_c_dot = (r v_c, -r u_c) + R^T (grad V_c . [x_dot, y_dot]) for a spatially varying current.
"""

from __future__ import annotations

import numpy as np

from navsim.fields.grid import FieldSet
from navsim.physics import confined as CW  # noqa: N812
from navsim.physics import squat as SQ  # noqa: N812
from navsim.physics.params import DC, DEPTH_COLUMNS, TABLE_OFFSET, P
from navsim.physics.reference_probes import (
    DepthAt,
    bank_geometry,
    clearance,
    depth_sampler,
    midpoint_pose,
    section_hold_steps,
    sections,
    squat_section,
)

STATE_COLUMNS = ("x", "y", "psi", "u", "v", "r", "delta")
N_STATE = len(STATE_COLUMNS)

__all__ = ["STATE_COLUMNS", "N_STATE", "DepthAt", "advance", "bank_geometry", "clearance", "depth_coefficients",
           "depth_sampler", "derivatives", "midpoint_pose", "model", "rk4_step", "section_hold_steps", "sections",
           "squat_section", "wind_forces"]


def depth_coefficients(params: np.ndarray, depth_m: np.ndarray, restricted: bool) -> tuple[np.ndarray, np.ndarray]:
    """The depth-dependent parameters (N, len(DEPTH_COLUMNS)) at ``depth_m``: the vector's own (nominal depth)
    in the paper's model, else the depth table interpolated in T/h; and whether the depth was below its range."""
    p = params
    n = np.shape(depth_m)[0]
    if not restricted:
        return np.tile([p[P[name]] for name in DEPTH_COLUMNS], (n, 1)), np.zeros(n, dtype=bool)
    rows, dtau = int(p[P["table_rows"]]), p[P["table_dtau"]]
    table = p[TABLE_OFFSET:TABLE_OFFSET + rows * len(DEPTH_COLUMNS)].reshape(rows, -1)
    tau = p[P["draft"]] / np.maximum(depth_m, 1e-3)
    limited = tau > dtau * (rows - 1)
    t = np.minimum(tau, dtau * (rows - 1)) / dtau
    k = np.minimum(np.floor(t).astype(np.int64), rows - 2)
    f = (t - k)[:, None]
    return table[k] + f * (table[k + 1] - table[k]), limited


def derivatives(
    state: np.ndarray,
    delta_cmd: np.ndarray,
    rps: np.ndarray,
    params: np.ndarray,
    current: np.ndarray,
    current_grad: np.ndarray,
    wind: np.ndarray,
    *,
    terms: CW.PhysicsTerms = CW.PAPER_TERMS,
    depth_at: DepthAt | None = None,
) -> np.ndarray:
    """Time derivative of the state (N, 7) given the current (N,2), its gradient (N,2,2) and wind (N,2).

    With restricted-water ``terms`` on, ``depth_at(x, y)`` (m, arrays) is the bathymetry."""
    return model(state, delta_cmd, rps, params, current, current_grad, wind, terms=terms, depth_at=depth_at)["rate"]


def model(
    state: np.ndarray,
    delta_cmd: np.ndarray,
    rps: np.ndarray,
    params: np.ndarray,
    current: np.ndarray,
    current_grad: np.ndarray,
    wind: np.ndarray,
    *,
    terms: CW.PhysicsTerms = CW.PAPER_TERMS,
    depth_at: DepthAt | None = None,
    bank: tuple[np.ndarray, np.ndarray] | None = None,
    section: SQ.SquatSection | None = None,
    depth: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The force terms (N; hull X_H.., propeller, rudder, wind, bank: N and N m), sinkage (m), the squat section's
    PIANC type and blockage, the limited flag and ``rate``, the state derivative (N, 7): the whole model of one
    evaluation. ``bank``: the (1/d2b, limited) of :func:`bank_geometry` to use (the control interval's),
    ``section``: the :func:`squat_section` to use (the interval's), ``depth``: the depth (m) to use (the
    interval's); default: this state's."""
    p = params
    x_, y_, psi, u, v, r, delta = (state[:, k] for k in range(N_STATE))
    sn, cs = np.sin(psi), np.cos(psi)

    # kinematics (x east, y north, psi clockwise from north)
    x_dot = u * sn + v * cs
    y_dot = u * cs - v * sn

    # current in body axes, its rate of change seen by the ship, its rotation along the hull
    ce, cn = current[:, 0], current[:, 1]
    u_c = ce * sn + cn * cs
    v_c = ce * cs - cn * sn
    g = current_grad
    a_e = g[:, 0, 0] * x_dot + g[:, 0, 1] * y_dot
    a_n = g[:, 1, 0] * x_dot + g[:, 1, 1] * y_dot
    u_c_dot = r * v_c + a_e * sn + a_n * cs
    v_c_dot = -r * u_c + a_e * cs - a_n * sn
    dvc_dxi_e = g[:, 0, 0] * sn + g[:, 0, 1] * cs  # derivative along the hull axis of the east component
    dvc_dxi_n = g[:, 1, 0] * sn + g[:, 1, 1] * cs
    r_c = (dvc_dxi_e * cs - dvc_dxi_n * sn) * p[P["current_yaw_gradient"]]

    u_r, v_r, r_r = u - u_c, v - v_c, r - r_c
    L, d, rho = p[P["lpp"]], p[P["draft"]], p[P["rho"]]
    U = np.sqrt(u_r**2 + v_r**2)
    Uc = np.maximum(U, p[P["u_clamp"]])
    vp = v_r / Uc
    rp = r_r * L / Uc
    beta = np.arctan2(-v_r, u_r)

    # restricted water: the local depth sets the factors, the squat and the resistance (navsim.physics.confined)
    n = len(u)
    restricted = terms.restricted
    if depth is None:
        depth = depth_at(x_, y_) if restricted and depth_at is not None else np.full(n, np.inf)
    c, limited = depth_coefficients(p, depth, restricted)
    r0 = np.full(n, p[P["R0"]])
    sink_bow = sink_stern = np.zeros(n)
    kind = blockage = np.full(n, -1.0)
    if restricted:
        if terms.squat and depth_at is not None:  # Römisch (1989) on the PIANC section across the ship
            if section is None:
                section = squat_section(state, params, depth_at)
            kind, blockage = section.kind.astype(np.float64), section.blockage
            beam = p[P["beam"]]
            cb = p[P["romisch_cf"]] ** 0.5 * L / (SQ.ROMISCH_CF * beam)
            sink_bow, sink_stern, fast = SQ.romisch_squat_m(U, depth, section.phi, section.canal_speed_mps, L, beam,
                                                            d, cb)
            limited = limited | fast | section.limited
        if terms.shallow_resistance:
            r0 = r0 * CW.shallow_resistance_factor(U, depth, p[P["midship_area"]], d)

    # hull (MMG, at midship); scaled by the true U^2
    col = {name: c[:, DC[name]] for name in DEPTH_COLUMNS}
    q = 0.5 * rho * L * d * U**2
    X_H = q * (-r0 + col["Xvv"] * vp**2 + col["Xvr"] * vp * rp + col["Xrr"] * rp**2 + col["Xvvvv"] * vp**4)
    Y_H = q * (col["Yv"] * vp + col["Yr"] * rp + col["Yvvv"] * vp**3 + col["Yvvr"] * vp**2 * rp
               + col["Yvrr"] * vp * rp**2 + col["Yrrr"] * rp**3)
    N_H = q * L * (col["Nv"] * vp + col["Nr"] * rp + col["Nvvv"] * vp**3 + col["Nvvr"] * vp**2 * rp
                   + col["Nvrr"] * vp * rp**2 + col["Nrrr"] * rp**3)

    # propeller: wake changes with the drift at the propeller, J from the through-water surge
    beta_p = beta - p[P["xP"]] * rp
    c2 = np.where(beta_p > 0, p[P["C2_pos"]], p[P["C2_neg"]])
    one_minus_wp = (1.0 - col["wP0"]) * (1.0 + (1.0 - np.exp(-p[P["C1"]] * np.abs(beta_p))) * (c2 - 1.0))
    u_p = u_r * one_minus_wp
    dp = p[P["dp"]]
    n_safe = np.where(rps > 1e-9, rps, 1.0)
    J = np.where(rps > 1e-9, u_p / (n_safe * dp), 0.0)
    KT = p[P["k0"]] + p[P["k1"]] * J + p[P["k2"]] * J**2
    X_P = (1.0 - col["tP"]) * rho * rps**2 * dp**4 * KT

    # rudder (Yasukawa & Yoshimura 2015 u_R multiplied through by J, so it has no 1/J singularity at u -> 0)
    eta, kappa = p[P["eta"]], p[P["kappa"]]
    slip = np.sqrt(np.maximum(u_p**2 + 8.0 * np.maximum(KT, 0.0) * rps**2 * dp**2 / np.pi, 0.0))
    u_R = p[P["epsilon"]] * np.sqrt(eta * (u_p + kappa * (slip - u_p)) ** 2 + (1.0 - eta) * u_p**2)
    beta_R = beta - p[P["lR"]] * rp
    gamma_R = np.where(beta_R < 0, col["gammaR_neg"], col["gammaR_pos"])
    v_R = U * gamma_R * beta_R
    alpha_R = delta - np.arctan2(v_R, u_R)
    F_N = 0.5 * rho * p[P["area_rudder"]] * (u_R**2 + v_R**2) * p[P["f_alpha"]] * np.sin(alpha_R)
    X_R = -(1.0 - p[P["tR"]]) * F_N * np.sin(delta)
    Y_R = -(1.0 + p[P["aH"]]) * F_N * np.cos(delta)
    N_R = -(p[P["xR"]] + p[P["aH"]] * p[P["xH"]]) * L * F_N * np.cos(delta)

    X_W, Y_W, N_W = wind_forces(params, psi, u, v, wind)

    # bank effect (Lataire et al. 2009): the section through midship, perpendicular to the heading
    Y_B = N_B = np.zeros(n)
    if restricted and terms.bank_effect:
        if bank is None:
            bank = bank_geometry(state, current, params, depth_at)
        inv_d2b, bank_limited = bank
        tau_b, shallow = CW.bank_depth_term(depth, np.maximum(sink_bow, sink_stern), d)
        limited = limited | bank_limited | shallow
        jet = CW.jet_froude(rho * rps**2 * dp**4 * KT, rho, dp, L)
        xi = (p[P["bank_y1"]], p[P["bank_y2"]], p[P["bank_y3"]], p[P["bank_y4"]], p[P["bank_n1"]],
              p[P["bank_n2"]])
        Y_B, N_B = CW.bank_forces(inv_d2b, tau_b, jet, U, rho, L, d, xi)
    else:
        inv_d2b = np.zeros(n)

    # equations of motion
    m, mx, my, mxg = p[P["m"]], p[P["mx"]], p[P["my"]], p[P["xg_m_mass"]]
    rhs_x = X_H + X_P + X_R + X_W + m * v * r + mxg * r**2 + my * v_r * r + mx * u_c_dot
    rhs_y = Y_H + Y_R + Y_W + Y_B - m * u * r - mx * u_r * r + my * v_c_dot
    rhs_n = N_H + N_R + N_W + N_B - mxg * u * r
    u_dot = rhs_x * p[P["inv_m11"]]
    v_dot = p[P["i22"]] * rhs_y + p[P["i23"]] * rhs_n
    r_dot = p[P["i23"]] * rhs_y + p[P["i33"]] * rhs_n

    # steering gear: first-order lag, rate limited
    delta_dot = np.clip((delta_cmd - delta) / p[P["delta_tau"]], -p[P["delta_rate_max"]], p[P["delta_rate_max"]])

    rate = np.stack([x_dot, y_dot, r, u_dot, v_dot, r_dot, delta_dot], axis=1)
    return {"rate": rate, "X_H": X_H, "Y_H": Y_H, "N_H": N_H, "X_P": X_P, "X_R": X_R, "Y_R": Y_R, "N_R": N_R,
            "X_W": X_W, "Y_W": Y_W, "N_W": N_W, "Y_B": Y_B, "N_B": N_B, "inv_d2b": inv_d2b, "depth": depth,
            "sinkage_bow": sink_bow, "sinkage_stern": sink_stern, "squat_section": kind, "blockage": blockage,
            "limited": limited,
            "thrust": rho * rps**2 * dp**4 * KT}


def wind_forces(params: np.ndarray, psi: np.ndarray, u: np.ndarray, v: np.ndarray, wind: np.ndarray):
    """Blendermann (1994) wind forces X, Y (N) and moment N (N m) on the ship, body axes.

    The apparent wind is formed from the ship's *ground* velocity (u, v) and the air velocity ``wind``
    (N, 2) east/north m/s. A wind from starboard pushes the ship to port (Y < 0).
    """
    p = params
    sn, cs = np.sin(psi), np.cos(psi)
    we, wn = wind[:, 0], wind[:, 1]
    u_a = we * sn + wn * cs - u
    v_a = we * cs - wn * sn - v
    V2 = u_a**2 + v_a**2
    gamma = np.arctan2(-v_a, -u_a)  # angle the wind comes from, from the bow, + from starboard
    ga = np.abs(gamma)
    sgn = np.where(gamma >= 0, 1.0, -1.0)
    cdl_af = np.where(ga < 0.5 * np.pi, p[P["CDl_bow"]], p[P["CDl_stern"]])
    cdl = cdl_af * p[P["area_frontal"]] / p[P["area_lateral"]]
    denom = 1.0 - 0.5 * p[P["delta_B"]] * (1.0 - cdl / p[P["CDt"]]) * np.sin(2.0 * ga) ** 2
    CX = -cdl_af * np.cos(ga) / denom
    CY = p[P["CDt"]] * np.sin(ga) / denom
    CN = (p[P["centroid_loa"]] - 0.18 * (ga - 0.5 * np.pi)) * CY
    qa = 0.5 * p[P["rho_air"]] * V2
    X_W = qa * p[P["area_frontal"]] * CX
    Y_W = -sgn * qa * p[P["area_lateral"]] * CY
    N_W = -sgn * qa * p[P["area_lateral"]] * p[P["loa"]] * CN
    return X_W, Y_W, N_W


def rk4_step(
    state: np.ndarray,
    delta_cmd: np.ndarray,
    rps: np.ndarray,
    params: np.ndarray,
    fields: FieldSet,
    current_ids: np.ndarray,
    wind_ids: np.ndarray,
    dt: float,
    *,
    terms: CW.PhysicsTerms = CW.PAPER_TERMS,
    bathymetry: FieldSet | None = None,
    depth_ids: np.ndarray | None = None,
    last_stage: dict | None = None,
    held: tuple | None = None,
) -> np.ndarray:
    """One classical RK4 step of ``dt`` seconds; current and wind sampled at every stage's position; ``held``: the
    (bank, section, depth) of the control interval (:func:`sections`; default: this step's, as an interval of one
    step). ``last_stage`` (a dict) is updated with the :func:`model` terms of the fourth stage (its sinkage is the
    kernel's)."""
    depth_at = depth_sampler(bathymetry, depth_ids, len(state), params[P["draft"]])
    held = held if held is not None else sections(state, params, fields, current_ids, dt, terms, depth_at)
    bank, section, depth = held

    def f(s: np.ndarray) -> np.ndarray:
        cur, grad = fields.sample_numpy(current_ids, s[:, 0], s[:, 1])
        wind, _ = fields.sample_numpy(wind_ids, s[:, 0], s[:, 1])
        terms_out = model(s, delta_cmd, rps, params, cur, grad, wind, terms=terms, depth_at=depth_at, bank=bank,
                          section=section, depth=depth)
        if last_stage is not None:
            last_stage.update(terms_out)
        return terms_out["rate"]

    k1 = f(state)
    k2 = f(state + 0.5 * dt * k1)
    k3 = f(state + 0.5 * dt * k2)
    k4 = f(state + dt * k3)
    out = state + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    dmax = params[P["delta_max"]]
    out[:, 6] = np.clip(out[:, 6], -dmax, dmax)
    return out


def advance(
    state: np.ndarray,
    delta_cmd: np.ndarray,
    rps: np.ndarray,
    params: np.ndarray,
    fields: FieldSet,
    current_ids: np.ndarray,
    wind_ids: np.ndarray,
    dt: float,
    n_substeps: int,
    *,
    terms: CW.PhysicsTerms = CW.PAPER_TERMS,
    bathymetry: FieldSet | None = None,
    depth_ids: np.ndarray | None = None,
    diagnostics: dict | None = None,
) -> np.ndarray:
    """``n_substeps`` RK4 steps of ``dt`` (one control interval when n_substeps * dt = 10 s), the depth, the bank
    geometry and the squat section held over each control interval (:func:`sections`, :func:`section_hold_steps`,
    as the kernel). In restricted water
    ``diagnostics`` (a dict) gets the kernel's diag: ``min_ukc_m`` (the smallest of :func:`clearance` after each
    step, with the sinkage of its fourth stage), ``depth_m`` (under midship) and the last ``sinkage_bow_m`` /
    ``sinkage_stern_m`` (N,)."""
    s = np.array(state, dtype=np.float64, copy=True)
    depth_at = depth_sampler(bathymetry, depth_ids, len(s), params[P["draft"]]) if terms.restricted else None
    last: dict = {}
    min_ukc = np.full(len(s), np.inf)
    hold_steps = section_hold_steps(dt)
    for step in range(n_substeps):
        if step % hold_steps == 0:
            held = sections(s, params, fields, current_ids, min(hold_steps, n_substeps - step) * dt, terms, depth_at)
        s = rk4_step(s, delta_cmd, rps, params, fields, current_ids, wind_ids, dt, terms=terms,
                     bathymetry=bathymetry, depth_ids=depth_ids, last_stage=last, held=held)
        if depth_at is not None:
            min_ukc = np.minimum(min_ukc, clearance(s, params, depth_at, last["sinkage_bow"],
                                                    last["sinkage_stern"]).min(axis=1))
    if diagnostics is not None and depth_at is not None:
        diagnostics.update(min_ukc_m=min_ukc, depth_m=depth_at(s[:, 0], s[:, 1]), sinkage_bow_m=last["sinkage_bow"],
                           sinkage_stern_m=last["sinkage_stern"])
    return s

