"""Squat by cross-section (issue 29, item 3): the PIANC channel type and blockage from the depth across the ship,
Römisch's (1989) bow and stern sinkage, validated against the FHR KVLCC2 and MASHCON 2009 container data.

The tolerances below were declared (and committed) before the comparison was first run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navsim.physics import confined as C  # noqa: N812
from navsim.physics import squat as SQ  # noqa: N812
from navsim.vessels import load_vessel

SUEZMAX = load_vessel("suezmax")
KVLCC2 = load_vessel("kvlcc2")
KNOT = 1852.0 / 3600.0

#: FHR KVLCC2 (SIMMAN 2014 shallow-water workbook, scale 1/75, tank 7 m wide): full-scale mid-ship sinkage (m) and
#: running trim x L_pp (m), straight ahead
FHR_MID = {(1.8, 3.5): 0.030, (1.8, 5.6): 0.099, (1.8, 7.0): 0.157, (1.5, 3.5): 0.054, (1.5, 5.6): 0.125,
           (1.5, 7.0): 0.197, (1.2, 3.5): 0.067, (1.2, 5.6): 0.166, (1.2, 7.0): 0.259}
FHR_TRIM_12_7KN = 0.217
#: MASHCON 2009 open data, subset 1: container model T 0.180 m, h 0.243 m, bank V (1:8 surface piercing, toe at
#: +0.530 m), tank wall at -3.5 m; sinkage fore / aft (mm) by ship position y00 (m) and speed (m/s)
MASHCON_SINKAGE_MM = {(-0.920, 0.458): (2.4, 2.2), (-0.920, 0.572): (4.5, 4.0), (-0.920, 0.687): (6.9, 6.4),
                      (-0.920, 0.801): (9.6, 10.8), (0.000, 0.458): (2.9, 2.7), (0.000, 0.572): (4.8, 4.4),
                      (0.000, 0.687): (7.7, 7.1), (0.000, 0.801): (10.4, 14.1)}
MASHCON_MODEL = {"lpp": 4.01, "beam": 0.530, "draft": 0.180, "cb": 0.66}  # L_pp as used by the pi-BEM scripts

# --- declared tolerances (before the comparison)
TOL_FHR_MID = 0.15  # +-15 % at 5.6 and 7 kn
TOL_FHR_MID_SLOW = 0.25  # +-25 % at 3.5 kn (sub-newton model forces)
TOL_FHR_TRIM_RATIO = 0.40  # trim / mid within +-40 % of the measured 0.84, bow down
TOL_MASHCON = 0.30  # the larger of fore / aft sinkage within +-30 %


def _section(profile, y_ship: float, depth_mid: float, beam: float, draft: float, cb: float):
    width = SQ.influence_width_m(beam, cb)
    off = SQ.squat_section_offsets_m(width)
    port = profile(y_ship - off)
    stbd = profile(y_ship + off)
    return SQ.squat_section(depth_mid, port, stbd, beam, draft, width)


def _fhr(ht: float, kn: float):
    T = KVLCC2.draft_m
    h = ht * T
    half = 0.5 * 7.0 * 75.0  # the tank's half-width at full scale (m)

    def profile(y):
        return np.where(np.abs(y) < half, h, 0.0)

    sec = _section(profile, 0.0, h, KVLCC2.beam_m, T, KVLCC2.block_coefficient)
    bow, stern, _ = SQ.romisch_squat_m(kn * KNOT, h, sec.phi, sec.canal_speed_mps, KVLCC2.lpp_m, KVLCC2.beam_m, T,
                                      KVLCC2.block_coefficient)
    return sec, float(bow), float(stern)


#: the points the model misses (first comparison run, with the tolerances above): strict expected failures, not
#: widened bands. Römisch over-predicts the KVLCC2 mid-ship sinkage at h/T 1.5 (+22 to +37 %) and 1.8 (+37 to
#: +123 %); at h/T 1.2 (+8, +12, +25 %) it is within the tolerance.
_FHR_MISSES = {(1.5, 3.5), (1.5, 5.6), (1.5, 7.0), (1.8, 3.5), (1.8, 5.6), (1.8, 7.0)}


@pytest.mark.parametrize(("ht", "kn"), [pytest.param(*k, marks=pytest.mark.xfail(strict=True, reason="Römisch high"))
                                        if k in _FHR_MISSES else k for k in sorted(FHR_MID)])
def test_kvlcc2_midship_sinkage_against_fhr(ht, kn):
    sec, bow, stern = _fhr(ht, kn)
    assert int(sec.kind) == SQ.SECTION_UNRESTRICTED  # the 9-beam tank lies beyond the width of influence
    tol = TOL_FHR_MID_SLOW if kn == 3.5 else TOL_FHR_MID
    assert 0.5 * (bow + stern) == pytest.approx(FHR_MID[(ht, kn)], rel=tol)


def test_kvlcc2_trims_by_the_bow_as_measured():
    _, bow, stern = _fhr(1.2, 7.0)
    mid, trim = 0.5 * (bow + stern), bow - stern
    assert trim > 0  # full ship (C_B 0.81): the bow governs
    assert trim / mid == pytest.approx(FHR_TRIM_12_7KN / FHR_MID[(1.2, 7.0)], rel=TOL_FHR_TRIM_RATIO)
    assert trim / mid != pytest.approx(2.0 * (C.ICORELS_BOW_COEFFICIENT - C.TUCK_MIDSHIP_COEFFICIENT)
                                       / C.TUCK_MIDSHIP_COEFFICIENT, rel=0.05)  # not the old fixed ratio 1.29


def _mashcon(y00: float, u: float):
    m = MASHCON_MODEL
    h = 0.243

    def profile(y):
        return np.where(y < -3.5, 0.0, np.where(y <= 0.530, h, np.maximum(h - (y - 0.530) / 8.0, 0.0)))

    sec = _section(profile, y00, h, m["beam"], m["draft"], m["cb"])
    bow, stern, _ = SQ.romisch_squat_m(u, h, sec.phi, sec.canal_speed_mps, m["lpp"], m["beam"], m["draft"], m["cb"])
    return sec, 1e3 * float(bow), 1e3 * float(stern)


#: misses: at the tank centre (y00 = 0, the bank's toe 0.27 m off the ship's side) the model's stern sinkage is
#: +47, +39, +35 % high at 0.458-0.687 m/s (+29 % at 0.801, inside); at the hydro-geometric centre -14 to +20 %.
#: (First run, with 16 strips a side: +52, +44, +42, +39 % and -12 to +23 %; the tolerance is unchanged.)
_MASHCON_MISSES = {(0.000, 0.458), (0.000, 0.572), (0.000, 0.687)}


@pytest.mark.parametrize(("y00", "u"), [pytest.param(*k, marks=pytest.mark.xfail(strict=True, reason="see docs"))
                                        if k in _MASHCON_MISSES else k for k in sorted(MASHCON_SINKAGE_MM)])
def test_container_sinkage_against_mashcon(y00, u):
    sec, bow, stern = _mashcon(y00, u)
    # at the tank centre the bank pierces the surface within the width of influence (a canal); at the
    # hydro-geometric centre the wall is 0.01 m beyond the last strip and the 1:8 bank shoals it (a trench)
    assert int(sec.kind) == (SQ.SECTION_CANAL if y00 == 0.0 else SQ.SECTION_TRENCH)
    assert max(bow, stern) == pytest.approx(max(MASHCON_SINKAGE_MM[(y00, u)]), rel=TOL_MASHCON)


def test_a_fine_ship_trims_by_the_stern_and_a_full_one_by_the_bow():
    kcs = load_vessel("kcs")
    for v, bow_governs in ((kcs, False), (SUEZMAX, True)):
        bow, stern, _ = SQ.romisch_squat_m(4.0, 1.2 * v.draft_m, 0.0, 1.0, v.lpp_m, v.beam_m, v.draft_m,
                                          v.block_coefficient)
        assert (bow > stern) == bow_governs, v.name


def _porto(offset: float = 0.0, half_width: float = 103.0, outside: float = 11.0):
    from navsim.fields.bathymetry import cross_section_depth

    def profile(y):
        return cross_section_depth(np.abs(y - offset) - half_width, 19.0, outside, 5.0)

    return _section(profile, 0.0, float(profile(np.array([0.0]))[0]), SUEZMAX.beam_m, SUEZMAX.draft_m,
                    SUEZMAX.block_coefficient)


def _squat(sec, speed=4.0, depth=19.0):
    v = SUEZMAX
    bow, stern, limited = SQ.romisch_squat_m(speed, depth, sec.phi, sec.canal_speed_mps, v.lpp_m, v.beam_m,
                                            v.draft_m, v.block_coefficient)
    return float(bow), float(stern), bool(limited)


def test_porto_sudeste_is_a_trench_with_more_squat_than_open_water():
    trench = _porto()
    assert int(trench.kind) == SQ.SECTION_TRENCH
    assert float(trench.phi) == pytest.approx(8.0 / 19.0)  # h_T / h of the 19 m trench in the 11 m overbank
    open_water = _porto(outside=19.0)
    assert int(open_water.kind) == SQ.SECTION_UNRESTRICTED and float(open_water.phi) == 0.0
    canal = _porto(half_width=60.0, outside=0.0)  # banks piercing the surface within the width of influence
    assert int(canal.kind) == SQ.SECTION_CANAL
    b_open, b_trench, b_canal = (_squat(s)[0] for s in (open_water, trench, canal))
    assert b_open < b_trench < b_canal
    assert b_open == pytest.approx(0.49, abs=0.01)  # Römisch, unrestricted, Suezmax at 4 m/s in 19 m
    assert b_trench >= 1.1 * b_open


def test_blockage_is_the_ship_section_over_the_wet_section_within_the_width_of_influence():
    width = SQ.influence_width_m(SUEZMAX.beam_m, SUEZMAX.block_coefficient)
    assert width == pytest.approx((7.7 + 20.0 * (1 - 0.81) ** 2) * SUEZMAX.beam_m)
    uniform = _porto(outside=19.0)
    assert float(uniform.blockage) == pytest.approx(SUEZMAX.beam_m * SUEZMAX.draft_m / (width * 19.0), rel=1e-9)
    trench, canal = _porto(), _porto(half_width=60.0, outside=0.0)
    assert float(uniform.blockage) < float(trench.blockage) < float(canal.blockage)


def test_squat_grows_with_speed_blockage_and_shallowness_and_is_symmetric():
    sec = _porto()
    assert _squat(sec, 3.0)[0] < _squat(sec, 4.0)[0] < _squat(sec, 5.0)[0]
    assert _squat(sec, 4.0, 18.0)[0] > _squat(sec, 4.0, 19.0)[0]
    left, right = _porto(offset=40.0), _porto(offset=-40.0)
    assert float(left.blockage) == pytest.approx(float(right.blockage)) and int(left.kind) == int(right.kind)
    assert _squat(sec, 40.0)[2]  # Fnh far beyond 0.7: limited


def test_the_section_is_vectorised_and_land_ends_a_side():
    width = SQ.influence_width_m(SUEZMAX.beam_m, SUEZMAX.block_coefficient)
    off = SQ.squat_section_offsets_m(width)
    wet = np.full((2, len(off)), 19.0)
    quay = wet.copy()
    quay[1, 3] = 0.0  # dry land at the fourth node; the water behind it must not count
    sec = SQ.squat_section(np.array([19.0, 19.0]), wet, quay, SUEZMAX.beam_m, SUEZMAX.draft_m, width)
    assert list(sec.kind) == [SQ.SECTION_UNRESTRICTED, SQ.SECTION_CANAL]
    dy = 0.5 * width / len(off)
    assert float(sec.blockage[1]) == pytest.approx(SUEZMAX.beam_m * SUEZMAX.draft_m
                                                   / (19.0 * dy * (len(off) + 3)), rel=1e-9)
    assert math.isfinite(float(sec.canal_speed_mps[1])) and SQ.SECTION_NAMES[SQ.SECTION_TRENCH] == "trench"


def test_kernel_records_the_section_type_and_blockage_as_the_reference_computes_them():
    from navsim.fields.grid import FieldGrid, FieldSet
    from navsim.physics import reference
    from navsim.physics.kernels import D_BLOCKAGE, D_SECTION, D_SINK_BOW, D_SINK_STERN
    from navsim.physics.simulator import BatchSimulator

    xs = np.arange(-1500.0, 1500.1, 10.0)
    ys = np.arange(-2000.0, 4000.1, 100.0)
    depth = np.where(np.abs(xs) <= 103.0, 19.0, np.maximum(11.0, 19.0 - (np.abs(xs) - 103.0) / 5.0))
    depth = np.where((xs > 600.0) & (xs < 700.0), -2.0, depth)  # a pier: land 100 m wide, water behind it
    depth = np.where(xs > 500.0, np.where(depth > 0, 19.0, depth), depth)
    values = np.zeros((len(ys), len(xs), 2))
    values[:, :, 0] = depth[None, :]
    bathy = FieldSet([FieldGrid(xs[0], ys[0], 10.0, 100.0, values, name="trench and pier")])
    sim = BatchSimulator(3, "suezmax", precision="float64", bathymetry=bathy, dt=2.0)
    s0 = np.zeros((3, 7))
    s0[:, 0] = [0.0, 560.0, 1200.0]  # trench axis; 40 m from the pier's face; open 19 m water
    s0[:, 3] = 4.0
    sim.set_state(s0)
    sim.step(1)
    diag = sim.diagnostics_numpy()
    assert list(diag[:, D_SECTION]) == [SQ.SECTION_TRENCH, SQ.SECTION_CANAL, SQ.SECTION_UNRESTRICTED]
    depth_at = reference.depth_sampler(bathy, None, 3, SUEZMAX.draft_m)  # held over the control interval
    sec = reference.squat_section(reference.midpoint_pose(s0, sim.n_substeps * sim.h), sim.params_f64, depth_at)
    assert diag[:, D_BLOCKAGE] == pytest.approx(sec.blockage, rel=1e-9)
    assert diag[1, D_SINK_BOW] > diag[0, D_SINK_BOW] > diag[2, D_SINK_BOW] > 0  # canal > trench > open water
    assert np.all(diag[:, D_SINK_STERN] < diag[:, D_SINK_BOW])  # a full ship trims by the bow


_depths = st.lists(st.floats(-50.0, 400.0, allow_nan=False), min_size=SQ.SQUAT_SECTION_NODES,
                   max_size=SQ.SQUAT_SECTION_NODES)


@settings(max_examples=40, deadline=None)
@given(port=_depths, stbd=_depths, mid=st.floats(17.5, 400.0), speed=st.floats(0.0, 30.0))
def test_any_section_gives_a_finite_squat_of_a_known_type_and_mirroring_changes_nothing(port, stbd, mid, speed):
    v = SUEZMAX
    width = SQ.influence_width_m(v.beam_m, v.block_coefficient)
    args = (v.beam_m, v.draft_m, width)
    a = SQ.squat_section(mid, np.array(port), np.array(stbd), *args)
    b = SQ.squat_section(mid, np.array(stbd), np.array(port), *args)
    assert int(a.kind) in (SQ.SECTION_UNRESTRICTED, SQ.SECTION_TRENCH, SQ.SECTION_CANAL) and int(a.kind) == int(b.kind)
    assert 0.0 < float(a.blockage) <= SQ.SQUAT_MAX_BLOCKAGE and float(a.blockage) == pytest.approx(float(b.blockage))
    assert 0.0 <= float(a.phi) <= 1.0 and float(a.canal_speed_mps) > 0.0
    bow, stern, _ = SQ.romisch_squat_m(speed, mid, a.phi, a.canal_speed_mps, v.lpp_m, v.beam_m, v.draft_m,
                                      v.block_coefficient)
    assert np.isfinite(bow) and np.isfinite(stern) and 0.0 <= float(stern) <= float(bow)
