"""The native Gymnasium vector environment over one Taichi batch: spaces, infos, auto-reset modes, seeding."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from navsim.env import registration
from navsim.env.gym_env import OBS_HIGH, OBS_LOW
from navsim.env.spec import OBS_DIM
from navsim.env.vector_env import ChannelVectorEnv
from navsim.errors import SimulationInputError

STRAIGHT = {"channel": "straight", "scenario": "calm"}
N = 4
HARD_STARBOARD, AMIDSHIPS = 4, 2


@pytest.fixture(scope="module")
def venv():
    env = ChannelVectorEnv(N, **STRAIGHT)
    yield env
    env.close()


def _first_obs(env: ChannelVectorEnv, k: np.ndarray) -> np.ndarray:
    """The first observation of an episode at way-point k on the straight calm channel (on the path)."""
    obs = np.zeros((len(k), OBS_DIM), dtype=np.float32)
    obs[:, 5] = env.batch.geometry.lengths[k] / 1000.0
    return obs


def test_make_vec_gives_the_native_class():
    env = gym.make_vec(registration.ENV_ID, num_envs=3, **STRAIGHT)
    assert type(env) is ChannelVectorEnv and env.num_envs == 3
    assert env.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert env.spec.id == registration.ENV_ID
    assert env.single_observation_space == gym.make(registration.ENV_ID, **STRAIGHT).observation_space
    assert env.observation_space.shape == (3, OBS_DIM) and env.observation_space.dtype == np.float32
    assert env.action_space == gym.spaces.MultiDiscrete([5, 5, 5])
    env.close()
    env.close()  # idempotent
    with pytest.raises(SimulationInputError, match="closed"):
        env.reset()


def test_reset_and_step_shapes_and_dtypes(venv):
    obs, infos = venv.reset(seed=0)
    assert obs.shape == (N, OBS_DIM) and obs.dtype == np.float32 and obs in venv.observation_space
    np.testing.assert_allclose(obs, _first_obs(venv, infos["start_waypoint"]), atol=1e-6)
    assert infos["_start_waypoint"].all() and infos["progress"].dtype == np.float64
    obs, rew, term, trunc, infos = venv.step(np.full(N, AMIDSHIPS))
    assert obs.shape == (N, OBS_DIM) and obs.dtype == np.float32 and obs in venv.observation_space
    assert rew.shape == (N,) and rew.dtype == np.float64
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_ and term.shape == trunc.shape == (N,)
    assert set(infos) == {"progress", "_progress"}
    assert np.all((OBS_LOW <= obs) & (obs <= OBS_HIGH))


def test_same_step_autoreset_after_collision(venv):
    venv.reset(seed=3)
    for _ in range(60):
        obs, rew, term, trunc, infos = venv.step(np.full(N, HARD_STARBOARD))
        if (term | trunc).any():
            break
    done = term | trunc
    assert term.all() and not trunc.any()  # identical vessels on a straight calm channel collide together
    assert np.all(rew < -9.0)
    # the returned observation is the next episode's first one; the terminal one is in final_obs
    np.testing.assert_allclose(obs, _first_obs(venv, infos["start_waypoint"]), atol=1e-6)
    assert infos["_final_obs"].tolist() == done.tolist() and infos["final_obs"].dtype == object
    final = np.stack(infos["final_obs"])
    assert final.shape == (N, OBS_DIM) and final.dtype == np.float32 and np.all(np.abs(final[:, 0]) > 0.3)
    fi = infos["final_info"]
    assert infos["_final_info"].all() and fi["_episode_stats"].all()
    stats = fi["episode_stats"]
    assert stats["collided"].all() and list(stats["reason"]) == ["collision"] * N
    assert stats["length"].dtype == np.int64 and stats["return"].dtype == np.float64
    np.testing.assert_allclose(fi["progress"], stats["fraction"])
    assert infos["_start_waypoint"].all()
    obs, rew, term, trunc, infos = venv.step(np.full(N, AMIDSHIPS))  # the new episodes run
    assert not (term | trunc).any() and "final_obs" not in infos


def test_same_step_segment_done_sails_on(venv):
    n_seg = venv.batch.geometry.n_segments
    seed = next(s for s in range(100) if venv.reset(seed=s)[1]["start_waypoint"].max() < n_seg - 3)
    _, infos0 = venv.reset(seed=seed)
    for _ in range(100):
        before = venv.batch.sim.state_numpy()[:, :2].copy()
        obs, rew, term, trunc, infos = venv.step(np.full(N, AMIDSHIPS))
        if (term | trunc).any():
            break
    assert trunc.all() and not term.any()
    assert list(infos["final_info"]["episode_stats"]["reason"]) == ["segment_done"] * N
    # the next episode starts where the ship is (no teleport), on the segment after the two completed ones
    after = venv.batch.sim.state_numpy()[:, :2]
    assert np.all(np.hypot(*(after - before).T) < 60.0)
    assert np.all(infos["start_waypoint"] == infos0["start_waypoint"] + 2)


def test_same_seed_gives_identical_rollouts():
    env = ChannelVectorEnv(3, scenario=["E04", "E08", "F08"])
    actions = np.random.default_rng(0).integers(0, 5, (30, 3))

    def rollout(seed):
        obs, infos = env.reset(seed=seed)
        trace, rewards = [obs], []
        for a in actions:
            obs, rew, term, trunc, infos = env.step(a)
            trace.append(obs)
            rewards.append(rew)
        return np.array(trace), np.array(rewards)

    a, ra = rollout(5)
    b, rb = rollout(5)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)
    c, _ = rollout(6)
    assert not np.array_equal(a, c)
    assert list(env.vessel_scenarios) == ["E04", "E08", "F08"]
    s1 = env.reset(seed=[1, 2, 3])[0]
    s2 = env.reset(seed=[1, 2, 3])[0]
    np.testing.assert_array_equal(s1, s2)
    with pytest.raises(SimulationInputError, match="num_envs=3"):
        env.reset(seed=[1, 2])
    env.close()


def test_reset_mask_resets_only_masked_vessels(venv):
    venv.reset(seed=0)
    for _ in range(3):
        obs, *_ = venv.step(np.array([AMIDSHIPS, HARD_STARBOARD, AMIDSHIPS, HARD_STARBOARD]))
    mask = np.array([False, True, False, False])
    new, infos = venv.reset(options={"reset_mask": mask})
    np.testing.assert_array_equal(new[~mask], obs[~mask])
    np.testing.assert_allclose(new[mask], _first_obs(venv, infos["start_waypoint"][mask]), atol=1e-6)
    assert infos["_start_waypoint"].tolist() == mask.tolist()
    with pytest.raises(SimulationInputError, match="bool array of shape"):
        venv.reset(options={"reset_mask": np.array([1, 0, 0, 0])})
    with pytest.raises(SimulationInputError, match="at least one"):
        venv.reset(options={"reset_mask": np.zeros(N, dtype=bool)})
    with pytest.raises(SimulationInputError, match="unknown reset option"):
        venv.reset(options={"mask": mask})
    fresh = ChannelVectorEnv(2, **STRAIGHT)
    with pytest.raises(SimulationInputError, match="first reset"):
        fresh.reset(options={"reset_mask": np.array([True, False])})
    fresh.close()


@pytest.mark.parametrize(("actions", "message"), [
    (np.zeros(N - 1, dtype=np.int64), "expected shape"),
    (np.zeros((N, 1), dtype=np.int64), "expected shape"),
    (np.zeros(N, dtype=np.float32), "must be integers"),
    (np.full(N, 5), "outside \\[0, 5\\)"),
    (np.array([0, 1, -1, 2]), "action -1 for vessel 2"),
    (2, "expected shape"),
])
def test_bad_actions_raise_clear_errors(venv, actions, message):
    venv.reset(seed=0)
    with pytest.raises(SimulationInputError, match=message):
        venv.step(actions)


def test_next_step_mode():
    env = ChannelVectorEnv(2, **STRAIGHT, autoreset_mode="NextStep")
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert ChannelVectorEnv.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP  # class default untouched
    env.reset(seed=0)
    for _ in range(60):
        obs, rew, term, trunc, infos = env.step(np.full(2, HARD_STARBOARD))
        if (term | trunc).any():
            break
    assert term.all() and infos["episode_stats"]["collided"].all() and "final_obs" not in infos
    assert np.all(np.abs(obs[:, 0]) > 0.3)  # the terminal observation itself
    obs, rew, term, trunc, infos = env.step(np.full(2, HARD_STARBOARD))  # the reset step: actions ignored
    assert not (term | trunc).any() and np.all(rew == 0.0) and infos["_start_waypoint"].all()
    np.testing.assert_allclose(obs, _first_obs(env, infos["start_waypoint"]), atol=1e-6)
    env.close()


def test_disabled_mode_needs_masked_resets():
    env = ChannelVectorEnv(2, **STRAIGHT, autoreset_mode=AutoresetMode.DISABLED)
    env.reset(seed=0)
    for _ in range(60):
        obs, rew, term, trunc, infos = env.step(np.full(2, HARD_STARBOARD))
        if (term | trunc).any():
            break
    done = term | trunc
    with pytest.raises(SimulationInputError, match="reset_mask"):
        env.step(np.full(2, AMIDSHIPS))
    obs, infos = env.reset(options={"reset_mask": done})
    np.testing.assert_allclose(obs, _first_obs(env, infos["start_waypoint"]), atol=1e-6)
    env.step(np.full(2, AMIDSHIPS))
    with pytest.raises(SimulationInputError, match="autoreset_mode"):
        ChannelVectorEnv(2, **STRAIGHT, autoreset_mode="sometimes")
    env.close()


def test_scenario_option_and_record_episode_statistics():
    env = ChannelVectorEnv(2, scenario=["E04", "E08"])
    env.reset(seed=0, options={"scenario": "E04"})
    assert list(env.vessel_scenarios) == ["E04", "E04"]
    env.reset(options={"scenario": ["E08", "E04"]})
    assert list(env.vessel_scenarios) == ["E08", "E04"]
    with pytest.raises(SimulationInputError, match="not in this batch"):
        env.reset(options={"scenario": "F04"})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # autoreset_mode is declared: no warning from the wrapper
        stats = gym.wrappers.vector.RecordEpisodeStatistics(env)
    stats.reset(seed=0)
    for _ in range(120):
        *_, infos = stats.step(np.full(2, HARD_STARBOARD))
        if "episode" in infos:
            break
    assert infos["_episode"].any() and len(stats.return_queue) >= 1
    env.close()


def test_render_gives_one_frame_per_vessel():
    env = ChannelVectorEnv(2, **STRAIGHT, render_mode="rgb_array", render_size=(96, 64))
    env.reset(seed=0)
    frames = env.render()
    assert isinstance(frames, tuple) and len(frames) == 2
    assert all(f.shape == (64, 96, 3) and f.dtype == np.uint8 for f in frames)
    env.close()


def _layout(infos: dict) -> dict:
    """Keys, dtypes and masks of a vector info dict (recursively), not the values."""
    out = {}
    for key, value in infos.items():
        if isinstance(value, dict):
            out[key] = _layout(value)
        else:
            out[key] = (value.dtype.kind, value.shape, value.tolist() if key.startswith("_") else None)
    return out


def test_info_layout_matches_a_sync_vector_env_of_single_envs():
    native = ChannelVectorEnv(2, **STRAIGHT)
    sync = gym.make_vec(registration.ENV_ID, num_envs=2, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}, **STRAIGHT)
    layouts = []
    for env in (native, sync):
        _, reset_infos = env.reset(seed=0)
        for _ in range(60):
            *_, term, trunc, infos = env.step(np.full(2, HARD_STARBOARD))
            if (term | trunc).any():
                break
        layouts.append((_layout(reset_infos), _layout(infos)))
    assert layouts[0] == layouts[1]
    native.close()
    sync.close()
