"""What the float64 reference (:mod:`navsim.physics.reference`) reads of the depth set around the hull, and when:
the depth sampler, the midpoint pose where a step or a control interval samples, the bank geometry and squat
section held over a control interval, and the under-keel clearance points. The kernels' twins are in
:mod:`navsim.physics.samplers` and :mod:`navsim.physics.kernels`."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from navsim.fields.grid import FieldSet
from navsim.physics import confined as CW  # noqa: N812
from navsim.physics import squat as SQ  # noqa: N812
from navsim.physics.params import P
from navsim.timing import CONTROL_INTERVAL_S

#: depth_at(x, y, component=0): the depth (m) of the vessels' depth fields at points (N,) or (N, K); component 1
#: is the bank column weight (confined.column_weight), as the kernel reads it
DepthAt = Callable[..., np.ndarray]


def midpoint_pose(state: np.ndarray, dt: float) -> np.ndarray:
    """The state with x, y, psi moved on by dt/2 at its own ground velocity and yaw rate: where a control interval
    of dt samples the depth, the bank geometry and the squat section (held over it; a midpoint makes the hold second
    order in dt)."""
    mid = state.copy()
    psi, u, v, r = state[:, 2], state[:, 3], state[:, 4], state[:, 5]
    mid[:, 0] += 0.5 * dt * (u * np.sin(psi) + v * np.cos(psi))
    mid[:, 1] += 0.5 * dt * (u * np.cos(psi) - v * np.sin(psi))
    mid[:, 2] += 0.5 * dt * r
    return mid


def bank_geometry(state: np.ndarray, current: np.ndarray, params: np.ndarray,
                  depth_at: DepthAt) -> tuple[np.ndarray, np.ndarray]:
    """1/d2b (N,) of the section through midship perpendicular to the heading, and whether a side was limited
    (Lataire et al. 2009, :func:`navsim.physics.confined.bank_section_from_columns`; each side ends at its first
    dry node). The kernel evaluates it once per control interval, at :func:`midpoint_pose` (:func:`advance`)."""
    p = params
    x_, y_, psi, u, v = (state[:, k] for k in range(5))
    sn, cs = np.sin(psi), np.cos(psi)
    u_r = u - (current[:, 0] * sn + current[:, 1] * cs)
    v_r = v - (current[:, 0] * cs - current[:, 1] * sn)
    depth = depth_at(x_, y_)
    fnh = np.minimum(np.sqrt(u_r**2 + v_r**2) / np.sqrt(CW.GRAVITY * np.maximum(depth, 1e-3)),
                     CW.SQUAT_MAX_DEPTH_FROUDE)
    reach = p[P["beam"]] * (CW.BANK_REACH_FROUDE * fnh + CW.BANK_REACH_BASE)
    off = CW.bank_offsets_m(reach)  # (N, K), outward
    port_x, port_y = x_[:, None] - off * cs[:, None], y_[:, None] + off * sn[:, None]
    stbd_x, stbd_y = x_[:, None] + off * cs[:, None], y_[:, None] - off * sn[:, None]
    section = CW.bank_section_from_columns(depth_at(port_x, port_y, 1), depth_at(stbd_x, stbd_y, 1), reach,
                                           p[P["beam"]], p[P["draft"]], depth_port_m=depth_at(port_x, port_y),
                                           depth_starboard_m=depth_at(stbd_x, stbd_y))
    return section.inv_d2b, section.limited


def squat_section(state: np.ndarray, params: np.ndarray, depth_at: DepthAt) -> SQ.SquatSection:
    """The section through midship perpendicular to the heading for the squat (PIANC type, blockage; confined.
    squat_section), sampled out to half of Barrass's width of influence. The kernel evaluates it once per
    control interval, at :func:`midpoint_pose` (:func:`advance`)."""
    p = params
    x_, y_, psi = state[:, 0], state[:, 1], state[:, 2]
    sn, cs = np.sin(psi), np.cos(psi)
    width = p[P["influence_width"]]
    off = SQ.squat_section_offsets_m(width)[None, :]
    stbd = depth_at(x_[:, None] + off * cs[:, None], y_[:, None] - off * sn[:, None])
    port = depth_at(x_[:, None] - off * cs[:, None], y_[:, None] + off * sn[:, None])
    return SQ.squat_section(depth_at(x_, y_), port, stbd, p[P["beam"]], p[P["draft"]], width)


def sections(state: np.ndarray, params: np.ndarray, fields: FieldSet, current_ids: np.ndarray, hold_s: float,
             terms: CW.PhysicsTerms, depth_at: DepthAt | None) -> tuple:
    """The (bank, section, depth) an interval of ``hold_s`` seconds holds: :func:`bank_geometry`,
    :func:`squat_section` and the depth under midship (m) at its :func:`midpoint_pose` (None where the term is
    off, or without a depth field)."""
    bank = section = depth = None
    mid = midpoint_pose(state, hold_s)
    if terms.restricted and depth_at is not None:
        depth = depth_at(mid[:, 0], mid[:, 1])
    if terms.bank_effect and depth_at is not None:
        bank = bank_geometry(mid, fields.sample_numpy(current_ids, mid[:, 0], mid[:, 1])[0], params, depth_at)
    if terms.squat and depth_at is not None:
        section = squat_section(mid, params, depth_at)
    return bank, section, depth


def section_hold_steps(dt: float) -> int:
    """How many RK4 steps of ``dt`` one depth, bank geometry and squat section are held over: a control interval's
    (paper III-C; the last hold of an advance may be shorter)."""
    return max(int(CONTROL_INTERVAL_S / dt + 0.5), 1)


def clearance(state: np.ndarray, params: np.ndarray, depth_at: DepthAt, sinkage_bow_m: np.ndarray,
              sinkage_stern_m: np.ndarray) -> np.ndarray:
    """Under-keel clearance (m; (N, len(confined.UKC_POINTS))) at the keel and the bilge corners of both
    perpendiculars, each with the depth under it and its end's sinkage (m, + down)."""
    p = params
    px, py = CW.ukc_points_m(state[:, 0], state[:, 1], state[:, 2], p[P["lpp"]], p[P["beam"]])
    return CW.under_keel_clearance_m(depth_at(px, py), p[P["draft"]], sinkage_bow_m, sinkage_stern_m)


def depth_sampler(bathymetry: FieldSet | None, depth_ids: np.ndarray | None, n: int, draft_m: float) -> DepthAt | None:
    """depth_at(x, y, component=0) for points of shape (N,) or (N, K): vessel i reads its own depth field; the
    second component is filled with the bank column weight for a ship of draft ``draft_m`` (as the simulator)."""
    if bathymetry is None:
        return None
    ids = np.zeros(n, dtype=np.int64) if depth_ids is None else np.asarray(depth_ids, dtype=np.int64)
    filled = FieldSet(bathymetry.grids)
    filled.data[..., 1] = CW.column_weight(filled.data[..., 0], draft_m)

    def depth_at(x: np.ndarray, y: np.ndarray, component: int = 0) -> np.ndarray:
        shape = np.shape(x)
        idx = np.broadcast_to(ids.reshape((n,) + (1,) * (len(shape) - 1)), shape)
        value, _ = filled.sample_numpy(idx.ravel(), np.ravel(x), np.ravel(y))
        return value[:, component].reshape(shape)

    return depth_at
