"""A virtual towing tank: the steady forces on a ship held on a straight course (``navsim captive``).

The ship is held at the origin heading north (ship x forward = north, y to starboard = east) at a through-water
speed U (m/s) and drift angle beta (MMG: v = -U sin(beta), + beta = bow to starboard of the track), with the
rudder at ``rudder_deg`` and the propeller at ``rps`` (default: the self-propulsion point at that speed and
depth in straight running). The water is ``depth_m`` deep; with ``bank_distance_m`` a bank runs parallel to the
course on the starboard side, its toe that far from the ship's centreline, rising at 1:``bank_slope`` (0: a
vertical wall) to ``outside_depth_m`` (0: it pierces the surface). Forces come from the float64 reference
model (:func:`navsim.physics.reference.model`), i.e. the same equations the kernel integrates.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from navsim.errors import SimulationInputError
from navsim.fields.grid import KNOT_MPS, FieldGrid, FieldSet
from navsim.physics import reference
from navsim.physics.confined import RESTRICTED_TERMS, PhysicsTerms
from navsim.physics.params import P, build_params, equilibrium_rps
from navsim.vessels import Vessel, load_vessel

#: lateral reach (m) and spacing of the towing tank's depth grid
TANK_HALF_WIDTH_M = 5000.0
TANK_SPACING_M = 1.0


def tank_depth(depth_m: float, bank_distance_m: float | None, bank_slope: float, outside_depth_m: float) -> FieldGrid:
    """The tank's depth field: uniform, or with a bank to starboard (east) as described in the module doc."""
    xs = np.arange(-TANK_HALF_WIDTH_M, TANK_HALF_WIDTH_M + TANK_SPACING_M / 2, TANK_SPACING_M)
    d = np.full_like(xs, depth_m)
    if bank_distance_m is not None:
        beyond = xs - bank_distance_m
        bank = outside_depth_m if bank_slope == 0 else np.maximum(outside_depth_m, depth_m - beyond / bank_slope)
        d = np.where(beyond > 0, bank, depth_m)
    values = np.stack([d, np.zeros_like(d)], axis=-1)[None, :, :]
    return FieldGrid(float(xs[0]), 0.0, TANK_SPACING_M, 1.0, values, name="towing tank")


def captive(vessel: Vessel | str = "suezmax", *, speed_kn: float, depth_m: float,
            bank_distance_m: float | None = None, bank_slope: float = 0.0, outside_depth_m: float = 0.0,
            drift_deg: float = 0.0, rudder_deg: float = 0.0, rps: float | None = None,
            terms: PhysicsTerms = RESTRICTED_TERMS) -> dict[str, Any]:
    """Steady forces (N, N m), their non-dimensional forms (1/2 rho U^2 L T, and L^2 T for N), sinkage and trim."""
    v = load_vessel(vessel) if isinstance(vessel, str) else vessel
    checks = {"speed_kn": speed_kn, "depth_m": depth_m, "bank_slope": bank_slope, "outside_depth_m": outside_depth_m,
              "drift_deg": drift_deg, "rudder_deg": rudder_deg}
    for name, value in checks.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise SimulationInputError(f"{name} must be a finite number, got {value!r}")
    if speed_kn <= 0 or depth_m <= v.draft_m:
        raise SimulationInputError(f"need speed_kn > 0 and depth_m above the draft ({v.draft_m:g} m), got "
                                   f"{speed_kn!r} kn and {depth_m!r} m")
    if bank_slope < 0 or not 0 <= outside_depth_m < depth_m:
        raise SimulationInputError("bank_slope must be >= 0 and outside_depth_m in [0, depth_m)")
    if bank_distance_m is not None and not (math.isfinite(bank_distance_m) and bank_distance_m > 0.5 * v.beam_m):
        raise SimulationInputError(f"bank_distance_m (centreline to the bank's toe) must exceed half the beam "
                                   f"({0.5 * v.beam_m:g} m), got {bank_distance_m!r}")
    if abs(rudder_deg) > v.max_angle_deg:
        raise SimulationInputError(f"rudder_deg must be within +-{v.max_angle_deg:g}, got {rudder_deg!r}")
    params = build_params(v, depth_m, terms=terms)
    speed = speed_kn * KNOT_MPS
    n = equilibrium_rps(params, speed, depth_m=depth_m, shallow_resistance=terms.shallow_resistance) \
        if rps is None else float(rps)
    if not (math.isfinite(n) and n >= 0):
        raise SimulationInputError(f"rps must be a finite number >= 0, got {rps!r}")
    beta = math.radians(drift_deg)
    state = np.array([[0.0, 0.0, 0.0, speed * math.cos(beta), -speed * math.sin(beta), 0.0,
                       math.radians(rudder_deg)]])
    bathymetry = FieldSet([tank_depth(depth_m, bank_distance_m, bank_slope, outside_depth_m)])
    depth_at = reference.depth_sampler(bathymetry, None, 1, v.draft_m)
    m = reference.model(state, np.array([math.radians(rudder_deg)]), np.array([n]), params, np.zeros((1, 2)),
                        np.zeros((1, 2, 2)), np.zeros((1, 2)), terms=terms, depth_at=depth_at)
    one = {k: float(np.asarray(val).reshape(-1)[0]) for k, val in m.items() if k != "rate"}
    rho, L, T = params[P["rho"]], params[P["lpp"]], params[P["draft"]]
    q = 0.5 * rho * speed**2 * L * T
    X = one["X_H"] + one["X_P"] + one["X_R"]
    Y = one["Y_H"] + one["Y_R"] + one["Y_B"]
    N = one["N_H"] + one["N_R"] + one["N_B"]
    bow, stern = one["sinkage_bow"], one["sinkage_stern"]
    return {
        "vessel": v.name, "speed_kn": speed_kn, "speed_mps": speed, "depth_m": depth_m,
        "depth_to_draft": depth_m / v.draft_m, "depth_froude": speed / math.sqrt(9.80665 * depth_m),
        "bank_distance_m": bank_distance_m, "bank_slope": bank_slope, "outside_depth_m": outside_depth_m,
        "drift_deg": drift_deg, "rudder_deg": rudder_deg, "rps": n, "terms": terms.as_dict(),
        "X_N": X, "Y_N": Y, "N_Nm": N, "X_nd": X / q, "Y_nd": Y / q, "N_nd": N / (q * L),
        "bank_Y_N": one["Y_B"], "bank_N_Nm": one["N_B"], "bank_Y_nd": one["Y_B"] / q,
        "bank_N_nd": one["N_B"] / (q * L), "inv_d2b": one["inv_d2b"], "thrust_N": one["thrust"],
        "sinkage_bow_m": bow, "sinkage_stern_m": stern, "sinkage_mid_m": 0.5 * (bow + stern),
        "trim_m": bow - stern, "ukc_bow_m": depth_m - T - bow, "ukc_stern_m": depth_m - T - stern,
        "limited": bool(one["limited"]),
    }
