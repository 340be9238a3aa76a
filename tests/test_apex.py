"""Ape-X DQN: actor priorities, learner write-back, target copies, a context bandit, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from fake_envs import ContextBandit

from algorithms.apex.actor import ActorWorker, NStepAccumulator, td_errors_numpy
from algorithms.apex.config import ApexConfig
from algorithms.apex.learner import ApexDQN
from algorithms.common.networks import NumpyMLP, numpy_weights
from algorithms.run_config import RunConfig
from navsim.env.batch import LearnerEnvInfo


def _learner(**overrides) -> ApexDQN:
    config = dataclasses.replace(ApexConfig(), mode="sync", learning_starts=256, replay_capacity=4096,
                                 target_update_every=2048, **overrides)
    run = RunConfig(n_vessels=32, steps_per_iteration=256, gamma=0.9, seed=3)
    learner = ApexDQN(LearnerEnvInfo(), config, seed=3, run=run)
    learner.setup(lambda n_vessels, seed, **_: ContextBandit(n_vessels, seed))
    return learner


@pytest.mark.parametrize("n_step", [1, 3])
def test_actor_priorities_are_td_errors_with_its_own_parameters(n_step):
    config = dataclasses.replace(ApexConfig(), local_buffer=50, n_step=n_step)
    learner = _learner()
    weights = numpy_weights(learner.online)
    worker = ActorWorker(lambda n_vessels, seed, **_: ContextBandit(n_vessels, seed, episode_length=5), config,
                         n_vessels=32, seed=1, gamma=0.9, weights=weights)
    message = None
    while message is None:
        message = worker.collect(0)
    assert message.size >= 50
    assert np.all(np.isfinite(message.priorities))
    net = NumpyMLP(weights)
    expected = np.abs(td_errors_numpy(net, net, message.batch))
    np.testing.assert_allclose(message.priorities, expected, rtol=1e-5, atol=1e-6)


def test_learner_writes_back_priorities_of_exactly_the_sampled_indices(monkeypatch):
    learner = _learner()
    learner.run_iteration()
    learner.run_iteration()
    before = learner.replay.probabilities(np.arange(learner.replay.size)).copy()
    sampled = {}
    original = learner.replay.sample

    def spy(*args, **kwargs):
        batch, idx, w = original(*args, **kwargs)
        sampled["idx"] = idx
        return batch, idx, w

    monkeypatch.setattr(learner.replay, "sample", spy)
    leaves_before = learner.replay.tree.leaves()[: learner.replay.size].copy()
    learner._train_step()
    leaves_after = learner.replay.tree.leaves()[: learner.replay.size]
    changed = np.flatnonzero(leaves_before != leaves_after)
    assert set(changed) <= set(sampled["idx"].tolist())
    assert len(changed) > 0
    assert before.shape == (learner.replay.size,)


def test_target_network_equals_online_right_after_a_copy():
    learner = _learner()
    while learner.target_updates == 0:
        learner.run_iteration()
    # the copy happened on the last step that crossed the threshold: compare right after forcing one
    learner.last_target_at = -learner.config.target_update_every
    learner._train_step()
    for p_online, p_target in zip(learner.online.parameters(), learner.target.parameters(), strict=True):
        assert torch.equal(p_online, p_target)


def test_per_actor_epsilons_and_linear_schedule():
    config = dataclasses.replace(ApexConfig(), exploration="per-actor", n_actors=4)
    learner = _learner()
    worker = ActorWorker(lambda n_vessels, seed, **_: ContextBandit(n_vessels, seed), config, n_vessels=8, seed=0,
                         gamma=0.9, weights=numpy_weights(learner.online))
    eps = worker.epsilon(0)
    assert eps[0] == pytest.approx(0.4) and eps[-1] == pytest.approx(0.4**8)
    linear = ActorWorker(lambda n_vessels, seed, **_: ContextBandit(n_vessels, seed), ApexConfig(), n_vessels=8,
                         seed=0, gamma=0.9, weights=numpy_weights(learner.online))
    assert linear.epsilon(0)[0] == pytest.approx(1.0)
    assert linear.epsilon(1_000_000)[0] == pytest.approx(0.55)
    assert linear.epsilon(2_000_000)[0] == pytest.approx(0.1)
    assert linear.epsilon(5_000_000)[0] == pytest.approx(0.1)


def test_learns_a_context_dependent_bandit():
    learner = _learner(epsilon_decay_steps=6000, replay_ratio=4.0)
    for _ in range(40):
        learner.run_iteration()
    env = ContextBandit(3000, seed=99)
    obs = env.reset(seed=99)
    accuracy = float(np.mean(learner.act(obs, explore=False) == env.correct(obs)))
    assert accuracy >= 0.95


def test_sync_mode_is_deterministic():
    results = []
    for _ in range(2):
        learner = _learner()
        rows = [learner.run_iteration().diagnostics for _ in range(6)]
        results.append([(r["loss"], r["td_error"], r["mean_priority"]) for r in rows])
    assert results[0] == results[1]


def test_n_step_transitions_match_a_naive_loop_with_truncation_and_termination():
    gamma, n, steps = 0.9, 3, 12
    rng = np.random.default_rng(0)
    rewards = rng.normal(size=(steps, 2))
    terminated = np.zeros((steps, 2), bool)
    truncated = np.zeros((steps, 2), bool)
    terminated[4, 0] = True  # vessel 0: terminal at step 4
    truncated[7, 1] = True  # vessel 1: segment end at step 7
    acc = NStepAccumulator(n, 2, 7, gamma)
    got = []
    for t in range(steps):
        obs = np.full((2, 7), t, np.float32)
        out = acc.push(obs, np.array([t, t]), rewards[t], obs + 1, terminated[t], truncated[t], obs + 0.5)
        got += [(int(o[0]), float(r), float(d), float(nx[0]))
                for o, r, d, nx in zip(out["obs"], out["reward"], out["discount"], out["next_obs"], strict=True)]
    # naive: for each start t and vessel, sum until n steps or the episode end
    expected = set()
    for v in range(2):
        for t0 in range(steps):
            ret, k = 0.0, 0
            for t in range(t0, steps):
                ret += gamma**k * rewards[t, v]
                k += 1
                if terminated[t, v]:
                    expected.add((t0, v, round(ret, 5), 0.0, None))
                    break
                if truncated[t, v]:
                    expected.add((t0, v, round(ret, 5), round(gamma**k, 5), t + 0.5))
                    break
                if k == n:
                    expected.add((t0, v, round(ret, 5), round(gamma**k, 5), t + 1.0))
                    break
    got_by_start = {}
    for t0, r, d, nx in got:
        got_by_start.setdefault(t0, []).append((round(r, 5), round(d, 5), nx if d > 0 else None))
    exp_by_start = {}
    for t0, _, r, d, nx in expected:
        exp_by_start.setdefault(t0, []).append((r, d, nx))
    for t0, items in exp_by_start.items():
        assert sorted(items, key=str) == sorted(got_by_start.get(t0, []), key=str)


@pytest.mark.parametrize(("unit", "copies"), [("experiences", 1), ("trained_samples", 2)])
def test_target_period_counts_the_unit_it_names(unit, copies):
    """T_theta counts collected experiences (paper IV-C) or trained samples (RLlib's Ape-X)."""
    learner = _learner(target_update_unit=unit, batch_size=64)
    learner.run_iteration()  # fill the replay
    learner.env_steps, learner.trained_samples = 10_000, 0
    learner.last_target_at, learner.target_updates = 0, 0
    for _ in range(2048 * 2 // 64):  # 4096 trained samples, no new experience
        learner._train_step()
    assert learner.target_updates == copies


def test_an_older_run_keeps_counting_its_target_period_in_trained_samples():
    from pathlib import Path

    from algorithms.run_config import load_run_config

    shipped = Path(__file__).resolve().parents[1] / "algorithms" / "pilots" / "general"
    assert "target_update_unit" not in (shipped / "config.toml").read_text(encoding="utf-8")
    assert load_run_config(shipped).algo_config.target_update_unit == "trained_samples"
    assert ApexConfig().target_update_unit == "experiences"
