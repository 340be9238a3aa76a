"""Restricted-water terms: bank suction, squat and under-keel clearance, shallow-water resistance.

The float64 numpy formulas here are the reference of the Taichi kernel (:mod:`navsim.physics.kernels`), which
restates them for one vessel per thread; every constant is defined once, here, with its source beside it.
Axes as in the rest of the physics: y to starboard, N positive bow to starboard; depths in m, speeds in m/s.

Bank effect: Lataire, Vantorre & Eloot (2009), "Systematic model tests on ship-bank interaction effects",
MASHCON 1, Antwerp, pp. 9-22 (eq. numbers below are that paper's). The water of the cross-section through
midship is weighted by w = exp(-3|y|/y_infl - |z|/(3T)) (eqs. 5-8) with the horizontal reach
y_infl = B (5 Fnh + 5) (eq. 2); the side weights give the distance-to-bank parameter 1/d2b (eq. 12, non-
dimensional; < 0 when the nearer bank is to starboard). The sway force and yaw moment are linear in 1/d2b
(eqs. 18-19). The paper does not list its coefficients (xi); ours are fitted in ``BANK_*`` below.

Squat: Römisch's (1989) bow and stern sinkage on the PIANC Report 121 (2014) channel type (unrestricted, trench,
canal) and blockage of the section across the ship, sampled from the depth field (``squat_section``,
``romisch_squat_m`` and their constants below). ICORELS (1980) bow squat and Tuck's (1966) mid-ship sinkage
(``squat_m``) stay as an open-water cross-check.

Shallow-water resistance: Lackenby (1963), as in ITTC Recommended Procedure 7.5-04-01-01.2 (2014, speed trial
analysis), dV/V = 0.1242 (A_x/h^2 - 0.05) + 1 - sqrt(tanh(g h / V^2)), the resistance at a given speed rising by
1 / (1 - dV/V)^2 (our reading), used only inside its range; below it the FHR KVLCC2 depth law
(``shallow_resistance_factor``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GRAVITY = 9.80665  # m/s^2, standard gravity

# --- the terms a simulator can switch on (all on: the restricted-water model; all off: the paper's model)
TERM_NAMES = ("depth_field", "very_shallow_factors", "bank_effect", "squat", "shallow_resistance")


@dataclass(frozen=True)
class PhysicsTerms:
    """Which restricted-water terms the physics includes (each can be turned off: ``--set NAME=false``).

    depth_field: the local depth of the channel's bathymetry, once per RK4 step (off: the channel's one nominal
        depth, as in the paper). very_shallow_factors: the shallow-water factors continued below h/T = 1.2
        down to 1.05 (off: clamped at 1.2, the paper-era model). bank_effect: Lataire et al. (2009) bank sway
        force and yaw moment. squat: Römisch's bow and stern sinkage on the PIANC section type (off: the static
        draft for the UKC). shallow_resistance: the shallow-water resistance increase (shallow_resistance_factor).
    """

    depth_field: bool = True
    very_shallow_factors: bool = True
    bank_effect: bool = True
    squat: bool = True
    shallow_resistance: bool = True

    @property
    def restricted(self) -> bool:
        """True when the kernel needs the depth table and the bathymetry (any term on)."""
        return any(getattr(self, name) for name in TERM_NAMES)

    def as_dict(self) -> dict[str, bool]:
        return {name: bool(getattr(self, name)) for name in TERM_NAMES}


#: every term off: the model of the paper (one depth per channel, factors clamped at h/T = 1.2)
PAPER_TERMS = PhysicsTerms(False, False, False, False, False)
RESTRICTED_TERMS = PhysicsTerms()

# --- shallow-water factor range
#: the paper-era clamp of the shallow-water factors (Taimuri et al. 2020 regressions; see params.py)
PAPER_MIN_DEPTH_TO_DRAFT = 1.2
#: the smallest h/T the continued factors are used at; below it they are limited (and the step counted)
VERY_SHALLOW_MIN_DEPTH_TO_DRAFT = 1.05
#: rows of the depth table, uniform in T/h from 0 (deep) to 1 / (the smallest h/T)
DEPTH_TABLE_ROWS = 128


def kijima_sway_factor(depth_to_draft: float, block_coefficient: float, beam_to_draft: float) -> float:
    """Kijima et al. (1990) shallow-water factor of Y'_v: 1/(1 - T/h)^(0.4 C_B B/T) - T/h."""
    th = 1.0 / depth_to_draft
    return (1.0 - th) ** (-0.4 * block_coefficient * beam_to_draft) - th


def kijima_yaw_factor(depth_to_draft: float, draft_to_length: float) -> float:
    """Kijima et al. (1990) shallow-water factor of N'_r: 1/(1 - T/h)^(1.5 - 14.28 T/L) - T/h."""
    th = 1.0 / depth_to_draft
    return (1.0 - th) ** (-(1.5 - 14.28 * draft_to_length)) - th


# --- squat (PIANC 121: ICORELS bow; Tuck mid-ship)
ICORELS_BOW_COEFFICIENT = 2.4  # ICORELS (1980), PIANC 121 (2014)
TUCK_MIDSHIP_COEFFICIENT = 1.46  # Tuck (1966), mid-ship sinkage
#: Fnh above which the squat formulas are limited (and the step counted): PIANC 121 gives nothing past it
SQUAT_MAX_DEPTH_FROUDE = 0.7


def squat_m(speed_mps, depth_m, volume_m3: float, lpp_m: float):
    """(bow, mid-ship, stern) sinkage (m, + down) and whether Fnh was limited, at through-water ``speed_mps``."""
    speed = np.asarray(speed_mps, dtype=np.float64)
    depth = np.asarray(depth_m, dtype=np.float64)
    fnh = speed / np.sqrt(GRAVITY * np.maximum(depth, 1e-3))
    limited = fnh > SQUAT_MAX_DEPTH_FROUDE
    fnh = np.minimum(fnh, SQUAT_MAX_DEPTH_FROUDE)
    shape = (volume_m3 / lpp_m**2) * fnh**2 / np.sqrt(1.0 - fnh**2)
    bow = ICORELS_BOW_COEFFICIENT * shape
    mid = TUCK_MIDSHIP_COEFFICIENT * shape
    return bow, mid, 2.0 * mid - bow, limited


# --- shallow-water resistance (Lackenby 1963)
LACKENBY_AREA_COEFFICIENT = 0.1242
LACKENBY_AREA_OFFSET = 0.05
#: above this g h / V^2 the wave term 1 - sqrt(tanh(g h / V^2)) is below 2.1e-9 and the kernel skips it
LACKENBY_TANH_CUTOFF = 10.0


def lackenby_resistance_factor(speed_mps, depth_m, midship_area_m2: float, draft_m: float):
    """Resistance multiplier 1 / (1 - dV/V)^2 >= 1; the depth is floored at the factors' smallest h/T."""
    speed = np.asarray(speed_mps, dtype=np.float64)
    depth = np.maximum(np.asarray(depth_m, dtype=np.float64), VERY_SHALLOW_MIN_DEPTH_TO_DRAFT * draft_m)
    wave = 1.0 - np.sqrt(np.tanh(GRAVITY * depth / np.maximum(speed * speed, 1e-6)))
    loss = LACKENBY_AREA_COEFFICIENT * np.maximum(midship_area_m2 / depth**2 - LACKENBY_AREA_OFFSET, 0.0) + wave
    return 1.0 / (1.0 - np.clip(loss, 0.0, 0.9)) ** 2


# --- bank effect (Lataire, Vantorre & Eloot 2009)
BANK_REACH_FROUDE = 5.0  # eq. 2: y_infl = B (5 Fnh + 5)
BANK_REACH_BASE = 5.0
BANK_LATERAL_DECAY = 3.0  # eq. 6: a = 3 / y_infl
BANK_VERTICAL_DECAY_DRAFTS = 3.0  # eq. 7: b = 1 / (3 T)
#: eq. 20: the model holds while each side's weight is at least 0.45 x the ship's; below, the side is limited
BANK_MIN_SIDE_TO_SHIP = 0.45
#: the effective under-keel clearance (h - squat - T)/T is limited to this in the bank terms (T/(h_eff - T) <= 20)
BANK_MIN_EFFECTIVE_UKC = 0.05
#: Gauss-Legendre nodes per side for the lateral integral (in s = 1 - exp(-a y), so the nodes crowd near the
#: ship where the weight is large); 16 keep 1/d2b within 2 % of a 2,000-node integral in the Porto trench
BANK_NODES_PER_SIDE = 16
# Our coefficients of eqs. 18-19 (sway: xi_Y1..xi_Y4; yaw: xi_N1, xi_N2), fitted in navsim.physics.bank_fit to
# the MASHCON 2009 and KVLCC2 quay-wall tests named there, with the model's own squat and propeller jet (run
# ``python -m navsim.captive`` to reproduce them and see the held-out tests): the sway bracket
# (xi_Y1 Fr_VT + xi_Y2) T/(h_eff - T) + xi_Y3 Fr_VT + xi_Y4 is > 0 for attraction towards the nearer bank.
# The yaw factor is eq. 19's xi_N1 + xi_N2 Fr (Fr = V / sqrt(g L); eq. 19's xi_N3 Fr^2 is 0, and V_eff = V):
# > 0 turns the bow away from the bank; it is limited at 0 below Fr = -xi_N1 / xi_N2 (never bow-in, FHR's rule).
BANK_XI_Y1 = 0.00948865
BANK_XI_Y2 = -0.000868541
BANK_XI_Y3 = 0.0
BANK_XI_Y4 = 0.00760205
BANK_XI_N1 = -0.00128931
BANK_XI_N2 = 0.0216053


def bank_nodes(n: int = BANK_NODES_PER_SIDE) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes s_k in (0, 1) and weights (summing to 1) of the lateral integral."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def bank_reach_m(beam_m: float, speed_mps, depth_m):
    """Horizontal reach y_infl (m) of the bank effect (eq. 2), Fnh from the depth at midship."""
    fnh = np.asarray(speed_mps, dtype=np.float64) / np.sqrt(GRAVITY * np.maximum(depth_m, 1e-3))
    return beam_m * (BANK_REACH_FROUDE * fnh + BANK_REACH_BASE)


def bank_offsets_m(reach_m, n: int = BANK_NODES_PER_SIDE) -> np.ndarray:
    """Lateral distances (m, from the ship's centreline, (..., n)) at which the depth is sampled on each side."""
    s, _ = bank_nodes(n)
    a = BANK_LATERAL_DECAY / np.asarray(reach_m, dtype=np.float64)[..., None]
    return -np.log1p(-s) / a


@dataclass(frozen=True)
class BankSection:
    """The weights of one cross-section (eqs. 9-12), m^2, and what follows from them (non-dimensional)."""

    chi_port: np.ndarray
    chi_starboard: np.ndarray
    chi_ship: np.ndarray
    chi_ocean: np.ndarray
    inv_d2b: np.ndarray  # eq. 12; < 0: the nearer bank is to starboard
    m_eq: np.ndarray  # eq. 11, equivalent blockage
    limited: np.ndarray  # a side below BANK_MIN_SIDE_TO_SHIP x chi_ship (limited to it)


def column_weight(depth_m, draft_m: float):
    """b x the weight of a water column of depth h (m): 1 - exp(-b h), b = 1 / (3 T); land (h <= 0) weighs 0.

    Depth fields carry it as their second component (:func:`with_column_weights`), so the kernel interpolates it
    instead of evaluating an exponential per sample."""
    b = 1.0 / (BANK_VERTICAL_DECAY_DRAFTS * draft_m)
    return 1.0 - np.exp(-b * np.maximum(np.asarray(depth_m, dtype=np.float64), 0.0))


def bank_section(depth_port_m, depth_starboard_m, reach_m, beam_m: float, draft_m: float) -> BankSection:
    """Weights of the section whose depths at :func:`bank_offsets_m` (port, starboard: (..., n)) are given."""
    return bank_section_from_columns(column_weight(depth_port_m, draft_m), column_weight(depth_starboard_m, draft_m),
                                     reach_m, beam_m, draft_m, depth_port_m=depth_port_m,
                                     depth_starboard_m=depth_starboard_m)


def bank_section_from_columns(column_port, column_starboard, reach_m, beam_m: float, draft_m: float, *,
                              depth_port_m, depth_starboard_m) -> BankSection:
    """Weights of the section from the :func:`column_weight` values at :func:`bank_offsets_m` ((..., n) a side)
    and the depths (m) there, which say where each side's integral ends (:func:`wet_before_land`).

    The z-integral is analytic: a column of depth h weighs (1 - exp(-b h)) / b. Each side integrates from the
    centreline (the water under the keel included) outward to its first dry node and gives up half the ship's
    weight.
    """
    reach = np.asarray(reach_m, dtype=np.float64)
    a = BANK_LATERAL_DECAY / reach
    b = 1.0 / (BANK_VERTICAL_DECAY_DRAFTS * draft_m)
    _, w = bank_nodes(np.shape(column_port)[-1])

    def side(columns, depths):
        wet = wet_before_land(depths)
        return (np.where(wet, np.asarray(columns, dtype=np.float64), 0.0) * w).sum(axis=-1) / (a * b)

    chi_ship = (2.0 / a) * (1.0 - np.exp(-a * 0.5 * beam_m)) * (1.0 - np.exp(-b * draft_m)) / b
    chi_ocean = 2.0 / (a * b)
    floor = BANK_MIN_SIDE_TO_SHIP * chi_ship
    port = side(column_port, depth_port_m) - 0.5 * chi_ship
    stbd = side(column_starboard, depth_starboard_m) - 0.5 * chi_ship
    limited = (port < floor) | (stbd < floor)
    port, stbd = np.maximum(port, floor), np.maximum(stbd, floor)
    inv_d2b = 0.5 * (chi_ocean - chi_ship) * (1.0 / port - 1.0 / stbd)
    m_eq = chi_ship / (port + stbd) - chi_ship / (chi_ocean - chi_ship)
    return BankSection(port, stbd, chi_ship, chi_ocean, inv_d2b, m_eq, limited)


def bank_depth_term(depth_m, sinkage_m, draft_m: float):
    """T / (h_eff - T) with h_eff = h - max sinkage (eqs. 3-4), the effective UKC limited below; and the flag."""
    ukc_eff = (np.asarray(depth_m, dtype=np.float64) - np.maximum(sinkage_m, 0.0) - draft_m) / draft_m
    limited = ukc_eff < BANK_MIN_EFFECTIVE_UKC
    return 1.0 / np.maximum(ukc_eff, BANK_MIN_EFFECTIVE_UKC), limited


def jet_froude(thrust_n, rho: float, propeller_diameter_m: float, lpp_m: float):
    """Fr_VT = V_T / sqrt(g L), V_T = sqrt(8 T_P / (rho pi D^2)) (eq. 13, ahead thrust only)."""
    vt = np.sqrt(8.0 * np.maximum(thrust_n, 0.0) / (rho * math.pi * propeller_diameter_m**2))
    return vt / math.sqrt(GRAVITY * lpp_m)


def bank_forces(inv_d2b, depth_term, jet_fr, speed_mps, rho: float, lpp_m: float, draft_m: float,
                xi: tuple[float, float, float, float, float, float] | None = None):
    """Bank sway force Y (N, + to starboard) and yaw moment N (N m, + bow to starboard), eqs. 18-19."""
    default = (BANK_XI_Y1, BANK_XI_Y2, BANK_XI_Y3, BANK_XI_Y4, BANK_XI_N1, BANK_XI_N2)
    y1, y2, y3, y4, n1, n2 = xi if xi is not None else default
    speed = np.asarray(speed_mps, dtype=np.float64)
    q = 0.5 * rho * speed**2 * lpp_m * draft_m
    bracket = (y1 * jet_fr + y2) * depth_term + (y3 * jet_fr + y4)
    sway = -q * inv_d2b * bracket
    yaw_factor = np.maximum(n1 + n2 * speed / math.sqrt(GRAVITY * lpp_m), 0.0)
    yaw = q * lpp_m * inv_d2b * depth_term * yaw_factor
    return sway, yaw


#: one depth floor (m per m of draft) for the squat and the shallow-water resistance, kernel and reference alike
SQUAT_RESISTANCE_MIN_DEPTH_TO_DRAFT = VERY_SHALLOW_MIN_DEPTH_TO_DRAFT


# --- shallow-water resistance within the methods' ranges. Lackenby (1963) is used only where A_x/h^2 <=
# LACKENBY_MAX_AREA_RATIO (our reading of the range of the Schlichting (1934) curves it fits; ITTC 7.5-04-01-01.1
# applies it to speed trials in moderately shallow water). No published correction valid at h/T 1.1-1.3 was found
# that reproduces the measurements; below h/T = FHR_REFERENCE_DEPTH_TO_DRAFT the factor follows the FHR KVLCC2
# fixed-rpm tests (SIMMAN 2014 shallow-water captive tests, Flanders Hydraulics Research report WL2012R00_066):
# (T_P - X)' at 5.6 and 7 kn rises as (1.8 T / h)^FHR_RESISTANCE_EXPONENT from h/T 1.8 to 1.5 and 1.2 (our
# least-squares fit of the four ratios, 1.09-1.36). Between Lackenby's limit depth and h/T 1.8 the factor stays at
# Lackenby's value at its limit (no data there: a lower bound).
LACKENBY_MAX_AREA_RATIO = 0.25
FHR_REFERENCE_DEPTH_TO_DRAFT = 1.8
FHR_RESISTANCE_EXPONENT = 0.67


def shallow_resistance_factor(speed_mps, depth_m, midship_area_m2: float, draft_m: float):
    """Hull-resistance multiplier >= 1 at ``depth_m`` (floored at SQUAT_RESISTANCE_MIN_DEPTH_TO_DRAFT T): Lackenby
    within its range, the FHR KVLCC2 depth law below h/T 1.8 (see the constants above)."""
    h = np.maximum(np.asarray(depth_m, dtype=np.float64), SQUAT_RESISTANCE_MIN_DEPTH_TO_DRAFT * draft_m)
    limit = math.sqrt(midship_area_m2 / LACKENBY_MAX_AREA_RATIO)
    base = lackenby_resistance_factor(speed_mps, np.maximum(h, limit), midship_area_m2, draft_m)
    return base * np.maximum(FHR_REFERENCE_DEPTH_TO_DRAFT * draft_m / h, 1.0) ** FHR_RESISTANCE_EXPONENT


# --- land shadows water (issue 29): the lateral bank integral of each side ends at its first dry node
#: a bank node whose (bilinear) depth is at or above this (m, + down; land <= 0 in navsim.fields) is dry: it and
#: every node beyond it on that side count nothing (docs/design_notes.md, "Land shadows water")
BANK_DRY_DEPTH_M = 0.0


def wet_before_land(depth_m) -> np.ndarray:
    """True for the nodes (..., n; ordered outward) before the first dry one (depth <= BANK_DRY_DEPTH_M)."""
    return np.cumprod(np.asarray(depth_m, dtype=np.float64) > BANK_DRY_DEPTH_M, axis=-1).astype(bool)


# --- under-keel clearance at the keel and the bilge corners (issue 29)
#: the hull points whose under-keel clearance is checked, (along, across) as fractions of (L_pp, B) from midship
#: (+ forward, + starboard): the keel and both bilge corners (the flat bottom's edge, B/2 off the centreline) at
#: the forward and aft perpendiculars; a forward point sinks by the bow sinkage, an aft one by the stern's
UKC_POINTS = ((0.5, 0.0), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.0), (-0.5, -0.5), (-0.5, 0.5))


def ukc_points_m(x_m, y_m, psi_rad, lpp_m: float, beam_m: float) -> tuple[np.ndarray, np.ndarray]:
    """East and north (m; (..., len(UKC_POINTS))) of the :data:`UKC_POINTS` of hulls at (x, y, psi) (...)."""
    along = np.array([a for a, _ in UKC_POINTS]) * lpp_m
    across = np.array([c for _, c in UKC_POINTS]) * beam_m
    x, y, psi = (np.asarray(v, dtype=np.float64)[..., None] for v in (x_m, y_m, psi_rad))
    sn, cs = np.sin(psi), np.cos(psi)
    return x + along * sn + across * cs, y + along * cs - across * sn


def under_keel_clearance_m(depth_m, draft_m: float, sinkage_bow_m, sinkage_stern_m) -> np.ndarray:
    """UKC (m; (..., len(UKC_POINTS))) of the points from the depths under them: h - T - their end's sinkage."""
    forward = np.array([a > 0.0 for a, _ in UKC_POINTS])
    sink = np.where(forward, np.asarray(sinkage_bow_m, dtype=np.float64)[..., None],
                    np.asarray(sinkage_stern_m, dtype=np.float64)[..., None])
    return np.asarray(depth_m, dtype=np.float64) - draft_m - sink
