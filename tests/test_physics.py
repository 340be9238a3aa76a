"""The batched Taichi model against its numpy reference and against published behaviour (the MMG core: the
paper's model, PAPER_TERMS; the restricted-water terms are tested in test_confined.py).

Published behaviour: the MMG standard method (Yasukawa & Yoshimura 2015), SOLAS II-1/29 steering gear and
Blendermann (1994) loaded-tanker wind loads; the 463 kN beam-wind figure is our own hand calculation from them.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from navsim.errors import SimulationInputError
from navsim.fields import FieldGrid, FieldSet
from navsim.physics import BatchSimulator, build_params, equilibrium_rps, shallow_water_factors
from navsim.physics.confined import PAPER_TERMS
from navsim.physics.params import P
from navsim.physics.reference import advance, derivatives, wind_forces
from navsim.vessels import load_vessel

RNG = np.random.default_rng(1234)


def _random_fields() -> FieldSet:
    grid = FieldGrid(-3000.0, -3000.0, 100.0, 100.0, RNG.normal(0.0, 0.4, (61, 61, 2)), name="eddies")
    return FieldSet([FieldGrid.uniform(0.0, 0.0, "calm"), grid, FieldGrid.uniform(6.0, -9.0, "wind")])


def _random_start(n: int) -> np.ndarray:
    s = np.zeros((n, 7))
    s[:, 0] = RNG.uniform(-800, 800, n)
    s[:, 1] = RNG.uniform(-800, 800, n)
    s[:, 2] = RNG.uniform(-math.pi, math.pi, n)
    s[:, 3] = RNG.uniform(3.0, 4.5, n)
    s[:, 4] = RNG.uniform(-0.2, 0.2, n)
    s[:, 5] = RNG.uniform(-0.002, 0.002, n)
    return s


def test_kernel_matches_numpy_reference_f64_over_600s():
    fields = _random_fields()
    n = 32
    sim = BatchSimulator(n, "suezmax", fields=fields, dt=2.0, precision="float64", terms=PAPER_TERMS)
    s0 = _random_start(n)
    levels = RNG.choice([-0.5, -0.2, 0.0, 0.2, 0.5], n)
    cid, wid = RNG.integers(0, 2, n), RNG.choice([0, 2], n)
    sim.set_state(s0)
    sim.set_rudder_levels(levels)
    sim.set_field_ids(cid, wid)
    sim.step(60)  # 600 s
    ref = advance(s0, levels * math.radians(35.0), np.full(n, sim.vessel.rps_60pct), sim.params_f64,
                  fields, cid, wid, 2.0, 300)
    got = sim.state_numpy()
    travelled = np.abs(ref[:, :2] - s0[:, :2]).max()
    assert np.abs(got[:, :2] - ref[:, :2]).max() / travelled < 1e-4
    assert np.abs(got[:, 2] - ref[:, 2]).max() / max(np.abs(ref[:, 2]).max(), 1.0) < 1e-4
    assert sim.valid.all()


def test_float32_kernel_close_to_reference():
    fields = _random_fields()
    n = 16
    sim = BatchSimulator(n, "suezmax", fields=fields, dt=2.0, terms=PAPER_TERMS)
    s0 = _random_start(n)
    sim.set_state(s0)
    sim.set_rudder_levels(np.full(n, 0.2))
    sim.set_field_ids(np.ones(n, int), np.full(n, 2))
    sim.step(60)
    ref = advance(s0, np.full(n, 0.2 * math.radians(35.0)), np.full(n, sim.vessel.rps_60pct), sim.params_f64,
                  fields, np.ones(n, int), np.full(n, 2), 2.0, 300)
    travelled = np.abs(ref[:, :2] - s0[:, :2]).max()
    # float32 rounding grows where a coefficient switches with the sign of the drift (gamma_R, C2)
    assert np.abs(sim.state_numpy()[:, :2] - ref[:, :2]).max() / travelled < 1e-3


def _symmetric(vessel):
    return dataclasses.replace(vessel, gammaR_neg=vessel.gammaR_pos, C2_neg=vessel.C2_pos)


def test_port_and_starboard_rudder_mirror():
    # MMG's gamma_R and C2 differ with the sign of the drift (Yasukawa & Yoshimura 2015), so the exact mirror is checked
    # on a vessel with those made equal; the real ship's port/starboard turning circles are compared in
    # test_maneuvers (TD within 2 % in deep water).
    vessel = _symmetric(load_vessel("suezmax"))
    sim = BatchSimulator(2, vessel, depth_m=math.inf, dt=1.0, precision="float64", terms=PAPER_TERMS)
    s0 = np.zeros((2, 7))
    s0[:, 3] = 4.0
    sim.set_state(s0)
    sim.set_rps(np.full(2, equilibrium_rps(sim.params_f64, 4.0)))
    sim.set_rudder_levels(np.array([0.5, -0.5]))
    sim.step(60)
    a, b = sim.state_numpy()
    scale = np.hypot(a[0], a[1])
    tol = 1e-9
    assert abs(a[0] + b[0]) / scale < tol  # x mirrored
    assert abs(a[1] - b[1]) / scale < tol  # y equal
    assert abs(a[2] + b[2]) / abs(a[2]) < tol  # heading mirrored
    assert a[0] > 0 and a[2] > 0  # positive rudder turns to starboard (east from a northbound start)


def test_no_rudder_no_environment_goes_straight_at_steady_speed():
    sim = BatchSimulator(1, "suezmax", depth_m=19.0, dt=2.0, precision="float64", terms=PAPER_TERMS)
    u0 = 4.0
    s0 = np.zeros((1, 7))
    s0[0, 2] = math.radians(58.0)
    s0[0, 3] = u0
    sim.set_state(s0)
    sim.set_rps(np.array([equilibrium_rps(sim.params_f64, u0)]))
    sim.step(60)
    s = sim.state_numpy()[0]
    assert abs(s[3] - u0) < 1e-3 * u0
    assert s[4] == 0.0 and s[5] == 0.0 and s[2] == s0[0, 2]
    heading_of_track = math.atan2(s[0], s[1])
    assert abs(heading_of_track - s0[0, 2]) < 1e-9


def test_uniform_current_shifts_the_water_relative_motion():
    current = np.array([0.6, 0.8])  # east, north m/s
    # the apparent wind is formed from the ground velocity, so the air drifts with the water here
    # (field 1 serves as both current and wind) to keep the air-relative motion equal too
    fields = FieldSet([FieldGrid.uniform(0.0, 0.0), FieldGrid.uniform(*current)])
    sim = BatchSimulator(2, "suezmax", fields=fields, dt=1.0, precision="float64")
    s0 = np.zeros((2, 7))
    s0[:, 2] = 0.3
    s0[:, 3] = 4.0
    # same velocity relative to the water: add the current's body components to the second vessel
    sn, cs = math.sin(0.3), math.cos(0.3)
    s0[1, 3] += current[0] * sn + current[1] * cs
    s0[1, 4] += current[0] * cs - current[1] * sn
    sim.set_state(s0)
    sim.set_field_ids(np.array([0, 1]), np.array([0, 1]))
    sim.set_rudder_levels(np.array([1.0, 1.0]))
    duration = 800.0
    sim.step(80)
    still, moving = sim.state_numpy()
    assert abs(still[2] - moving[2]) < 1e-6 * abs(still[2])
    shift = moving[:2] - still[:2]
    np.testing.assert_allclose(shift, current * duration, rtol=1e-6)


def test_batch_independence_float32_bitwise():
    fields = _random_fields()
    s0 = _random_start(200)
    levels = RNG.choice([-0.5, -0.2, 0.0, 0.2, 0.5], 200)
    single = BatchSimulator(1, "suezmax", fields=fields)
    single.set_state(s0[:1])
    single.set_rudder_levels(levels[:1])
    single.set_field_ids(np.ones(1, int), np.full(1, 2))
    single.step(30)
    batch = BatchSimulator(200, "suezmax", fields=fields)
    batch.set_state(s0)
    levels_b = levels.copy()
    levels_b[1:] = RNG.choice([-0.5, 0.5], 199)  # neighbours do something else
    batch.set_rudder_levels(levels_b)
    batch.set_field_ids(np.ones(200, int), np.full(200, 2))
    batch.step(30)
    np.testing.assert_array_equal(single.state_numpy()[0], batch.state_numpy()[0])


def test_suezmax_steady_speed_at_60_percent_power_in_19m():
    vessel = load_vessel("suezmax")
    params = build_params(vessel, 19.0)
    assert vessel.rps_60pct == pytest.approx(equilibrium_rps(params, 4.0), rel=1e-4)  # stored calibration
    sim = BatchSimulator(1, vessel, depth_m=19.0, dt=2.0)
    s0 = np.zeros((1, 7))
    s0[0, 3] = 2.0  # start slow: the ship accelerates to its steady speed
    sim.set_state(s0)
    sim.step(360)  # one hour
    speed = float(np.hypot(*sim.state_numpy()[0, 3:5]))
    assert 3.4 <= speed <= 4.5  # paper IV-D
    sim.step(60)
    assert abs(float(np.hypot(*sim.state_numpy()[0, 3:5])) - speed) < 0.01  # it is steady


def test_shallow_water_clamp_is_finite_and_documented():
    vessel = load_vessel("suezmax")
    f = shallow_water_factors(vessel, 19.0)
    assert f["depth_to_draft_eff"] == pytest.approx(1.2)  # 19/17.16 = 1.107 is clamped to 1.2
    assert f["Yv"] == pytest.approx(4.21) and f["f_yr"] == pytest.approx(2.56)
    for depth in (17.5, 18.0, 19.0, 25.0, 40.0, math.inf):
        params = build_params(vessel, depth)
        assert np.all(np.isfinite(params))
    deep = shallow_water_factors(vessel, math.inf)
    assert deep["Yv"] == 1.0 and deep["wP0"] == vessel.wP0


def test_wind_sanity():
    params = build_params(load_vessel("suezmax"), 19.0)
    zero = np.zeros(1)
    # beam wind from starboard on a ship heading north: wind from east blows towards west
    X, Y, N = wind_forces(params, zero, zero, zero, np.array([[-20.0, 0.0]]))
    assert Y[0] < 0 and abs(abs(Y[0]) - 463e3) / 463e3 < 0.01
    X, Y, N = wind_forces(params, zero, zero, zero, np.array([[0.0, -20.0]]))  # head wind (from north)
    assert X[0] < 0 and abs(Y[0]) < 1e-6 and abs(N[0]) < 1e-3
    X, Y, N = wind_forces(params, zero, zero, zero, np.array([[0.0, 0.0]]))
    assert X[0] == 0 and Y[0] == 0 and N[0] == 0
    a = wind_forces(params, zero, zero, zero, np.array([[-12.0, -5.0]]))
    b = wind_forces(params, zero, zero, zero, np.array([[12.0, -5.0]]))
    assert a[1][0] == pytest.approx(-b[1][0]) and a[0][0] == pytest.approx(b[0][0])
    # a ship drifting with the current in calm air feels wind (apparent wind from ground velocity)
    X, Y, N = wind_forces(params, zero, np.array([1.0]), zero, np.array([[0.0, 0.0]]))
    assert X[0] < 0


def test_propeller_uses_speed_through_water():
    params = build_params(load_vessel("suezmax"), 19.0)
    rps = np.array([1.0])
    still = np.array([[0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0]])
    head_current = np.array([[0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0]])
    zero2 = np.zeros((1, 2))
    grad = np.zeros((1, 2, 2))
    # air moving with the ship in both cases, so only the water-relative terms act
    d1 = derivatives(still, np.zeros(1), rps, params, zero2, grad, np.array([[0.0, 4.0]]))
    d2 = derivatives(head_current, np.zeros(1), rps, params, np.array([[0.0, -1.0]]), grad, np.array([[0.0, 3.0]]))
    np.testing.assert_allclose(d1[:, 3:], d2[:, 3:], rtol=1e-12, atol=1e-15)


def test_current_gradient_yaws_bow_downstream():
    params = build_params(load_vessel("suezmax"), 19.0)
    state = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])  # at rest, heading north
    grad = np.zeros((1, 2, 2))
    grad[0, 0, 1] = 0.002  # eastward (starboard) current grows towards the north (the bow)
    d = derivatives(state, np.zeros(1), np.zeros(1), params, np.array([[0.5, 0.0]]), grad, np.zeros((1, 2)))
    assert d[0, 5] > 0  # clockwise: bow turns east, downstream
    d0 = derivatives(state, np.zeros(1), np.zeros(1), params, np.array([[0.5, 0.0]]), np.zeros((1, 2, 2)),
                     np.zeros((1, 2)))
    assert d[0, 5] > d0[0, 5]


def test_steering_gear_rate_and_lag():
    sim = BatchSimulator(1, "suezmax", dt=0.05, control_interval_s=0.05, precision="float64")
    s0 = np.zeros((1, 7))
    s0[0, 3] = 4.0
    sim.set_state(s0)
    sim.set_rudder_levels(np.array([1.0]))
    times, angles = [0.0], [0.0]
    for k in range(400):
        sim.step()
        times.append((k + 1) * 0.05)
        angles.append(math.degrees(sim.state_numpy()[0, 6]))
    t_cross = times[int(np.argmax(np.array(angles) >= 32.7))]
    assert abs(t_cross - 14.1) <= 0.1
    assert max(angles) <= 35.0 + 1e-9
    sim.set_rudder_levels(np.array([-1.0]))
    times2, angles2 = [], []
    for k in range(700):
        sim.step()
        times2.append((k + 1) * 0.05)
        angles2.append(math.degrees(sim.state_numpy()[0, 6]))
    t_swing = times2[int(np.argmax(np.array(angles2) <= -30.0))]
    assert abs(t_swing - 28.0) <= 0.1  # SOLAS II-1/29


def test_nonfinite_state_marks_only_that_vessel_invalid():
    sim = BatchSimulator(3, "suezmax")
    s0 = np.zeros((3, 7))
    s0[:, 3] = 4.0
    s0[1, 4] = np.nan
    sim.set_state(s0)
    sim.set_rudder_levels(np.array([0.2, 0.2, np.nan]))
    sim.step(3)
    assert sim.valid.tolist() == [True, False, False]
    s = sim.state_numpy()
    assert np.all(np.isfinite(s[0])) and s[0, 1] > 100.0
    assert np.isnan(s[1, 4])  # frozen as it was, not propagated


def test_bad_input_raises_clear_errors():
    fields = FieldSet([FieldGrid.uniform(0.0, 0.0)])
    sim = BatchSimulator(2, "suezmax", fields=fields)
    with pytest.raises(SimulationInputError, match="outside"):
        sim.set_rudder_levels(np.array([0.5, 1.5]))
    with pytest.raises(SimulationInputError, match="shape"):
        sim.set_rudder_levels(np.array([0.5]))
    with pytest.raises(SimulationInputError, match="unknown current field id 3"):
        sim.set_field_ids(np.array([0, 3]), np.array([0, 0]))
    with pytest.raises(SimulationInputError, match="dt"):
        BatchSimulator(2, "suezmax", dt=0.0)
    with pytest.raises(SimulationInputError, match="dt"):
        BatchSimulator(2, "suezmax", dt=-1.0)
    with pytest.raises(SimulationInputError, match="precision"):
        BatchSimulator(2, "suezmax", precision="float16")


def test_torch_round_trip():
    torch = pytest.importorskip("torch")
    sim = BatchSimulator(4, "suezmax")
    state = torch.zeros((4, 7), dtype=torch.float64)
    state[:, 3] = 4.0
    sim.set_state(state)
    sim.set_rudder_levels(torch.tensor([0.0, 0.2, -0.2, 0.5]))
    sim.step()
    out = sim.state_torch()
    assert out.shape == (4, 7) and float(out[0, 1]) > 30.0
    assert P["lpp"] >= 0
