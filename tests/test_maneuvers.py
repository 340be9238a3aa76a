"""IMO MSC.137(76) standard maneuvers against regression targets and SIMMAN free running.

The targets (AD/TR/TD, overshoots) come from our own independent script of the Yasukawa & Yoshimura (2015)
MMG equations, not from published data; they pin this implementation against regressions.
"""

from __future__ import annotations

import math

import pytest

from navsim.maneuvers import turning_circle, zigzag


@pytest.fixture(scope="module")
def kvlcc2_turn():
    return turning_circle("kvlcc2", speed_kn=15.5, rudder_deg=35.0)


def test_kvlcc2_deep_turning_circle(kvlcc2_turn):
    r = kvlcc2_turn
    assert r.advance_L == pytest.approx(3.08, abs=0.10)
    assert r.transfer_L == pytest.approx(1.33, abs=0.05)
    assert r.tactical_diameter_L == pytest.approx(3.11, abs=0.10)
    assert r.steady_speed_ratio == pytest.approx(0.38, abs=0.03)
    # within 10 % of the SIMMAN 2008 free-running AD 3.07 L and TD 3.28 L (MARIN tests, taken from a secondary
    # compilation and not yet checked against the SIMMAN 2008 proceedings)
    assert abs(r.advance_L - 3.07) / 3.07 < 0.10 and abs(r.tactical_diameter_L - 3.28) / 3.28 < 0.10
    assert r.imo_pass


def test_kvlcc2_port_starboard_symmetry_deep(kvlcc2_turn):
    port = turning_circle("kvlcc2", speed_kn=15.5, rudder_deg=-35.0)
    assert abs(port.tactical_diameter_m - kvlcc2_turn.tactical_diameter_m) / kvlcc2_turn.tactical_diameter_m < 0.02


def test_kvlcc2_deep_zigzag_10_10():
    z = zigzag("kvlcc2", speed_kn=15.5, angle_deg=10.0)
    assert z.overshoot1_deg == pytest.approx(5.0, abs=1.0)
    assert z.overshoot2_deg == pytest.approx(14.0, abs=2.0)
    assert z.imo_pass


def test_shallow_water_increases_tactical_diameter_and_damps_zigzag():
    deep = turning_circle("suezmax", speed_kn=7.78, depth_m=math.inf)
    shallow = turning_circle("suezmax", speed_kn=7.78, depth_m=19.0)
    assert shallow.tactical_diameter_m > 1.3 * deep.tactical_diameter_m
    z_deep = zigzag("suezmax", speed_kn=7.78, depth_m=math.inf)
    z_shallow = zigzag("suezmax", speed_kn=7.78, depth_m=19.0)
    assert z_shallow.overshoot1_deg < z_deep.overshoot1_deg
    assert all(math.isfinite(v) for v in (shallow.advance_m, shallow.transfer_m, z_shallow.overshoot2_deg))
