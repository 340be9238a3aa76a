"""How the bank-effect coefficients of :mod:`navsim.physics.confined` were obtained (run: ``python -m
navsim.physics.bank_fit``; ``tests/test_confined.py`` checks that the constants equal what this prints).

Fits the form of Lataire, Vantorre & Eloot (2009, eqs. 18-19) to MASHCON 2009 captive tests H and F
(xi_Y2, xi_Y4, xi_N1) and van Hoydonck et al. (2019) KVLCC2 quay-wall data (xi_Y1; xi_Y3 = 0). Everything is
non-dimensional with 1/2 rho V^2 L T (and L^2 T). The tests, tank geometry and assumptions: see
docs/design_notes.md, "How the bank-effect coefficients were obtained".
"""

from __future__ import annotations

import math

import numpy as np

from navsim.physics import confined as C  # noqa: N812

# (name, B, L_pp, T, h, V (m/s), ship centreline y (m), wall y (m, + = starboard), slope run/rise (0: vertical),
#  far wall y (m), Y (N, + starboard), N (N m, + bow to starboard)); the model test values as published
MASHCON_TESTS = (
    ("H", 0.530, 4.01, 0.149, 0.163, 0.4578, 1.965, 2.830, 0.0, -3.5, -2.545, -6.959),
    ("F", 0.530, 4.01, 0.180, 0.360, 0.8012, 1.435, 2.230, 3.0, -3.5, 1.648, -1.804),
)
# KVLCC2 quay wall (van Hoydonck et al. 2019, as transcribed in the pi-BEM repository's data): B, L, T, h, V,
# ship y, wall y (to port here), far y, Y' bare, Y' propelled; the full-scale speed (kn) for the jet Froude number
QUAY_WALL = dict(B=0.7733, L=4.267, T=0.2776, h=0.3744, V=0.356, y_ship=-1.7269, y_wall=-2.7, y_far=3.5,
                 Y_bare=0.0304, Y_propelled=0.0478, full_scale_kn=6.0)
RHO_TANK = 1000.0


def _section(B, T, h, V, y_ship, y_wall, slope, y_far):
    """1/d2b and T/(h - T) of a tank with a bank at y_wall (vertical or sloped, surface piercing) and a far wall."""
    reach = C.bank_reach_m(B, V, h)
    offsets = C.bank_offsets_m(reach)
    side = np.sign(y_wall - y_ship)

    def depth(y):  # y in tank axes
        to_wall = (y_wall - y) * side  # > 0 on the water side of the bank's toe
        bank = h if slope == 0.0 else np.clip(h + to_wall / slope, 0.0, h)
        d = np.where(to_wall > 0, h, bank if slope else 0.0)
        beyond_far = (y - y_far) * side < 0
        return np.where(beyond_far, 0.0, d)

    stbd = depth(y_ship + offsets)
    port = depth(y_ship - offsets)
    sec = C.bank_section(port, stbd, reach, B, T)
    tau, _ = C.bank_depth_term(h, 0.0, T)
    return float(sec.inv_d2b), float(tau), bool(sec.limited)


def _kvlcc2_jet_froude(full_scale_kn: float, depth_to_draft: float) -> float:
    """Fr_VT of the self-propelled KVLCC2 at the given speed and h/T (thrust = resistance / (1 - t_P))."""
    from navsim.physics.params import P, build_params, equilibrium_rps
    from navsim.vessels import load_vessel

    v = load_vessel("kvlcc2")
    speed = full_scale_kn * 1852.0 / 3600.0
    p = build_params(v, depth_to_draft * v.draft_m)
    n = equilibrium_rps(p, speed)
    up = speed * (1.0 - p[P["wP0"]])
    j = up / (n * p[P["dp"]])
    thrust = p[P["rho"]] * n * n * p[P["dp"]] ** 4 * (p[P["k0"]] + p[P["k1"]] * j + p[P["k2"]] * j * j)
    return float(C.jet_froude(thrust, p[P["rho"]], p[P["dp"]], v.lpp_m))


def fit() -> dict[str, float]:
    """The coefficients xi_Y1..xi_Y4, xi_N1 from the tests above (see module doc)."""
    rows = []
    for name, B, L, T, h, V, y, wall, slope, far, Y, N in MASHCON_TESTS:
        inv, tau, limited = _section(B, T, h, V, y, wall, slope, far)
        q = 0.5 * RHO_TANK * V * V * L * T
        rows.append((name, inv, tau, Y / q, N / (q * L), limited))
    # sway, propeller stopped: Y' = -(1/d2b) (xi_Y2 tau + xi_Y4), two equations
    a = np.array([[-inv * tau, -inv] for _, inv, tau, _, _, _ in rows])
    b = np.array([yp for _, _, _, yp, _, _ in rows])
    xi_y2, xi_y4 = np.linalg.solve(a, b)
    xi_n1 = float(np.mean([npr / (inv * tau) for _, inv, tau, _, npr, _ in rows]))
    qw = QUAY_WALL
    inv, tau, _ = _section(qw["B"], qw["T"], qw["h"], qw["V"], qw["y_ship"], qw["y_wall"], 0.0, qw["y_far"])
    bare = xi_y2 * tau + xi_y4
    jet = _kvlcc2_jet_froude(qw["full_scale_kn"], qw["h"] / qw["T"])
    xi_y1 = (qw["Y_propelled"] / qw["Y_bare"] - 1.0) * bare / (jet * tau)
    return {"BANK_XI_Y1": float(xi_y1), "BANK_XI_Y2": float(xi_y2), "BANK_XI_Y3": 0.0,
            "BANK_XI_Y4": float(xi_y4), "BANK_XI_N1": xi_n1}


def comparison() -> list[dict[str, float | str]]:
    """Model against the tests (with the fitted constants of :mod:`confined`): what the closing note shows."""
    out = []
    xi = (C.BANK_XI_Y1, C.BANK_XI_Y2, C.BANK_XI_Y3, C.BANK_XI_Y4, C.BANK_XI_N1)
    for name, B, L, T, h, V, y, wall, slope, far, Y, N in MASHCON_TESTS:
        inv, tau, limited = _section(B, T, h, V, y, wall, slope, far)
        q = 0.5 * RHO_TANK * V * V * L * T
        ys, ns = C.bank_forces(inv, tau, 0.0, V, RHO_TANK, L, T, xi)
        out.append({"test": f"MASHCON {name}", "inv_d2b": inv, "Y_measured": Y / q, "Y_model": float(ys) / q,
                    "N_measured": N / (q * L), "N_model": float(ns) / (q * L)})
    qw = QUAY_WALL
    inv, tau, _ = _section(qw["B"], qw["T"], qw["h"], qw["V"], qw["y_ship"], qw["y_wall"], 0.0, qw["y_far"])
    q = 0.5 * RHO_TANK * qw["V"] ** 2 * qw["L"] * qw["T"]
    jet = _kvlcc2_jet_froude(qw["full_scale_kn"], qw["h"] / qw["T"])
    for label, fr, measured in (("bare", 0.0, qw["Y_bare"]), ("propelled", jet, qw["Y_propelled"])):
        ys, _ = C.bank_forces(inv, tau, fr, qw["V"], RHO_TANK, qw["L"], qw["T"], xi)
        out.append({"test": f"KVLCC2 quay wall 0.758 B {label}", "inv_d2b": inv,
                    "Y_measured": -measured * math.copysign(1.0, inv), "Y_model": float(ys) / q,
                    "N_measured": float("nan"), "N_model": float("nan")})
    return out


if __name__ == "__main__":  # pragma: no cover - a report
    for key, value in fit().items():
        print(f"{key} = {value:.6g}")
    for row in comparison():
        print(row)
