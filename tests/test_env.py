"""The batched segmented-episode environment (paper Section III)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navsim.env import BatchChannelEnv
from navsim.env.spec import (
    DIVIDING_FACTORS,
    REASON_CHANNEL_END,
    REASON_COLLISION,
    REASON_SEGMENT_DONE,
    RUDDER_LEVELS,
    reward_term,
)
from navsim.errors import SimulationInputError

AMIDSHIPS = RUDDER_LEVELS.index(0.0)


def heading_keeper(obs: np.ndarray) -> np.ndarray:
    """Test-only P controller on cog_error and dist_to_path, with yaw damping (scaled observations)."""
    cog_error = obs[:, 1] * DIVIDING_FACTORS[1]
    cross = obs[:, 0] * DIVIDING_FACTORS[0]
    rate = obs[:, 2] * DIVIDING_FACTORS[2]
    wanted = cog_error + np.arctan(-cross / 400.0)
    command = (1.5 * wanted - 60.0 * rate) / math.radians(35.0)
    levels = np.array(RUDDER_LEVELS)
    return np.abs(np.clip(command, -0.5, 0.5)[:, None] - levels[None]).argmin(axis=1)


def test_observation_and_reward_follow_table_2_and_eqs_6_to_10():
    env = BatchChannelEnv("porto-sudeste", ["E08"], n_vessels=4, seed=3)
    env.reset(seed=3)
    obs, reward, terminated, truncated, info = env.step(np.full(4, AMIDSHIPS))
    state = env.sim.state_numpy().astype(np.float64)
    k = env.segment_index
    cross, along, dist = env.geometry.segment_frame_numpy(k, state[:, 0], state[:, 1])
    psi, u, v, r = state[:, 2], state[:, 3], state[:, 4], state[:, 5]
    vx, vy = u * np.sin(psi) + v * np.cos(psi), u * np.cos(psi) - v * np.sin(psi)
    cog = np.arctan2(vx, vy)
    cog_error = (env.geometry.headings[k] - cog + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(obs[:, 0], cross / 100.0, atol=1e-4)
    np.testing.assert_allclose(obs[:, 1], cog_error / (0.15 * math.pi), atol=1e-4)
    np.testing.assert_allclose(obs[:, 2], r / (0.0015 * math.pi), atol=1e-4)
    np.testing.assert_allclose(obs[:, 5], dist / 1000.0, atol=1e-4)
    np.testing.assert_allclose(obs[:, 6], env.geometry.next_diff[k], atol=1e-6)
    wind = np.array([0.0, -20 * 1852 / 3600])  # E08: 20 kn from N blows towards south
    np.testing.assert_allclose(obs[:, 3], (wind[0] * np.cos(psi) - wind[1] * np.sin(psi)) / 4.0, atol=1e-4)
    expected = [reward_term(obs[i, 1]) * reward_term(obs[i, 0]) * reward_term(obs[i, 2]) for i in range(4)]
    np.testing.assert_allclose(reward, expected, rtol=1e-5)
    assert reward_term(0.5, k=10.0) == pytest.approx(1.0 / 6.0)


def test_collision_gives_minus_ten_and_terminates():
    # full rudder to port on the straight channel drives the vessel into the left margin
    env = BatchChannelEnv("straight", ["calm"], n_vessels=1, mode="full", seed=0)
    env.reset(seed=0)
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(np.array([0]))
        if terminated[0] or truncated[0]:
            break
    assert terminated[0] and not truncated[0]
    assert info["episode"]["reason"][0] == REASON_COLLISION
    assert info["episode"]["collided"][0] == 1.0
    product = reward_term(info["final_obs"][0, 1]) * reward_term(info["final_obs"][0, 0]) * reward_term(
        info["final_obs"][0, 2])
    assert reward[0] == pytest.approx(product - 10.0, abs=1e-5)
    assert obs[0, 0] < 0 or info["final_obs"][0, 0] < 0  # ended on the left of the path


def test_segment_ends_exactly_when_second_waypoint_ahead_is_passed():
    env = BatchChannelEnv("straight", ["calm"], n_vessels=3, seed=11)
    obs = env.reset(seed=11)
    start = env.segment_index.copy()
    for _ in range(100):
        before = env.segment_index.copy()
        obs, reward, terminated, truncated, info = env.step(heading_keeper(obs))
        done = terminated | truncated
        after_state = env.sim.state_numpy()
        for i in np.flatnonzero(done):
            assert info["episode"]["reason"][i] in (REASON_SEGMENT_DONE, REASON_CHANNEL_END)
            if info["episode"]["reason"][i] == REASON_SEGMENT_DONE:
                assert truncated[i] and not terminated[i]
                assert before[i] == start[i] + 1  # it was on the second segment
                wp = env.geometry.waypoints[start[i] + 2]
                _, along, _ = env.geometry.segment_frame_numpy(start[i] + 1, after_state[i, 0], after_state[i, 1])
                assert along >= env.geometry.lengths[start[i] + 1]  # passed the second way-point ahead
                assert np.hypot(*(after_state[i, :2] - wp)) < 60.0
                assert env.segment_index[i] == start[i] + 2  # the next episode starts there, same ship
                np.testing.assert_allclose(obs[i], info["final_obs"][i])
        not_done = ~done
        assert np.all(env.segment_index[not_done] <= start[not_done] + 1)
        start = np.where(done, env.segment_index, start)
        if done.sum() >= 3:
            break
    assert env.step_count < 100


def test_rudder_amidships_collides_on_a_curved_channel():
    env = BatchChannelEnv("s-curve", ["calm"], n_vessels=1, mode="full", seed=0)
    env.reset(seed=0)
    for _ in range(600):
        _, _, terminated, truncated, info = env.step(np.array([AMIDSHIPS]))
        if terminated[0] or truncated[0]:
            break
    assert info["episode"]["reason"][0] == REASON_COLLISION
    assert 0.05 < info["episode"]["fraction"][0] < 0.6


def test_heading_keeper_completes_the_straight_channel():
    env = BatchChannelEnv("straight", ["calm"], n_vessels=1, mode="full", seed=0)
    obs = env.reset(seed=0)
    for _ in range(400):
        obs, _, terminated, truncated, info = env.step(heading_keeper(obs))
        if terminated[0] or truncated[0]:
            break
    assert info["episode"]["reason"][0] == REASON_CHANNEL_END
    assert info["episode"]["fraction"][0] == pytest.approx(1.0)
    assert info["episode"]["min_margin_m"][0] > 50.0


def test_same_seed_same_start_waypoints_and_trajectories():
    runs = []
    for _ in range(2):
        env = BatchChannelEnv("porto-sudeste", ["E04", "F08"], n_vessels=16, seed=5)
        env.reset(seed=5)
        rng = np.random.default_rng(0)
        starts = [env.segment_index.copy()]
        for _ in range(40):
            env.step(rng.integers(0, 5, 16))
            starts.append(env.segment_index.copy())
        runs.append((np.array(starts), env.sim.state_numpy()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    other = BatchChannelEnv("porto-sudeste", ["E04", "F08"], n_vessels=16)
    other.reset(seed=6)
    first = runs[0][0][0]
    assert not np.array_equal(other.segment_index, first)


def test_batch_mixes_scenarios_per_vessel():
    env = BatchChannelEnv("porto-sudeste", ["E04", "E08", "F04", "F08"], n_vessels=8)
    assert list(env.vessel_scenarios) == ["E04", "E08", "F04", "F08"] * 2
    ids = env.sim.field_ids_numpy()
    assert len({tuple(r) for r in ids}) == 4


def test_bad_actions_raise_clear_errors():
    env = BatchChannelEnv("straight", ["calm"], n_vessels=2)
    with pytest.raises(SimulationInputError, match="reset"):
        env.step(np.array([2, 2]))
    env.reset(seed=0)
    with pytest.raises(SimulationInputError, match="shape"):
        env.step(np.array([2]))
    with pytest.raises(SimulationInputError, match="outside"):
        env.step(np.array([2, 5]))
    with pytest.raises(SimulationInputError, match="integers"):
        env.step(np.array([0.5, 1.0]))
    with pytest.raises(SimulationInputError, match="mode"):
        BatchChannelEnv("straight", ["calm"], n_vessels=2, mode="sideways")


def test_start_offsets_perturb_every_start():
    env = BatchChannelEnv("straight", ["calm"], n_vessels=3, mode="full")
    env.set_start_offsets(lateral_m=np.array([-20.0, 0.0, 30.0]), heading_rad=0.05, speed_mps=-0.5)
    obs = env.reset(seed=0)
    np.testing.assert_allclose(obs[:, 0], [-0.2, 0.0, 0.3], atol=1e-4)
    state = env.sim.state_numpy()
    np.testing.assert_allclose(state[:, 3], 3.5, atol=1e-5)
    np.testing.assert_allclose(state[:, 2], env.geometry.headings[0] + 0.05, atol=1e-5)
    with pytest.raises(SimulationInputError, match="speed"):
        env.set_start_offsets(speed_mps=-5.0)
