"""Restricted-water physics (navsim.physics.confined): kernel against reference, the trends the measurements
show, published values, and the depth field, grounding and switches as a user meets them."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from channels.errors import ChannelFileError
from channels.loader import channel_from_document, load_channel
from cli.main import cli
from navsim.captive import captive
from navsim.env.batch import BatchChannelEnv
from navsim.fields.bathymetry import channel_depth_field, cross_section_depth
from navsim.fields.grid import FieldGrid, FieldSet
from navsim.physics import confined as C  # noqa: N812
from navsim.physics import squat as SQ  # noqa: N812
from navsim.physics.confined import PAPER_TERMS, RESTRICTED_TERMS, PhysicsTerms
from navsim.physics.params import build_params, equilibrium_rps, shallow_water_factors
from navsim.physics.reference import advance
from navsim.physics.simulator import BatchSimulator
from navsim.vessels import load_vessel

SUEZMAX = load_vessel("suezmax")


def _trench(half_width=103.0, dredged=19.0, outside=11.0, slope=5.0, offset=0.0) -> FieldSet:
    xs = np.arange(-1500.0, 1500.1, 10.0)
    ys = np.arange(-3000.0, 9000.1, 100.0)
    depth = cross_section_depth(np.abs(xs - offset) - half_width, dredged, outside, slope)
    values = np.zeros((len(ys), len(xs), 2))
    values[:, :, 0] = depth[None, :]
    return FieldSet([FieldGrid(xs[0], ys[0], 10.0, 100.0, values, name="trench")])


# ------------------------------------------------------------------ kernel against the float64 reference
def test_kernel_matches_reference_with_every_term_in_a_trench():
    bathy = _trench()
    fields = FieldSet([FieldGrid.uniform(0.3, 0.2, name="c"), FieldGrid.uniform(-3.0, 1.0, name="w")])
    n = 4
    sim = BatchSimulator(n, "suezmax", precision="float64", bathymetry=bathy, fields=fields, dt=2.0)
    sim.set_field_ids(np.zeros(n, np.int32), np.ones(n, np.int32))
    s0 = np.zeros((n, 7))
    s0[:, 0] = [0.0, 40.0, -60.0, 75.0]
    s0[:, 2] = [0.0, 0.05, -0.03, 0.1]
    s0[:, 3] = 4.0
    sim.set_state(s0)
    sim.set_rudder_levels(np.array([0.0, 0.2, -0.5, 1.0]))
    sim.step(12)  # 120 s
    cmd = sim.command_numpy()
    ref = advance(s0, cmd[:, 0], cmd[:, 1], sim.params_f64, fields, np.zeros(n, int), np.ones(n, int), sim.h,
                  12 * sim.n_substeps, terms=RESTRICTED_TERMS, bathymetry=bathy)
    got = sim.state_numpy()
    assert np.abs(got[:, :2] - ref[:, :2]).max() < 1e-6
    assert np.abs(got[:, 2:6] - ref[:, 2:6]).max() < 1e-7
    diag = sim.diagnostics_numpy()
    from navsim.physics.kernels import D_BLOCKAGE, D_SECTION, D_SINK_BOW, D_SINK_STERN

    assert diag[0, D_SECTION] == SQ.SECTION_TRENCH and 0.12 < diag[0, D_BLOCKAGE] < 0.14  # Porto-like trench
    assert diag[0, D_SINK_BOW] == pytest.approx(0.63, rel=0.15)  # Römisch on the trench at about 4 m/s
    assert diag[0, D_SINK_STERN] == pytest.approx(diag[0, D_SINK_BOW] / SQ.romisch_bow_factor(
        SUEZMAX.lpp_m, SUEZMAX.beam_m, SUEZMAX.block_coefficient), rel=1e-6)


def test_paper_terms_keep_the_one_depth_model():
    sim = BatchSimulator(2, "suezmax", depth_m=19.0, terms=PAPER_TERMS, bathymetry=_trench(), precision="float64")
    assert sim.fixed_rps == SUEZMAX.rps_60pct and len(sim.params_f64) == len(build_params(SUEZMAX, 19.0))
    s0 = np.zeros((2, 7))
    s0[:, 0] = [0.0, 70.0]
    s0[:, 3] = 4.0
    sim.set_state(s0)
    sim.step(6)
    a, b = sim.state_numpy()
    assert a[2] == 0.0 and b[2] == 0.0  # no bank moment: the paper's model knows no banks
    assert sim.diagnostics_numpy()[0, 0] >= 1e8  # and no under-keel clearance


# ------------------------------------------------------------------ bank effect: trends of the measurements
def _bank(depth, distance=120.0, rps=None, speed_kn=7.78, slope=0.0, outside=0.0, vessel="suezmax"):
    return captive(vessel, speed_kn=speed_kn, depth_m=depth, bank_distance_m=distance, bank_slope=slope,
                   outside_depth_m=outside, rps=rps)


def test_no_bank_force_on_the_axis_of_a_symmetric_channel_and_mirrored_sections_flip_it():
    reach = C.bank_reach_m(SUEZMAX.beam_m, 4.0, 19.0)
    y = C.bank_offsets_m(reach)
    depth = cross_section_depth(np.abs(y) - 103.0, 19.0, 11.0, 5.0)
    centre = C.bank_section(depth, depth, reach, SUEZMAX.beam_m, SUEZMAX.draft_m)
    assert centre.inv_d2b == 0.0
    port = cross_section_depth(np.abs(40.0 - y) - 103.0, 19.0, 11.0, 5.0)  # ship 40 m to starboard of the axis
    stbd = cross_section_depth(np.abs(40.0 + y) - 103.0, 19.0, 11.0, 5.0)
    a = C.bank_section(port, stbd, reach, SUEZMAX.beam_m, SUEZMAX.draft_m)
    b = C.bank_section(stbd, port, reach, SUEZMAX.beam_m, SUEZMAX.draft_m)
    assert a.inv_d2b < 0 < b.inv_d2b and a.inv_d2b == pytest.approx(-b.inv_d2b) and a.m_eq == pytest.approx(b.m_eq)


def test_equivalent_blockage_and_distance_to_bank_of_the_porto_trench():
    """Eqs. 9-12 of Lataire et al. (2009) for the Suezmax at 4 m/s: uniform 19 m water, and the trench
    (1:5 banks to an 11 m overbank) at 0, 40, 60 m off the axis (values computed once with 2,000 nodes)."""
    reach = C.bank_reach_m(SUEZMAX.beam_m, 4.0, 19.0)
    y = C.bank_offsets_m(reach)
    uniform = C.bank_section(np.full_like(y, 19.0), np.full_like(y, 19.0), reach, SUEZMAX.beam_m, SUEZMAX.draft_m)
    assert uniform.m_eq == pytest.approx(0.1725, abs=5e-4) and uniform.inv_d2b == 0.0
    for offset, expected in ((40.0, -0.591), (60.0, -0.951)):
        port = cross_section_depth(np.abs(offset - y) - 103.0, 19.0, 11.0, 5.0)
        stbd = cross_section_depth(np.abs(offset + y) - 103.0, 19.0, 11.0, 5.0)
        sec = C.bank_section(port, stbd, reach, SUEZMAX.beam_m, SUEZMAX.draft_m)
        assert sec.inv_d2b == pytest.approx(expected, rel=0.02)


def test_the_bow_is_always_pushed_away_from_the_nearer_bank():
    for ukc in (0.05, 0.10, 0.20, 0.35, 0.60, 1.00):
        for rps in (0.0, None):
            r = _bank(SUEZMAX.draft_m * (1 + ukc), rps=rps)
            assert r["bank_N_Nm"] < 0, (ukc, rps)  # bank to starboard: bow to port


def test_sway_force_follows_the_fhr_sign_rules():
    """Lataire, Vantorre & Eloot (2009): attraction at ordinary UKC; without the propeller, repulsion at very
    small UKC (MASHCON tests C and H, UKC 10 %); with the propeller working ahead, attraction there (test B)."""
    T = SUEZMAX.draft_m
    assert _bank(1.35 * T, rps=0.0)["bank_Y_N"] > 0  # bank to starboard: pulled to starboard
    assert _bank(1.10 * T, rps=0.0)["bank_Y_N"] < 0  # pushed away
    assert _bank(1.10 * T)["bank_Y_N"] > 0  # self-propelled: attraction persists


def test_bank_forces_grow_with_speed_proximity_and_shallowness():
    slow, fast = _bank(25.0, speed_kn=5.0), _bank(25.0, speed_kn=10.0)
    assert abs(fast["bank_N_Nm"]) >= 4.0 * abs(slow["bank_N_Nm"])
    assert abs(fast["bank_Y_N"]) >= 4.0 * abs(slow["bank_Y_N"])
    moments = [abs(_bank(25.0, distance=d)["bank_N_Nm"]) for d in (400.0, 250.0, 150.0, 80.0)]
    assert all(a < b for a, b in zip(moments, moments[1:], strict=False))
    by_depth = [abs(_bank(h, distance=150.0)["bank_N_Nm"]) for h in (40.0, 30.0, 24.0, 20.0)]
    assert all(a < b for a, b in zip(by_depth, by_depth[1:], strict=False))


def test_a_bank_beyond_the_reach_does_nothing():
    far = _bank(25.0, distance=3000.0)
    assert abs(far["bank_N_nd"]) < 1e-3 * abs(_bank(25.0, distance=150.0)["bank_N_nd"])


# ------------------------------------------------------------------ squat, resistance, derivative factors
def test_icorels_squat_reproduces_the_finnish_huuska_table():
    """B 32.3 m, L 216 m, C_B 0.8166, T 9.9 m, h 15 m, C = 2.4 (RIL 123, 1979, as quoted in its spreadsheet)."""
    volume = 0.8166 * 216.0 * 32.3 * 9.9
    table = {6: 0.19, 8: 0.35, 10: 0.57, 12: 0.87, 14: 1.27, 16: 1.81}
    for kn, expected in table.items():
        bow, _, _, limited = C.squat_m(kn * 1852 / 3600, 15.0, volume, 216.0)
        assert float(bow) == pytest.approx(expected, abs=0.01) and not limited


def test_squat_grows_with_speed_and_shallowness_and_fast_ships_are_limited():
    v, L = SUEZMAX.displacement_m3, SUEZMAX.lpp_m
    assert C.squat_m(3.0, 19.0, v, L)[0] < C.squat_m(4.0, 19.0, v, L)[0] < C.squat_m(4.0, 18.0, v, L)[0]
    assert C.squat_m(20.0, 19.0, v, L)[3]  # Fnh > 0.7: limited (and counted by the kernel)


def test_shallow_water_resistance_slows_the_ship_at_fixed_shaft_speed():
    assert C.shallow_resistance_factor(4.0, 19.0, SUEZMAX.beam_m * SUEZMAX.draft_m, SUEZMAX.draft_m) == \
        pytest.approx(1.456, abs=0.01)
    speeds = {}
    for depth in (math.inf, 40.0, 25.0, 19.0):
        sim = BatchSimulator(1, "suezmax", depth_m=depth, dt=2.0, precision="float64")
        s0 = np.zeros((1, 7))
        s0[0, 3] = 4.0
        sim.set_state(s0)
        sim.step(180)
        speeds[depth] = sim.state_numpy()[0, 3]
    # (40 m is not asserted: between Lackenby's range (A_x/h^2 <= 0.25, h >= 57 m) and h/T 1.8 the resistance factor
    # stays at 1.05 while the Taimuri wake fraction rises, so the ship is 0.5 % faster at 40 m than in deep water)
    assert speeds[math.inf] > speeds[25.0] > speeds[19.0]
    assert speeds[19.0] == pytest.approx(4.0, abs=0.01)  # the re-derived shaft speed: 4 m/s in the channel
    p = build_params(SUEZMAX, 19.0, terms=RESTRICTED_TERMS)
    assert SUEZMAX.fixed_rps(True) == pytest.approx(
        equilibrium_rps(p, 4.0, depth_m=19.0, shallow_resistance=True), rel=1e-4)


def test_shallow_water_factors_are_continuous_and_monotone_down_to_1_05():
    ratios = np.linspace(1.05, 2.0, 200)  # beyond 2, Taimuri's N'_r factor dips below 1 (0.99 at 2.0)
    for key in ("Yv", "Nv", "Nr", "f_yv", "g_nr"):
        values = np.array([shallow_water_factors(SUEZMAX, r * SUEZMAX.draft_m, 1.05)[key] for r in ratios])
        assert np.all(np.isfinite(values)) and np.all(np.diff(values) < 1e-9), key
        for joint in (1.2, 1.3, 1.5, 2.0):  # the rows of the table and the start of the continuation: no jump
            below, above = (shallow_water_factors(SUEZMAX, (joint + e) * SUEZMAX.draft_m, 1.05)[key]
                            for e in (-1e-7, 1e-7))
            assert below == pytest.approx(above, rel=1e-5), (key, joint)
    clamped = shallow_water_factors(SUEZMAX, 1.0 * SUEZMAX.draft_m, 1.05)
    assert clamped["depth_to_draft_eff"] == 1.05


def test_limited_steps_are_counted_in_too_shallow_water():
    shallow = FieldSet([FieldGrid.uniform(17.5, 0.0, name="shoal")])  # h/T 1.02 < 1.05
    sim = BatchSimulator(1, "suezmax", bathymetry=shallow, precision="float64")
    s0 = np.zeros((1, 7))
    s0[0, 3] = 4.0
    sim.set_state(s0)
    sim.step(2)
    diag = sim.diagnostics_numpy()[0]
    assert diag[1] == 2 * sim.n_substeps and diag[0] < 0  # every step limited; keel below the bottom


# ------------------------------------------------------------------ depth field from the channel file
def test_porto_sudeste_has_its_documented_cross_section():
    channel = load_channel("porto-sudeste")
    spec = channel.depth_spec
    assert (spec.dredged_depth_m, spec.outside_depth_m, spec.bank_slope) == (19.0, 11.0, 5.0)
    grid = channel_depth_field(channel)
    wp = channel.waypoints
    assert np.allclose(grid.sample(wp[:, 0], wp[:, 1])[:, 0], 19.0)
    k = 3
    h = channel.segment_headings_rad[k]
    far = wp[k] + 400.0 * np.array([math.cos(h), -math.sin(h)])
    assert grid.sample(np.array([far[0]]), np.array([far[1]]))[0, 0] == pytest.approx(11.0)
    beyond_end = wp[-1] + 300.0 * (wp[-1] - wp[-2]) / np.linalg.norm(wp[-1] - wp[-2])
    assert grid.sample(np.array([beyond_end[0]]), np.array([beyond_end[1]]))[0, 0] == pytest.approx(19.0)


def _document(bathymetry: dict | None) -> dict:
    doc = {"name": "box", "title": "box", "source": "test", "provenance": "synthetic",
           "geometry": {"min_depth_m": 19.0, "centerline": [[0.0, 0.0], [0.0, 3000.0]],
                        "left_margin": [[-100.0, 0.0], [-100.0, 3000.0]],
                        "right_margin": [[100.0, 0.0], [100.0, 3000.0]]}}
    if bathymetry is not None:
        doc["bathymetry"] = bathymetry
    return doc


def test_a_grid_file_gives_the_depth_and_bad_tables_name_the_key(tmp_path):
    xs, ys = np.arange(-600.0, 601.0, 50.0), np.arange(-500.0, 3501.0, 50.0)
    depth = np.where(np.abs(xs)[None, :] <= 100, 21.0, 9.0) * np.ones((len(ys), 1))
    np.savez(tmp_path / "depth.npz", x=xs, y=ys, depth=depth)
    doc = _document({"grid": "depth.npz"})
    channel = channel_from_document(doc, tmp_path / "box.toml")
    grid = channel_depth_field(channel)
    assert grid.sample(np.array([0.0, 400.0]), np.array([1000.0, 1000.0]))[:, 0] == pytest.approx([21.0, 9.0])
    with pytest.raises(ChannelFileError, match="bathymetry.outside_depth_m.*deeper"):
        channel_from_document(_document({"outside_depth_m": 25.0}))
    with pytest.raises(ChannelFileError, match="bathymetry.bank_slope"):
        channel_from_document(_document({"bank_slope": -1.0}))
    with pytest.raises(ChannelFileError, match="bathymetry.dredge"):
        channel_from_document(_document({"dredge": 3.0}))


# ------------------------------------------------------------------ grounding and reporting
def test_too_shallow_a_channel_ends_the_transit_as_grounding(tmp_path):
    doc = _document({"dredged_depth_m": 17.5, "outside_depth_m": 10.0})  # static UKC 0.34 m < the ~0.5 m squat
    doc["geometry"]["min_depth_m"] = 17.5
    channel = channel_from_document(doc)
    env = BatchChannelEnv(channel, ["calm"], 1, mode="full", autoreset=False)
    env.reset(seed=0)
    for _ in range(50):
        _, reward, terminated, _, info = env.step(np.array([2]))
        if terminated[0]:
            break
    assert terminated[0] and env.reason_name(info["episode"]["reason"][0]) == "grounding"
    assert info["episode"]["min_ukc_m"][0] <= 0.0 and reward[0] < -0.5
    env = BatchChannelEnv(channel, ["calm"], 1, mode="full", autoreset=False, grounding=False)
    env.reset(seed=0)
    _, _, terminated, _, _ = env.step(np.array([2]))
    assert not terminated[0]


def test_switches_reach_the_cli_and_captive_reports_forces(tmp_path):
    runner = CliRunner()
    out = runner.invoke(cli, ["captive", "--vessel", "suezmax", "--speed-kn", "7.78", "--depth", "19",
                              "--bank-distance-m", "150", "--bank-slope", "5", "--outside-depth-m", "11", "--json"])
    assert out.exit_code == 0, out.output
    row = json.loads(out.output)
    assert row["bank_N_nd"] < 0 and row["sinkage_bow_m"] == pytest.approx(0.576, abs=0.01)
    off = runner.invoke(cli, ["captive", "--speed-kn", "7.78", "--depth", "19", "--bank-distance-m", "150",
                              "--set", "bank_effect=false", "--json"])
    assert json.loads(off.output)["bank_N_Nm"] == 0.0
    bad = runner.invoke(cli, ["captive", "--speed-kn", "7.78", "--depth", "19", "--set", "banks=no"])
    assert bad.exit_code != 0 and "expected NAME=true|false" in bad.output and "Traceback" not in bad.output
    bad = runner.invoke(cli, ["captive", "--speed-kn", "7.78", "--depth", "15"])
    assert bad.exit_code != 0 and "above the draft" in bad.output


def test_terms_are_independent_switches():
    terms = PhysicsTerms(bank_effect=False)
    assert terms.restricted and not PAPER_TERMS.restricted
    assert PhysicsTerms(**dict.fromkeys(C.TERM_NAMES, False)) == PAPER_TERMS


def test_a_run_from_before_the_restricted_physics_stays_in_the_papers_model():
    from pathlib import Path

    from algorithms.run_config import load_run_config

    shipped = Path(__file__).resolve().parents[1] / "algorithms" / "pilots" / "general-paper"
    run = load_run_config(shipped).run  # trained before the restricted-water terms existed
    assert run.physics_terms() == PAPER_TERMS and run.grounding is False


def test_the_training_step_is_no_less_accurate_in_restricted_water():
    """Item 7 of the issue: dt = 2 s against 0.1 s, position error over 300 s, restricted against paper model."""
    from navsim.physics.step_error import step_error

    paper = step_error(PAPER_TERMS, n_vessels=4, orders=30)
    restricted = step_error(RESTRICTED_TERMS, n_vessels=4, orders=30)
    assert restricted["max_m"] <= paper["max_m"]  # the rule: no larger than the paper model's error


#: tolerances declared before the comparison was run (whole-ship forces +-20 %; mid-ship sinkage +-15 %, +-25 % at
#: 3.5 kn); the points the model misses are recorded as strict expected failures, not widened bands
_FHR_MISSES = {("drift", 1.2), ("sinkage", 1.8, 3.5), ("sinkage", 1.8, 5.6), ("sinkage", 1.8, 7.0),
               ("sinkage", 1.5, 3.5), ("sinkage", 1.5, 5.6), ("sinkage", 1.5, 7.0)}
_DRIFT_CASES = [pytest.param(ht, marks=pytest.mark.xfail(strict=True, reason="model -24 % Y', +30 % N' at h/T 1.2"))
                if ("drift", ht) in _FHR_MISSES else ht for ht in (1.8, 1.5, 1.2)]
_SINK_CASES = [pytest.param(ht, kn, marks=pytest.mark.xfail(strict=True, reason="Römisch +22 to +123 % at h/T >= 1.5"))
               if ("sinkage", ht, kn) in _FHR_MISSES else (ht, kn)
               for ht in (1.8, 1.5, 1.2) for kn in (3.5, 5.6, 7.0)]


@pytest.fixture(scope="module")
def fhr_table():
    from navsim.captive import fhr_comparison

    return fhr_comparison()


@pytest.mark.parametrize("ht", _DRIFT_CASES)
def test_captive_static_drift_forces_against_fhr(fhr_table, ht):
    r = next(r for r in fhr_table["static_drift_4deg"] if r["depth_to_draft"] == ht)
    assert abs(r["Y_model"] / r["Y_measured"] - 1) <= 0.20 and abs(r["N_model"] / r["N_measured"] - 1) <= 0.20


@pytest.mark.parametrize(("ht", "kn"), _SINK_CASES)
def test_captive_midship_sinkage_against_fhr(fhr_table, ht, kn):
    r = next(r for r in fhr_table["midship_sinkage"] if (r["depth_to_draft"], r["speed_kn"]) == (ht, kn))
    assert abs(r["model_m"] / r["measured_m"] - 1) <= (0.25 if kn == 3.5 else 0.15)
