"""IMO standard maneuvers (MSC.137(76)): turning circle and zig-zag, run on the batch simulator.

Each maneuver starts from steady straight running at the requested speed through still water (the shaft
speed is solved for it at the given depth, :func:`navsim.physics.params.equilibrium_rps`), heading north
(x east, y north). Indices are for the midship point. The rudder follows its command through the
steering gear (2.32 deg/s, the SOLAS II-1/29 minimum, as used for KVLCC2 in SIMMAN 2008).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from channels.limits import MAX_SHIP_SPEED_KN, MIN_DT_S
from navsim.env.spec import APPROACH_SPEED_MPS, RUDDER_LEVELS
from navsim.errors import SimulationInputError
from navsim.fields.grid import KNOT_MPS
from navsim.physics.params import equilibrium_rps
from navsim.physics.simulator import BatchSimulator
from navsim.vessels import load_vessel

DEFAULT_MANEUVER_DT_S = 0.5  # RK4 step, s; TD converged at it (docs/design_notes.md)
#: the RK4 step of a maneuver, s: from the simulator's smallest step to 10 s (one step per maneuver sample)
MANEUVER_DT_RANGE_S = (max(MIN_DT_S, 0.01), 10.0)
#: the largest speed over the approach speed a maneuver may reach: under a fixed shaft speed a turn or a zig-zag only
#: adds drag, so a ship never outruns its straight-running speed (20 % for numerics); beyond it the state is absurd
MAX_MANEUVER_SPEED_RATIO = 1.2


class _JsonResult:
    """``to_json_dict``: the fields without the track, an infinite depth as null."""

    def to_json_dict(self) -> dict:
        d = asdict(self)
        d.pop("track")
        d["depth_m"] = None if math.isinf(self.depth_m) else self.depth_m
        return d


@dataclass
class TurningResult(_JsonResult):
    """Turning-circle indices (m and multiples of Lpp) and the IMO verdict."""

    vessel: str
    speed_kn: float
    rudder_deg: float
    depth_m: float
    rps: float
    advance_m: float
    transfer_m: float
    tactical_diameter_m: float
    advance_L: float
    transfer_L: float
    tactical_diameter_L: float
    steady_speed_ratio: float
    imo_pass: bool
    imo_criteria: dict[str, float] = field(default_factory=dict)
    track: np.ndarray | None = field(default=None, repr=False)
    #: steady turning radius U / |r| at the end of the turn (450 deg turned), m
    steady_turning_radius_m: float = float("nan")


@dataclass
class ZigzagResult(_JsonResult):
    """Zig-zag overshoot angles (deg) and the IMO verdict."""

    vessel: str
    speed_kn: float
    angle_deg: float
    depth_m: float
    rps: float
    overshoot1_deg: float
    overshoot2_deg: float
    imo_pass: bool
    imo_criteria: dict[str, float] = field(default_factory=dict)
    track: np.ndarray | None = field(default=None, repr=False)


def imo_zigzag_limits(lpp_m: float, speed_mps: float, angle_deg: float) -> dict[str, float]:
    """MSC.137(76) overshoot limits (deg) for a 10/10 or 20/20 zig-zag at L/V."""
    lv = lpp_m / speed_mps
    if angle_deg == 10:
        os1 = 10.0 if lv < 10 else 20.0 if lv >= 30 else 5.0 + 0.5 * lv
        os2 = 25.0 if lv < 10 else 40.0 if lv >= 30 else 17.5 + 0.75 * lv
        return {"L_over_V_s": lv, "overshoot1_max_deg": os1, "overshoot2_max_deg": os2}
    return {"L_over_V_s": lv, "overshoot1_max_deg": 25.0}


def _start(vessel_name: str, speed_kn: float, depth_m: float, n: int, dt: float) -> tuple[BatchSimulator, float]:
    if not (isinstance(speed_kn, (int, float)) and math.isfinite(speed_kn) and 0 < speed_kn <= MAX_SHIP_SPEED_KN):
        raise SimulationInputError(f"speed_kn must be in (0, {MAX_SHIP_SPEED_KN:g}] kn, got {speed_kn!r}")
    low, high = MANEUVER_DT_RANGE_S
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and low <= dt <= high):
        raise SimulationInputError(f"maneuver dt must be in [{low:g}, {high:g}] s, got {dt!r}")
    vessel = load_vessel(vessel_name)
    sim = BatchSimulator(n, vessel, depth_m=depth_m, dt=dt, control_interval_s=dt, precision="float64")
    u0 = speed_kn * KNOT_MPS
    rps = equilibrium_rps(sim.params_f64, u0, depth_m=depth_m, shallow_resistance=sim.terms.shallow_resistance)
    state = np.zeros((n, 7))
    state[:, 3] = u0
    sim.set_state(state)
    sim.set_rps(np.full(n, rps))
    return sim, rps


def _check_state(sim: BatchSimulator, t: float, u0: float, what: str) -> np.ndarray:
    """The vessel's state after a step; a named error when it is not finite or faster than the ship can go."""
    s = sim.state_numpy()[0]
    if not (sim.valid[0] and np.all(np.isfinite(s))):
        raise SimulationInputError(f"{what}: the state became non-finite at t = {t:g} s (no IMO verdict; check the "
                                   "vessel's coefficients and dt)")
    ratio = math.hypot(s[3], s[4]) / u0
    if ratio > MAX_MANEUVER_SPEED_RATIO:
        raise SimulationInputError(f"{what}: the speed reached {ratio:.4g} times the approach speed at t = {t:g} s "
                                   f"(limit {MAX_MANEUVER_SPEED_RATIO:g}: under a fixed shaft speed a maneuver only "
                                   "slows a ship), an invalid state; no IMO verdict (check the vessel's coefficients)")
    return s


def _crossing(t: np.ndarray, values: np.ndarray, level: float) -> float:
    """Linear interpolation of the first time ``values`` reaches ``level`` (nan if never)."""
    above = np.flatnonzero(values >= level)
    if above.size == 0 or above[0] == 0:
        return math.nan
    k = above[0]
    w = (level - values[k - 1]) / (values[k] - values[k - 1])
    return float(t[k - 1] + w * (t[k] - t[k - 1]))


def turning_circle(
    vessel: str = "suezmax",
    *,
    speed_kn: float = 7.78,
    rudder_deg: float = 35.0,
    depth_m: float = math.inf,
    dt: float = DEFAULT_MANEUVER_DT_S,
    max_time_s: float = 3600.0,
) -> TurningResult:
    """Turning circle with ``rudder_deg`` (+ = starboard) from steady straight running at ``speed_kn``."""
    v = load_vessel(vessel)
    if not (0 < abs(rudder_deg) <= v.max_angle_deg):
        raise SimulationInputError(f"rudder must be in (0, {v.max_angle_deg}] deg in magnitude, got {rudder_deg}")
    sim, rps = _start(vessel, speed_kn, depth_m, 1, dt)
    sim.set_rudder_angles(np.array([math.radians(rudder_deg)]))
    sign = 1.0 if rudder_deg > 0 else -1.0
    rows = [np.concatenate([[0.0], sim.state_numpy()[0]])]
    steps = int(max_time_s / dt)
    t = 0.0
    u0 = speed_kn * KNOT_MPS
    for _ in range(steps):
        sim.step()
        t += dt
        s = _check_state(sim, t, u0, f"turning circle of {vessel}")
        rows.append(np.concatenate([[t], s]))
        if sign * s[2] > 2.0 * math.pi + math.pi / 2:  # 450 deg of turn: steady state reached
            break
    track = np.array(rows)  # t, x, y, psi, u, v, r, delta
    turned = sign * track[:, 3]
    t90 = _crossing(track[:, 0], turned, math.pi / 2)
    t180 = _crossing(track[:, 0], turned, math.pi)
    if math.isnan(t90) or math.isnan(t180):
        raise SimulationInputError(f"the vessel did not turn 180 deg within {max_time_s} s")
    advance_m = float(np.interp(t90, track[:, 0], track[:, 2]))
    transfer_m = float(sign * np.interp(t90, track[:, 0], track[:, 1]))
    tactical_m = float(sign * np.interp(t180, track[:, 0], track[:, 1]))
    steady = float(np.hypot(track[-1, 4], track[-1, 5]) / u0)
    L = v.lpp_m
    criteria = {"advance_max_L": 4.5, "tactical_diameter_max_L": 5.0}
    ok = advance_m / L <= criteria["advance_max_L"] and tactical_m / L <= criteria["tactical_diameter_max_L"]
    ok = ok and _plausible(advance_m, transfer_m, tactical_m, steady)
    radius = float(np.hypot(track[-1, 4], track[-1, 5]) / max(abs(track[-1, 6]), 1e-12))
    return TurningResult(vessel, speed_kn, rudder_deg, depth_m, rps, advance_m, transfer_m, tactical_m,
                         advance_m / L, transfer_m / L, tactical_m / L, steady, bool(ok), criteria, track, radius)


def zigzag(
    vessel: str = "suezmax",
    *,
    angle_deg: float = 10.0,
    speed_kn: float = 7.78,
    depth_m: float = math.inf,
    dt: float = DEFAULT_MANEUVER_DT_S,
    max_time_s: float = 3600.0,
) -> ZigzagResult:
    """Zig-zag ``angle_deg``/``angle_deg`` (first to starboard); overshoots after the 1st and 2nd reversal."""
    v = load_vessel(vessel)
    if not (0 < angle_deg <= v.max_angle_deg):
        raise SimulationInputError(f"zig-zag angle must be in (0, {v.max_angle_deg}] deg, got {angle_deg}")
    sim, rps = _start(vessel, speed_kn, depth_m, 1, dt)
    a = math.radians(angle_deg)
    command = a
    sim.set_rudder_angles(np.array([command]))
    rows = [np.concatenate([[0.0], sim.state_numpy()[0], [command]])]
    reversals = 0
    t = 0.0
    u0 = speed_kn * KNOT_MPS
    for _ in range(int(max_time_s / dt)):
        sim.step()
        t += dt
        s = _check_state(sim, t, u0, f"zig-zag of {vessel}")
        psi = s[2]
        if (command > 0 and psi >= a) or (command < 0 and psi <= -a):
            command = -command
            reversals += 1
            sim.set_rudder_angles(np.array([command]))
        rows.append(np.concatenate([[t], s, [command]]))
        if reversals >= 3:
            break
    track = np.array(rows)  # t, x, y, psi, u, v, r, delta, delta_cmd
    if reversals < 3:
        raise SimulationInputError(f"the zig-zag did not complete 3 rudder reversals within {max_time_s} s")
    switch = np.flatnonzero(np.diff(np.sign(track[:, 8])) != 0) + 1
    psi_deg = np.degrees(track[:, 3])
    os1 = float(psi_deg[switch[0]:switch[1]].max() - angle_deg)
    os2 = float(-psi_deg[switch[1]:switch[2]].min() - angle_deg)
    criteria = imo_zigzag_limits(v.lpp_m, speed_kn * KNOT_MPS, angle_deg)
    ok = os1 <= criteria["overshoot1_max_deg"] and os2 <= criteria.get("overshoot2_max_deg", math.inf)
    ok = ok and _plausible(os1, os2)
    return ZigzagResult(vessel, speed_kn, angle_deg, depth_m, rps, os1, os2, bool(ok), criteria, track)


def _plausible(*values: float) -> bool:
    """Every index finite (an IMO verdict is given only on a finite result)."""
    return all(math.isfinite(v) for v in values)


def steady_turning_radius_m(vessel: str = "suezmax", *, rudder_fraction: float = max(RUDDER_LEVELS),
                            depth_m: float = 19.0, speed_mps: float = APPROACH_SPEED_MPS) -> float:
    """Steady turning radius (m) with ``rudder_fraction`` of the vessel's maximum angle from straight running
    at ``speed_mps``: by default the paper's largest rudder level (50 %) at its 4 m/s in 19 m (III-C, IV-A/C).
    """
    v = load_vessel(vessel)
    result = turning_circle(vessel, speed_kn=speed_mps / KNOT_MPS, rudder_deg=rudder_fraction * v.max_angle_deg,
                            depth_m=depth_m)
    return result.steady_turning_radius_m
