"""A ship's standard maneuvers next to published free-running results, or next to another model of the same ship.

Published values are model tests (EFD) taken from the sources named in :data:`PUBLISHED`, all full-scale
non-dimensional: advance, transfer and tactical diameter in ship lengths, overshoots in degrees. The tests start to
port; the MMG model here is symmetric, so they are compared with its starboard mirror.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from navsim.fields.grid import KNOT_MPS
from navsim.maneuvers import turning_circle, zigzag

__all__ = ["PUBLISHED", "ManeuverRow", "PublishedManeuvers", "validate_ship", "validation_table"]


@dataclass(frozen=True)
class PublishedManeuvers:
    """Free-running model-test results of one ship at ``speed_kn`` (full scale), with where they come from."""

    speed_kn: float
    source: str
    #: quantity -> value, or (low, high) where the sources give a range
    values: dict[str, float | tuple[float, float]] = field(default_factory=dict)


#: Quantities, in the order they are reported.
QUANTITIES = ("advance_L", "transfer_L", "tactical_diameter_L", "steady_speed_ratio",
              "zigzag10_overshoot1_deg", "zigzag10_overshoot2_deg", "zigzag20_overshoot1_deg",
              "zigzag20_overshoot2_deg")

PUBLISHED: dict[str, PublishedManeuvers] = {
    "kcs": PublishedManeuvers(
        speed_kn=24.0,
        source=("MARIN free-running tests, SIMMAN 2014 (1:37.89, deep water, Fn 0.26, 35 deg, 2.32 deg/s full scale), "
                "as tabulated by Nath, Peng & Qiu (2025, Proc. CSME/CFDSC/CSR, paper 409, Tables III-IV) and "
                "Yun et al. (2025, Ocean Eng. 341:122489, Tables 5-6); port-first runs"),
        values={"advance_L": 2.934, "transfer_L": 1.085, "tactical_diameter_L": 2.640,
                "zigzag10_overshoot1_deg": 10.76, "zigzag10_overshoot2_deg": 20.23,
                "zigzag20_overshoot1_deg": 24.40, "zigzag20_overshoot2_deg": 20.04}),
    "kvlcc2": PublishedManeuvers(
        speed_kn=15.5,
        source=("MARIN free-running tests, SIMMAN 2008 (1:45.714, deep water, 15.5 kn, 35 deg), as compiled in the "
                "open pymaneuvering benchmark notes (secondary; not checked against the SIMMAN 2008 proceedings)"),
        values={"advance_L": 3.07, "transfer_L": 1.36, "tactical_diameter_L": 3.28, "steady_speed_ratio": 0.36,
                "zigzag10_overshoot1_deg": (7.5, 13.3), "zigzag10_overshoot2_deg": (14.5, 20.6),
                "zigzag20_overshoot1_deg": 14.7, "zigzag20_overshoot2_deg": 12.9}),
}


@dataclass(frozen=True)
class ManeuverRow:
    """One quantity: this model's value, the published one (or range) and another model's, where given."""

    quantity: str
    simulated: float
    published: float | tuple[float, float] | None = None
    reference: float | None = None

    @staticmethod
    def _relative(value: float, target: float | tuple[float, float] | None) -> float | None:
        if target is None:
            return None
        if isinstance(target, tuple):
            low, high = target
            return 0.0 if low <= value <= high else (value - (low if value < low else high)) / (
                low if value < low else high)
        return (value - target) / target

    @property
    def off_published(self) -> float | None:
        """Relative difference from the published value (0 inside a published range)."""
        return self._relative(self.simulated, self.published)

    @property
    def off_reference(self) -> float | None:
        return self._relative(self.simulated, self.reference)


def _maneuver_values(vessel: str, speed_kn: float, dt: float) -> dict[str, float]:
    turn = turning_circle(vessel, speed_kn=speed_kn, rudder_deg=35.0, dt=dt)
    out = {"advance_L": turn.advance_L, "transfer_L": turn.transfer_L,
           "tactical_diameter_L": turn.tactical_diameter_L, "steady_speed_ratio": turn.steady_speed_ratio}
    for angle in (10, 20):
        z = zigzag(vessel, angle_deg=float(angle), speed_kn=speed_kn, dt=min(dt, 0.1))
        out[f"zigzag{angle}_overshoot1_deg"] = z.overshoot1_deg
        out[f"zigzag{angle}_overshoot2_deg"] = z.overshoot2_deg
    return out


def validate_ship(vessel: str, *, speed_kn: float | None = None, against: str | None = None,
                  published: str | None = None, dt: float = 0.5) -> tuple[float, list[ManeuverRow], str]:
    """The 35 deg turn and the 10/10 and 20/20 zig-zags of ``vessel`` (name or file) in deep water.

    ``published`` names the :data:`PUBLISHED` record to compare with (default: the one of ``against``, else of
    the vessel's own name); ``against`` (a name or file) sails the same maneuvers as a reference model. The speed
    defaults to the record's. Returns (speed, rows, source of the published values or '').
    """
    from navsim.vessels import load_vessel

    own = load_vessel(vessel)
    record = PUBLISHED.get(published or (load_vessel(against).name if against else own.name))
    if published is not None and published not in PUBLISHED:
        from navsim.errors import SimulationInputError

        raise SimulationInputError(f"no published maneuvers for {published!r}; known: {', '.join(PUBLISHED)}")
    if speed_kn is None:
        speed_kn = record.speed_kn if record is not None else own.design_speed_mps / KNOT_MPS
    values = _maneuver_values(vessel, speed_kn, dt)
    reference = _maneuver_values(against, speed_kn, dt) if against else {}
    rows = [ManeuverRow(q, values[q], record.values.get(q) if record else None, reference.get(q))
            for q in QUANTITIES]
    return speed_kn, rows, record.source if record else ""


def _fmt(x: float | tuple[float, float] | None) -> str:
    if x is None:
        return "-"
    if isinstance(x, tuple):
        return f"{x[0]:.2f}-{x[1]:.2f}"
    return f"{x:.2f}"


def _pct(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:+.0f} %"


def validation_table(vessel: str, rows: list[ManeuverRow], *, against: str | None, source: str) -> str:
    """The rows as a Markdown table (simulated, published, difference; the reference model where given)."""
    head = f"| quantity | {vessel} | published | off |"
    rule = "|---|---|---|---|"
    if against:
        head += f" {against} | off |"
        rule += "---|---|"
    lines = [head, rule]
    for r in rows:
        line = f"| {r.quantity} | {r.simulated:.2f} | {_fmt(r.published)} | {_pct(r.off_published)} |"
        if against:
            line += f" {_fmt(r.reference)} | {_pct(r.off_reference)} |"
        lines.append(line)
    lines.append("")
    lines.append(f"published: {source}" if source else "published: no model tests on record for this ship "
                 f"(known: {', '.join(PUBLISHED)}; --published NAME compares with one of them)")
    return "\n".join(lines)
