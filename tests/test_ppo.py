"""PPO: GAE against a naive loop, the clipped objective, a contextual bandit, determinism, checkpoints."""

from __future__ import annotations

import csv
import io
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
import torch

import algorithms.ppo as ppo_module
from algorithms.ppo import PPO, PPOConfig, clipped_surrogate, compute_gae, explained_variance, value_loss
from algorithms.run_config import RunConfig
from navsim.env.batch import LearnerEnvInfo

N_ACTIONS = 5


class ContextBandit:
    """A batch "environment" with the BatchChannelEnv interface: one-step episodes, 7-input observations.

    ``obs[:, 6]`` is a context in [-1, 1); the right action is its bin among 5 equal bins; reward 1 for it,
    0 otherwise. The six other inputs are noise. Every step ends an episode (``terminated``).
    """

    def __init__(self, n_vessels: int, seed: int = 0):
        self.n = n_vessels
        self.rng = np.random.default_rng(seed)
        self.obs = self._draw()

    def _draw(self) -> np.ndarray:
        obs = self.rng.normal(size=(self.n, 7)).astype(np.float32)
        obs[:, 6] = self.rng.uniform(-1.0, 1.0, self.n)
        return obs

    @staticmethod
    def correct(obs: np.ndarray) -> np.ndarray:
        return np.minimum(((obs[:, 6] + 1.0) * N_ACTIONS / 2.0).astype(np.int64), N_ACTIONS - 1)

    def reset(self, seed: int | None = None) -> np.ndarray:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.obs = self._draw()
        return self.obs.copy()

    def step(self, actions: np.ndarray):
        reward = (np.asarray(actions) == self.correct(self.obs)).astype(np.float32)
        final_obs = self.obs.copy()
        self.obs = self._draw()
        ones = np.ones(self.n, dtype=bool)
        info = {"_final": ones, "final_obs": final_obs,
                "episode": {"return": reward.copy(), "length": np.ones(self.n, dtype=np.float32)}}
        return self.obs.copy(), reward, ones, np.zeros(self.n, dtype=bool), info


class RandomEnds:
    """Random observations, rewards, terminations and truncations (for wiring checks)."""

    def __init__(self, n_vessels: int, seed: int = 0):
        self.n = n_vessels
        self.rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None) -> np.ndarray:
        return self.rng.normal(size=(self.n, 7)).astype(np.float32)

    def step(self, actions: np.ndarray):
        u = self.rng.random(self.n)
        terminated, truncated = u < 0.1, (u >= 0.1) & (u < 0.25)
        final = terminated | truncated
        final_obs = np.where(final[:, None], self.rng.normal(size=(self.n, 7)) + 5.0, 0.0).astype(np.float32)
        info = {"_final": final, "final_obs": final_obs,
                "episode": {"return": np.zeros(self.n, np.float32), "length": np.ones(self.n, np.float32)}}
        obs = self.rng.normal(size=(self.n, 7)).astype(np.float32)
        return obs, self.rng.random(self.n).astype(np.float32), terminated, truncated, info


def make_learner(env_cls: type = ContextBandit, seed: int = 0, n_vessels: int = 64, steps_per_iteration: int = 1024,
                 **config: Any) -> PPO:
    run = RunConfig(seed=seed, n_vessels=n_vessels, steps_per_iteration=steps_per_iteration)
    learner = PPO(LearnerEnvInfo(), replace(PPOConfig(), **config), seed, run)
    learner.setup(lambda n_vessels, seed, **kw: env_cls(n_vessels, seed))
    return learner


# ------------------------------------------------------------------ GAE
def naive_gae(rewards, values, next_values, terminated, truncated, gamma, lam):
    """Per vessel, backward over time, with explicit cases (the reference for compute_gae)."""
    T, N = rewards.shape
    adv = np.zeros((T, N))
    for n in range(N):
        running = 0.0
        for t in reversed(range(T)):
            if terminated[t, n]:
                delta = rewards[t, n] - values[t, n]  # absorbing: no bootstrap
                running = delta
            elif truncated[t, n]:
                delta = rewards[t, n] + gamma * next_values[t, n] - values[t, n]  # V(final_obs)
                running = delta
            else:
                delta = rewards[t, n] + gamma * next_values[t, n] - values[t, n]
                running = delta + gamma * lam * running
            adv[t, n] = running
    return adv


def test_gae_matches_naive_loop_with_truncation_bootstrapped_and_termination_not():
    rng = np.random.default_rng(3)
    T, N = 20, 6
    rewards = rng.normal(size=(T, N))
    values = rng.normal(size=(T, N))
    next_values = rng.normal(size=(T, N))
    u = rng.random((T, N))
    terminated, truncated = u < 0.15, (u >= 0.15) & (u < 0.3)
    terminated[-1, 0], truncated[-1, 1] = True, True  # ends on the rollout's last row too
    adv, ret = compute_gae(rewards, values, next_values, terminated, terminated | truncated, 0.97, 0.9)
    expected = naive_gae(rewards, values, next_values, terminated, truncated, 0.97, 0.9)
    np.testing.assert_allclose(adv, expected, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(ret, expected + values, rtol=1e-5, atol=1e-5)
    # A truncated step's advantage depends on the bootstrap value, a terminated step's does not.
    t_trunc, n_trunc = np.argwhere(truncated)[0]
    t_term, n_term = np.argwhere(terminated)[0]
    bumped = next_values.copy()
    bumped[t_trunc, n_trunc] += 1.0
    bumped[t_term, n_term] += 1.0
    adv2, _ = compute_gae(rewards, values, bumped, terminated, terminated | truncated, 0.97, 0.9)
    assert adv2[t_trunc, n_trunc] == pytest.approx(adv[t_trunc, n_trunc] + 0.97, abs=1e-5)
    assert adv2[t_term, n_term] == pytest.approx(adv[t_term, n_term], abs=1e-6)


def test_gae_lambda_one_no_ends_is_discounted_return_minus_value():
    rewards = np.ones((4, 1))
    values = np.zeros((4, 1))
    next_values = np.zeros((4, 1))
    next_values[-1] = 10.0
    adv, _ = compute_gae(rewards, values, next_values, np.zeros((4, 1)), np.zeros((4, 1)), 0.5, 1.0)
    assert adv[0, 0] == pytest.approx(1 + 0.5 + 0.25 + 0.125 + 0.0625 * 10.0)


def test_learner_bootstraps_final_obs_value_at_truncation(monkeypatch):
    learner = make_learner(RandomEnds, n_vessels=8, steps_per_iteration=80)
    steps: list[tuple] = []
    env_step = learner.env.step

    def recording_step(actions):
        out = env_step(actions)
        steps.append(out)
        return out

    learner.env.step = recording_step
    captured: dict[str, np.ndarray] = {}
    real = ppo_module.compute_gae

    def spy(rewards, values, next_values, terminated, episode_end, gamma, lam):
        with torch.no_grad():  # called before the update: the critic is the rollout's critic
            final_obs = torch.as_tensor(np.stack([s[4]["final_obs"] for s in steps]))
            captured["v_final"] = learner.critic(final_obs).squeeze(-1).numpy()
            captured["v_last"] = learner.critic(torch.as_tensor(steps[-1][0])).squeeze(-1).numpy()
        captured.update(values=values, next_values=next_values, terminated=terminated, episode_end=episode_end)
        return real(rewards, values, next_values, terminated, episode_end, gamma, lam)

    monkeypatch.setattr(ppo_module, "compute_gae", spy)
    learner.run_iteration()
    v, nv, term, end = captured["values"], captured["next_values"], captured["terminated"], captured["episode_end"]
    assert v.shape == (10, 8)
    np.testing.assert_array_equal(term, np.stack([s[2] for s in steps]))
    np.testing.assert_array_equal(end & ~term, np.stack([s[3] for s in steps]))
    inside = ~end[:-1]  # V' of a step inside an episode is the next row's V
    np.testing.assert_allclose(nv[:-1][inside], v[1:][inside], rtol=1e-6)
    truncated = end & ~term  # V' at a truncation is V(final_obs), not the next episode's first V
    assert truncated.any() and term.any()
    np.testing.assert_allclose(nv[truncated], captured["v_final"][truncated], rtol=1e-5, atol=1e-6)
    last_open = ~end[-1]
    np.testing.assert_allclose(nv[-1][last_open], captured["v_last"][last_open], rtol=1e-5, atol=1e-6)


# ------------------------------------------------------------------ the clipped objective
def test_clipped_surrogate_zero_gradient_outside_clip_range_on_clipped_side():
    c = 0.2
    # ratio above 1 + c with A > 0, and below 1 - c with A < 0: clipped, no gradient.
    for ratio, adv in ((1.5, 1.0), (0.5, -1.0)):
        logratio = torch.tensor([np.log(ratio)], requires_grad=True)
        loss, _, frac = clipped_surrogate(logratio, torch.tensor([adv]), c)
        loss.backward()
        assert logratio.grad.item() == 0.0
        assert frac.item() == 1.0
    # the unclipped side (the objective got worse) and inside the range keep their gradient -A r.
    for ratio, adv in ((1.5, -1.0), (0.5, 1.0), (1.1, 1.0), (0.9, -1.0)):
        logratio = torch.tensor([np.log(ratio)], requires_grad=True)
        loss, _, _ = clipped_surrogate(logratio, torch.tensor([adv]), c)
        loss.backward()
        assert logratio.grad.item() == pytest.approx(-adv * ratio, rel=1e-6)


def test_value_loss_clipping_is_pessimistic():
    new, old, ret = torch.tensor([2.0]), torch.tensor([0.0]), torch.tensor([1.0])
    assert value_loss(new, old, ret, None).item() == pytest.approx(0.5)
    # clipped prediction 0.5 -> error 0.25 < 1: the max keeps the unclipped error
    assert value_loss(new, old, ret, 0.5).item() == pytest.approx(0.5)
    new = torch.tensor([0.8], requires_grad=True)
    loss = value_loss(new, torch.tensor([0.0]), torch.tensor([3.0]), 0.5)  # clipped 0.5 is worse: used
    loss.backward()
    assert loss.item() == pytest.approx(0.5 * 2.5**2) and new.grad.item() == 0.0


def test_first_minibatch_of_first_epoch_has_ratio_one():
    learner = make_learner(n_vessels=32, steps_per_iteration=512, update_epochs=3)
    result = learner.run_iteration()
    stats = learner.last_update_stats
    assert len(stats) == 3 * 512 // 128
    first = stats[0]
    assert first["max_ratio_deviation"] < 1e-5
    assert abs(first["approx_kl"]) < 1e-8
    assert first["clip_fraction"] == 0.0
    later = [s for s in stats if s["epoch"] == 2.0]
    assert max(s["max_ratio_deviation"] for s in later) > 1e-4  # the policy did move
    assert set(result.diagnostics) == set(PPO.diagnostic_keys)
    assert all(np.isfinite(v) for v in result.diagnostics.values())


def test_explained_variance():
    y = np.array([1.0, 2.0, 3.0])
    assert explained_variance(y, y) == 1.0
    assert explained_variance(np.full(3, 2.0), y) == pytest.approx(0.0)
    assert np.isnan(explained_variance(y, np.ones(3)))


# ------------------------------------------------------------------ learning, determinism, checkpoints
def greedy_accuracy(learner: PPO, seed: int = 123, n: int = 4000) -> float:
    obs = ContextBandit(n, seed).obs
    return float(np.mean(learner.act(obs, explore=False) == ContextBandit.correct(obs)))


def test_learns_contextual_bandit_to_95_percent():
    learner = make_learner(seed=1)
    assert greedy_accuracy(learner) < 0.5
    for _ in range(40):
        result = learner.run_iteration()
        if greedy_accuracy(learner) >= 0.95:
            break
    assert greedy_accuracy(learner) >= 0.95
    assert result.env_steps == learner.iterations * 1024
    assert len(result.episode_returns) == 1024 and np.mean(result.episode_returns) > 0.8


def test_same_seed_same_diagnostics():
    runs = []
    for _ in range(2):
        learner = make_learner(seed=5, n_vessels=16, steps_per_iteration=256)
        runs.append([learner.run_iteration() for _ in range(3)])
    for a, b in zip(*runs, strict=True):
        assert a.diagnostics == b.diagnostics
        assert a.episode_returns == b.episode_returns
    other = make_learner(seed=6, n_vessels=16, steps_per_iteration=256).run_iteration()
    assert other.diagnostics != runs[0][0].diagnostics


def test_save_load_gives_identical_greedy_actions_and_state():
    learner = make_learner(seed=2, n_vessels=16, steps_per_iteration=256)
    for _ in range(3):
        learner.run_iteration()
    buffer = io.BytesIO()
    torch.save(learner.state_dict(), buffer)
    buffer.seek(0)
    restored = PPO(LearnerEnvInfo(), PPOConfig(), seed=99, run=learner.run)
    restored.load_state_dict(torch.load(buffer, weights_only=False))
    obs = ContextBandit(512, 7).obs
    actions = restored.act(obs)
    np.testing.assert_array_equal(actions, learner.act(obs))
    assert actions.dtype == np.int64 and actions.shape == (512,) and actions.min() >= 0 and actions.max() < 5
    assert (restored.env_steps, restored.iterations, restored.gradient_steps) == (
        learner.env_steps, learner.iterations, learner.gradient_steps)
    assert restored.rng.bit_generator.state == learner.rng.bit_generator.state
    np.testing.assert_array_equal(restored.act(obs, explore=True), learner.act(obs, explore=True))
    restored.setup(lambda n_vessels, seed, **kw: ContextBandit(n_vessels, seed))
    assert restored.run_iteration().env_steps == learner.env_steps + 256


def test_exploring_actions_follow_the_policy_probabilities():
    learner = make_learner(seed=0)
    obs = np.zeros((20000, 7), dtype=np.float32)
    with torch.no_grad():
        learner.actor[-1].bias.copy_(torch.log(torch.tensor([0.1, 0.2, 0.3, 0.15, 0.25])))
    counts = np.bincount(learner.act(obs, explore=True), minlength=5) / len(obs)
    np.testing.assert_allclose(counts, [0.1, 0.2, 0.3, 0.15, 0.25], atol=0.015)


def test_rollout_length_from_steps_per_iteration():
    assert make_learner(n_vessels=64, steps_per_iteration=1000).rollout_steps == 16  # 1,024 experiences
    assert make_learner(n_vessels=40, steps_per_iteration=1000).rollout_steps == 25  # exactly 1,000
    assert make_learner(n_vessels=8, rollout_steps=7).rollout_steps == 7


def test_driver_trains_resumes_and_writes_diagnostics(tmp_path):
    from algorithms.runner import resolve_config, train

    settings = {"steps": "128", "n_vessels": "8", "steps_per_iteration": "32", "eval_every_iterations": "1000",
                "checkpoint_every_iterations": "2", "update_epochs": "2", "minibatch_size": "16"}
    resolved = resolve_config("ppo", settings=settings)
    assert resolved.algo_config.update_epochs == 2 and resolved.algo_config.value_clip is None
    out = tmp_path / "run"
    first = train(resolved, out, quiet=True)
    assert first.iterations == 4 and first.env_steps == 128
    resolved_more = resolve_config("ppo", settings={**settings, "steps": "192"})
    second = train(resolved_more, out, resume=True, quiet=True)
    assert second.iterations == 6 and second.env_steps == 192
    with (out / "metrics.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["iteration"]) for r in rows] == list(range(1, 7))
    for key in PPO.diagnostic_keys:
        assert all(np.isfinite(float(r[key])) for r in rows), key
