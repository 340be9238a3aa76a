"""Land shadows water (issue 29, item 2): the lateral bank integral of each side ends at its first dry node, in
the float64 section (navsim.physics.confined), the reference and the kernel alike."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from navsim.fields.grid import FieldGrid, FieldSet
from navsim.physics import confined as C  # noqa: N812
from navsim.physics.confined import RESTRICTED_TERMS
from navsim.physics.params import build_params
from navsim.physics.reference import advance, bank_geometry, depth_sampler
from navsim.physics.simulator import BatchSimulator
from navsim.vessels import load_vessel

SUEZMAX = load_vessel("suezmax")
B, T = SUEZMAX.beam_m, SUEZMAX.draft_m
REACH = C.bank_reach_m(B, 4.0, 19.0)  # the Suezmax at 4 m/s in 19 m: 309 m
Y = C.bank_offsets_m(REACH)  # node offsets from the centreline (m), outward
OPEN = np.full_like(Y, 19.0)


def _stbd(*land: tuple[float, float]) -> np.ndarray:
    """19 m water to starboard but for the land strips (from, to) m off the centreline (elevation 3 m)."""
    depth = OPEN.copy()
    for lo, hi in land:
        depth[(Y >= lo) & (Y < hi)] = -3.0
    return depth


def _inv_d2b(stbd: np.ndarray, port: np.ndarray = OPEN) -> float:
    return float(C.bank_section(port, stbd, REACH, B, T).inv_d2b)


def test_a_quay_backed_by_land_then_water_pulls_as_a_quay_with_no_water_behind():
    """The issue's reproducer: the quay face 30 m off the ship's side, 200 m of land, then water (was -6.16)."""
    face = 0.5 * B + 30.0
    behind = _inv_d2b(_stbd((face, face + 200.0)))
    assert behind == _inv_d2b(_stbd((face, np.inf)))
    assert behind == pytest.approx(-10.41, abs=0.01)


def test_a_pier_narrower_than_50_m_and_an_island_shadow_the_water_beyond_them():
    face = 0.5 * B + 30.0
    quay = _inv_d2b(_stbd((face, np.inf)))
    assert _inv_d2b(_stbd((face, face + 40.0))) == quay  # a 40 m pier: was -1.15, 89 % short
    island = _stbd((120.0, 300.0))  # an island 96 m off the ship's side, water all round it
    assert _inv_d2b(island) == _inv_d2b(_stbd((120.0, np.inf))) < 0.0
    assert _inv_d2b(OPEN, island) == -_inv_d2b(island)  # the same island to port
    assert _inv_d2b(island) > quay  # farther land pulls less
    # water before the first dry node still counts: a shoal (not land) in front of the island changes the force
    shoal = island.copy()
    shoal[Y < 100.0] = np.where(Y[Y < 100.0] > 60.0, 5.0, 19.0)
    assert _inv_d2b(shoal) < _inv_d2b(island)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(-10.0, 30.0), min_size=len(Y), max_size=len(Y)),
       st.lists(st.floats(-10.0, 30.0), min_size=len(Y), max_size=len(Y)))
def test_every_node_beyond_the_first_dry_one_counts_nothing(port, stbd):
    def cut(depths):
        d = np.array(depths)
        dry = np.flatnonzero(d <= 0.0)
        if dry.size:
            d[dry[0]:] = 0.0
        return d

    a = C.bank_section(np.array(port), np.array(stbd), REACH, B, T)
    b = C.bank_section(cut(port), cut(stbd), REACH, B, T)
    assert a.inv_d2b == b.inv_d2b and a.m_eq == b.m_eq and a.limited == b.limited


def _grid(depth_of_x, x0: float = -1500.0, dx: float = 10.0, nx: int = 301) -> FieldSet:
    """A depth field uniform along y (north), ``depth_of_x`` across."""
    xs = x0 + dx * np.arange(nx)
    ys = np.arange(-3000.0, 9000.1, 100.0)
    values = np.zeros((len(ys), nx, 2))
    values[:, :, 0] = depth_of_x(xs)[None, :]
    return FieldSet([FieldGrid(xs[0], ys[0], dx, 100.0, values, name="shore")])


def test_dry_is_the_bilinear_depth_at_or_above_zero_not_a_zero_column_weight():
    """A node 3/4 of the way from a 19 m node to a node 19 m above the water: the depth there is -9.5 m (dry),
    its interpolated column weight is still 1/4 of the water's. The side ends there (docs/design_notes.md)."""
    k = 7
    wet_node = Y[k] - 7.5
    grid = _grid(lambda x: np.where(x <= wet_node + 1e-6, 19.0, -19.0), x0=wet_node - 1500.0, nx=301)
    params = build_params(SUEZMAX, 19.0, terms=RESTRICTED_TERMS)
    state = np.array([[0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0]])
    inv, _ = bank_geometry(state, np.zeros((1, 2)), params, depth_sampler(grid, None, 1, T))
    ends_at_k = OPEN.copy()
    ends_at_k[k:] = 0.0
    assert not C.bank_section(OPEN, ends_at_k, REACH, B, T).limited
    assert float(inv[0]) == pytest.approx(_inv_d2b(ends_at_k), rel=1e-12)  # -10.41
    quarter = OPEN.copy()  # what a zero-column-weight test would give: node k's quarter weight counted (-9.01)
    quarter[k] = -3.0 * T * np.log(1.0 - 0.25 * C.column_weight(19.0, T))
    quarter[k + 1:] = 0.0
    assert abs(_inv_d2b(quarter) - _inv_d2b(ends_at_k)) > 1.0


def _pier_and_island(x):
    """19 m water; a 40 m pier at x 60..100 m (3 m high) and an island at x -200..-120 m (5 m high)."""
    return np.where((x >= 60.0) & (x <= 100.0), -3.0, np.where((x >= -200.0) & (x <= -120.0), -5.0, 19.0))


def _sail(bathy: FieldSet, x0: list[float], psi0: list[float]):
    n = len(x0)
    sim = BatchSimulator(n, "suezmax", precision="float64", bathymetry=bathy, dt=2.0)
    s0 = np.zeros((n, 7))
    s0[:, 0], s0[:, 2], s0[:, 3] = x0, psi0, 4.0
    sim.set_state(s0)
    sim.set_rudder_levels(np.zeros(n))
    sim.step(6)  # 60 s
    return sim, s0


def test_kernel_shadows_as_the_reference_near_a_pier_and_an_island():
    bathy = _grid(_pier_and_island)
    sim, s0 = _sail(bathy, [0.0, -40.0, 180.0, -300.0], [0.0, 0.03, -0.02, 0.0])
    cmd = sim.command_numpy()
    n = len(s0)
    calm = FieldSet([FieldGrid.uniform(0.0, 0.0, name="calm")])
    ref = advance(s0, cmd[:, 0], cmd[:, 1], sim.params_f64, calm, np.zeros(n, int), np.zeros(n, int), sim.h,
                  6 * sim.n_substeps, terms=RESTRICTED_TERMS, bathymetry=bathy)
    got = sim.state_numpy()
    # float64 kernel against the numpy reference after 60 s and 240 m: micrometres (fast-math reassociation and
    # libm differences; 1.2e-6 m measured with every term on, 1e-7 m with the bank effect off)
    assert np.abs(got[:, :2] - ref[:, :2]).max() < 5e-6 and np.abs(got[:, 2:6] - ref[:, 2:6]).max() < 1e-7
    # the kernel's shadow: west of the pier, the water east of it counts nothing (land to the grid's edge instead)
    walled = _grid(lambda x: np.where(x >= 60.0, -3.0, _pier_and_island(x)))
    west, _ = _sail(walled, [0.0, -40.0], [0.0, 0.03])
    assert np.abs(west.state_numpy() - got[:2]).max() < 1e-9
    assert got[0, 4] > 0.0 and got[0, 5] < 0.0  # pulled towards the pier (starboard), bow pushed away


def test_the_depth_meta_says_which_fields_have_no_dry_node():
    from navsim.physics.samplers import DM_ALL_WET, DM_INV_DX, depth_field_meta

    small = FieldGrid(0.0, 0.0, 10.0, 10.0, np.full((3, 3, 2), 12.0), name="small")  # padded in the set below
    sets = FieldSet([_grid(_pier_and_island).grids[0], small, _grid(lambda x: np.full_like(x, 19.0)).grids[0]])
    meta = depth_field_meta(sets)
    assert list(meta[:, DM_ALL_WET]) == [0.0, 1.0, 1.0] and meta[0, DM_INV_DX] == 0.1


def test_one_launch_over_several_control_intervals_retakes_the_sections_as_the_reference():
    """The bank geometry and the squat section are held over a control interval (reference.section_hold_steps):
    an advance of 25 s in one launch (13 steps of 1.92 s) takes them at steps 0, 5 and 10, in the kernel as in the
    float64 reference; a ship heading for the pier feels the change."""
    from navsim.physics.reference import rk4_step, section_hold_steps, sections
    from navsim.physics.simulator import substeps_for

    bathy = _grid(_pier_and_island)
    n_steps, h = substeps_for(25.0, 2.0, control_interval_s=float("inf"))
    assert (n_steps, section_hold_steps(h)) == (13, 5)
    sim = BatchSimulator(2, "suezmax", precision="float64", bathymetry=bathy, dt=2.0)
    s0 = np.zeros((2, 7))
    s0[:, 0], s0[:, 2], s0[:, 3] = [0.0, -60.0], [0.3, -0.3], 4.0  # heading for the pier, for the island
    sim.set_state(s0)
    sim.set_rudder_levels(np.zeros(2))
    sim.advance(25.0)
    cmd = sim.command_numpy()
    calm = FieldSet([FieldGrid.uniform(0.0, 0.0, name="calm")])
    ref = advance(s0, cmd[:, 0], cmd[:, 1], sim.params_f64, calm, np.zeros(2, int), np.zeros(2, int), h, n_steps,
                  terms=RESTRICTED_TERMS, bathymetry=bathy)
    got = sim.state_numpy()
    assert np.abs(got[:, :2] - ref[:, :2]).max() < 5e-6 and np.abs(got[:, 2:6] - ref[:, 2:6]).max() < 1e-7
    ids = np.zeros(2, int)
    depth_at = depth_sampler(bathy, None, 2, T)
    held = sections(s0, sim.params_f64, calm, ids, n_steps * h, RESTRICTED_TERMS, depth_at)  # one 25 s hold instead
    once = s0.copy()
    for _ in range(n_steps):
        once = rk4_step(once, cmd[:, 0], cmd[:, 1], sim.params_f64, calm, ids, ids, h, terms=RESTRICTED_TERMS,
                        bathymetry=bathy, held=held)
    assert np.abs(once[:, 4:6] - ref[:, 4:6]).max() > 1e3 * np.abs(got[:, 4:6] - ref[:, 4:6]).max()
