"""Mixed-channel batches: every vessel sails its own channel in one Taichi batch (issue 16).

A vessel in a mixed batch must see exactly what it sees in a one-channel batch of its channel: the reset RNG
is keyed by (seed, vessel index, episode), so each vessel is compared with the vessel at the same index of a
one-channel batch built with the same settings (vessels of other channels there sail calm water and are
ignored).
"""

import dataclasses
from functools import cache

import numpy as np
import pytest

from channels.loader import load_channel
from navsim.env.batch import BatchChannelEnv
from navsim.errors import SimulationInputError
from navsim.geometry import ChannelGeometry, PackedGeometry, probe_geometry
from navsim.physics.confined import PAPER_TERMS

NAMES = ("porto-sudeste", "s-curve", "straight")
LOA, BEAM = 274.0, 48.0


@cache
def channel(name: str):
    return load_channel(name)


def _vessel_setup(n: int):
    vch = np.arange(n) % len(NAMES)
    # the Porto Sudeste vessels sail ebb and flood currents; the synthetic channels have no current pattern
    names = [("E08", "F04")[i % 2] if vch[i] == 0 else "calm" for i in range(n)]
    return vch, names


def _run(env: BatchChannelEnv, steps: int, seed: int):
    rng = np.random.default_rng(seed)
    rows = [env.reset(seed=seed)]
    for _ in range(steps):
        obs, rew, term, trunc, info = env.step(rng.integers(0, 5, size=env.n))
        done = info["_final"][:, None]  # final_obs / episode hold meaning only for the vessels that ended
        episode = np.stack([info["episode"][k] for k in ("return", "length", "fraction", "min_margin_m", "reason",
                                                         "rudder_changes")], axis=1)
        rows.append((obs, rew, term, trunc, np.where(done, info["final_obs"], 0.0), info["progress"],
                     np.where(done, episode, 0.0), env.segment_index))
    return rows


@pytest.mark.parametrize("mode,kwargs", [("segment", {}), ("segment", {"max_episode_steps": 6}),
                                         ("full", {"max_episode_steps": 12})])
def test_each_vessel_matches_its_single_channel_batch(mode: str, kwargs: dict) -> None:
    n, steps, seed = 12, 30, 3
    vch, names = _vessel_setup(n)
    common = dict(n_vessels=n, mode=mode, seed=seed, **kwargs)
    mixed = BatchChannelEnv([channel(c) for c in NAMES], ("E08", "F04", "calm"), vessel_channels=vch,
                            vessel_scenarios=names, **common)
    got = _run(mixed, steps, seed)
    for k, name in enumerate(NAMES):
        own = vch == k
        single_names = [s if own[i] else "calm" for i, s in enumerate(names)]
        single = BatchChannelEnv(channel(name), ("E08", "F04", "calm") if k == 0 else ("calm",),
                                 vessel_scenarios=single_names, **common)
        want = _run(single, steps, seed)
        np.testing.assert_array_equal(got[0][own], want[0][own])
        for t in range(1, steps + 1):
            for a, b in zip(got[t], want[t], strict=True):
                np.testing.assert_array_equal(a[own], b[own], err_msg=f"{name}, step {t}")
    # the vessels really sailed different channels: way-point counts differ, so do their observations
    assert len({g.n_segments for g in mixed.geometries}) == 3


def test_segment_starts_use_the_vessels_own_channel() -> None:
    n = 300
    vch = np.arange(n) % 3
    env = BatchChannelEnv([channel(c) for c in NAMES], ("calm",), n_vessels=n, seed=5)
    np.testing.assert_array_equal(env.vessel_channels, vch)  # default: i % K
    starts = []
    for ep in range(4):
        env.reset(seed=ep)
        starts.append(env.segment_index)
    starts = np.stack(starts)
    for k, name in enumerate(NAMES):
        n_start = channel(name).n_segments - 1  # SEGMENTS_PER_EPISODE = 2
        assert starts[:, vch == k].max() == n_start - 1
        assert starts[:, vch == k].min() == 0


def test_one_channel_list_is_a_single_channel() -> None:
    a = BatchChannelEnv("s-curve", ("calm",), n_vessels=5, seed=1)
    b = BatchChannelEnv(["s-curve"], ("calm",), n_vessels=5, seed=1)
    for x, y in zip(_run(a, 10, 1)[1:], _run(b, 10, 1)[1:], strict=True):
        for p, q in zip(x, y, strict=True):
            np.testing.assert_array_equal(p, q)


def test_invalid_mixed_settings() -> None:
    chans = [channel("s-curve"), channel("straight")]
    with pytest.raises(SimulationInputError, match="vessel_channels"):
        BatchChannelEnv(chans, ("calm",), n_vessels=4, vessel_channels=[0, 1, 2, 0])
    with pytest.raises(SimulationInputError, match="vessel_channels"):
        BatchChannelEnv(chans, ("calm",), n_vessels=4, vessel_channels=[0, 1])
    deep = dataclasses.replace(channel("straight"), name="straight-deep", min_depth_m=30.0)
    with pytest.raises(SimulationInputError, match="water depth"):  # the paper's model: one nominal depth
        BatchChannelEnv([channel("s-curve"), deep], ("calm",), n_vessels=4, physics=PAPER_TERMS, grounding=False)
    with pytest.raises(SimulationInputError, match="start_waypoint"):  # straight has 8 segments
        BatchChannelEnv(chans, ("calm",), n_vessels=4, mode="full", start_waypoint=10)


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_packed_geometry_matches_each_channel(precision: str) -> None:
    """The kernel geometry of channel k > 0 in a packed set equals that channel's own packing and the numpy twin."""
    geos = [ChannelGeometry(channel(c), precision) for c in NAMES]
    packed = PackedGeometry(geos)
    np.testing.assert_array_equal(packed.n_segments, [g.n_segments for g in geos])
    rng = np.random.default_rng(0)
    for k in (1, 2):
        g = geos[k]
        seg = rng.integers(0, g.n_segments, 200)
        a, b = g.waypoints[seg], g.waypoints[seg + 1]
        t = rng.uniform(0, 1, 200)[:, None]
        h = g.headings[seg]
        lateral = rng.uniform(-300, 300, 200)
        xy = a + t * (b - a) + lateral[:, None] * np.stack([np.cos(h), -np.sin(h)], axis=1)
        poses = np.column_stack([xy, h + rng.uniform(-0.5, 0.5, 200)])
        out = probe_geometry(packed, seg, poses, LOA, BEAM, channel=k)
        np.testing.assert_array_equal(out, probe_geometry(g, seg, poses, LOA, BEAM))
        cross, along, dist = g.segment_frame_numpy(seg, poses[:, 0], poses[:, 1])
        tol = 0.05 if precision == "float32" else 1e-6
        np.testing.assert_allclose(out[:, 0], cross, atol=tol)
        np.testing.assert_allclose(out[:, 1], along, atol=tol)
        np.testing.assert_allclose(out[:, 2], dist, atol=tol)
        for i in range(0, 200, 10):
            dl, dr, col = g.margin_clearance_numpy(int(seg[i]), *poses[i], LOA, BEAM)
            assert bool(out[i, 5]) == col
            np.testing.assert_allclose(out[i, 3:5], (dl, dr), atol=tol)
