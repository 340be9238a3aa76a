"""The Stable-Baselines3 VecEnv adapter over the Taichi batch (optional extra navsim[sb3])."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from navsim.env.spec import OBS_DIM
from navsim.errors import NavsimError, SimulationInputError

HAVE_SB3 = importlib.util.find_spec("stable_baselines3") is not None
needs_sb3 = pytest.mark.skipif(not HAVE_SB3, reason="needs the optional extra navsim[sb3]")
if HAVE_SB3:
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import VecNormalize

    from navsim.env.sb3 import NavsimVecEnv

SB3_MODULE = Path(__file__).resolve().parents[1] / "navsim" / "env" / "sb3.py"

STRAIGHT = {"channel": "straight", "scenario": "calm"}
HARD_STARBOARD, AMIDSHIPS = 4, 2


@pytest.fixture(scope="module")
def vec():
    env = NavsimVecEnv(4, **STRAIGHT, seed=0)
    yield env
    env.close()


def _until_done(env: NavsimVecEnv, action: int, limit: int = 120):
    for _ in range(limit):
        obs, rewards, dones, infos = env.step(np.full(env.num_envs, action))
        if dones.any():
            return obs, rewards, dones, infos
    raise AssertionError("no episode ended")


def test_missing_sb3_names_the_extra(monkeypatch):
    for name in list(sys.modules):
        if name == "stable_baselines3" or name.startswith("stable_baselines3."):
            monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    spec = importlib.util.spec_from_file_location("navsim_sb3_without_sb3", SB3_MODULE)
    module = importlib.util.module_from_spec(spec)
    with pytest.raises(NavsimError, match=r"pip install navsim\[sb3\]") as err:
        spec.loader.exec_module(module)
    assert isinstance(err.value, ImportError) and type(err.value).__name__ == "MissingExtraError"


@needs_sb3
def test_reset_and_infos_on_collision(vec):
    vec.seed(1)
    obs = vec.reset()
    assert obs.shape == (4, OBS_DIM) and obs.dtype == np.float32
    assert vec.observation_space.shape == (OBS_DIM,) and vec.action_space.n == 5  # single-env spaces
    assert all(set(i) == {"progress", "start_waypoint"} for i in vec.reset_infos)
    obs, rewards, dones, infos = _until_done(vec, HARD_STARBOARD)
    assert dones.all() and rewards.dtype == np.float32 and dones.dtype == np.bool_
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is False  # a collision is terminal: no bootstrapping
        term = info["terminal_observation"]
        assert term.shape == (OBS_DIM,) and term.dtype == np.float32 and abs(term[0]) > 0.3
        assert info["episode_stats"]["reason"] == "collision"
        assert info["episode"]["r"] == pytest.approx(info["episode_stats"]["return"])
        assert info["episode"]["l"] == info["episode_stats"]["length"]
        # SAME_STEP: the observation is already the next episode's first one
        k = vec.reset_infos[i]["start_waypoint"]
        assert obs[i, 0] == 0.0 and obs[i, 5] == pytest.approx(vec.batch.geometry.lengths[k] / 1000.0, rel=1e-5)


@needs_sb3
def test_segment_done_is_a_time_limit_truncation(vec):
    n_seg = vec.batch.geometry.n_segments
    for seed in range(100):
        vec.seed(seed)
        vec.reset()
        if max(i["start_waypoint"] for i in vec.reset_infos) < n_seg - 2:
            break
    _, _, dones, infos = _until_done(vec, AMIDSHIPS)
    assert dones.all()
    assert all(i["TimeLimit.truncated"] is True and i["episode_stats"]["reason"] == "segment_done" for i in infos)


@needs_sb3
def test_seed_reproduces_rollouts(vec):
    actions = np.random.default_rng(0).integers(0, 5, (25, 4))

    def rollout():
        vec.seed(7)
        trace = [vec.reset()]
        trace += [vec.step(a)[0] for a in actions]
        return np.array(trace)

    np.testing.assert_array_equal(rollout(), rollout())
    assert vec.seed(3) == [3, 4, 5, 6]


@needs_sb3
def test_attributes_methods_and_wrappers(vec):
    assert vec.get_attr("scenario") == ["calm"] * 4
    assert vec.get_attr("render_mode", indices=[0, 2]) == [None, None]
    assert vec.get_attr("mode") == ["segment"] * 4 and vec.has_attr("dt")
    assert not vec.has_attr("no_such_thing")
    vec.set_attr("tag", "run-1")
    assert vec.get_attr("tag", indices=1) == ["run-1"]
    with pytest.raises(SimulationInputError, match="indices=None"):
        vec.set_attr("tag", "x", indices=[0])
    assert vec.env_is_wrapped(Monitor) == [True] * 4
    assert vec.env_is_wrapped(VecNormalize, indices=[0]) == [False]
    assert vec.env_method("reason_name", 1) == ["collision"] * 4  # a method of the shared batch
    assert vec.get_attr("segment_index") == [int(k) for k in vec.batch.segment_index]
    with pytest.raises(AttributeError):
        vec.env_method("no_such_method")
    with pytest.raises(SimulationInputError, match="render_mode"):
        vec.env_method("render")
    vec.reset()
    with pytest.raises(SimulationInputError, match="expected shape"):
        vec.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(SimulationInputError, match="must be integers"):
        vec.step(np.zeros(4, dtype=np.float64))
    with pytest.raises(SimulationInputError, match="outside"):
        vec.step(np.full(4, 7))


@needs_sb3
def test_set_options_changes_scenarios_at_reset():
    env = NavsimVecEnv(2, scenario=["E04", "F08"], seed=0)
    env.reset()
    assert env.get_attr("scenario") == ["E04", "F08"]
    env.set_options({"scenario": "F08"})
    assert env.get_attr("scenario") == ["E04", "F08"]  # applied at the next reset
    env.reset()
    assert env.get_attr("scenario") == ["F08", "F08"]
    env.set_options([{"scenario": "E04"}, {}])
    env.reset()
    assert env.get_attr("scenario") == ["E04", "F08"]
    with pytest.raises(SimulationInputError, match="unknown reset option"):
        env.set_options({"speed": 2})
    env.close()
    env.close()


@needs_sb3
def test_render_frames():
    env = NavsimVecEnv(2, **STRAIGHT, render_mode="rgb_array", render_size=(64, 48), seed=0)
    env.reset()
    frames = env.get_images()
    assert len(frames) == 2 and frames[0].shape == (48, 64, 3) and frames[0].dtype == np.uint8
    assert env.render().shape[2] == 3  # SB3 tiles the frames
    env.close()


@needs_sb3
def test_ppo_trains_on_the_batch():
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # 2 shared cores: torch and Taichi threads would contend
    try:
        env = NavsimVecEnv(8, **STRAIGHT, seed=0)
        model = PPO("MlpPolicy", env, n_steps=32, batch_size=128, n_epochs=2, seed=0, device="cpu",
                    policy_kwargs={"net_arch": [32, 32]})
        model.learn(total_timesteps=4096)
    finally:
        torch.set_num_threads(threads)
    assert model.num_timesteps >= 4096
    assert len(model.ep_info_buffer) > 0 and all({"r", "l", "t"} <= set(e) for e in model.ep_info_buffer)
    action, _ = model.predict(env.reset(), deterministic=True)
    assert action.shape == (8,)
    env.close()
