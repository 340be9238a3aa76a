"""One pilot for any channel (issue 16): the extended observation, training on generated channels, shipped pilots.

The extended observation keeps the paper's seven values bit for bit and adds a preview of the channel read from
its geometry; a generated-channel run draws each vessel's channel and condition from the pool and never trains
on the benchmark's seed; a pilot exported from a run acts exactly like the run's policy; `--pilot NAME` works in
evaluate and campaign, with one-line errors for an unknown pilot, a damaged weights file or both sources given.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import assert_one_line_error
from click.testing import CliRunner

from algorithms.pilots import PilotError, available, export_pilot, load_pilot
from algorithms.runner import load_policy
from channels.loader import load_channel
from cli.main import cli
from navsim.env.batch import BatchChannelEnv
from navsim.env.pool import RESERVED_SEED, PoolSettings, pool_env, random_conditions
from navsim.env.spec import EXTENDED_OBS_NAMES, OBS_DIM
from navsim.errors import SimulationInputError

TINY_POOL = {"pool_size": "2", "validation_count": "1", "n_vessels": "4", "mode": "sync", "learning_starts": "500",
             "eval_every_iterations": "100", "observation": "extended", "pool_bathymetry": "varied",
             "pool_turning_radius_m": "1796.1"}  # pilot v2's pool (issue 30): varied trenches, a pinned radius


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])




# ------------------------------------------------------------------ the extended observation
def test_extended_observation_keeps_the_paper_values_and_previews_the_channel():
    rng = np.random.default_rng(0)
    paper = BatchChannelEnv("s-curve", ["calm"], 6, seed=3)
    extended = BatchChannelEnv("s-curve", ["calm"], 6, seed=3, observation="extended")
    assert extended.obs_dim == len(EXTENDED_OBS_NAMES) == 14 and extended.spec.obs_dim == 14
    o_paper, o_ext = paper.reset(seed=3), extended.reset(seed=3)
    geometry = extended.geometry
    for _ in range(40):
        np.testing.assert_array_equal(o_paper, o_ext[:, :OBS_DIM])  # the paper's seven, bit for bit
        k = extended.segment_index
        n_seg = geometry.n_segments
        for v in range(6):
            kk = min(int(k[v]), n_seg - 1)
            after = [geometry.lengths[j] / 1000 if j < n_seg else 0.0 for j in (kk + 1, kk + 2)]
            turns = [geometry.next_diff[j] if j < n_seg else 0.0 for j in (kk + 1, kk + 2)]
            np.testing.assert_allclose(o_ext[v, [9, 11]], after, atol=1e-5)
            np.testing.assert_allclose(o_ext[v, [10, 12]], turns, atol=1e-5)
        assert np.all(o_ext[:, 13] == 0.0)  # calm water: no change of current ahead
        actions = rng.integers(0, 5, 6)
        o_paper, r_paper, *_ = paper.step(actions)
        o_ext, r_ext, *_ = extended.step(actions)
        np.testing.assert_array_equal(r_paper, r_ext)


def test_extended_margins_on_the_straight_channel():
    channel = load_channel("straight")
    env = BatchChannelEnv(channel, ["calm"], 1, observation="extended", mode="full")
    obs = env.reset(seed=0)
    side = (channel.min_width_m - env.vessel.beam_m) / 2  # on the path, heading along it
    np.testing.assert_allclose(obs[0, 7:9] * 100, [side, side], rtol=1e-4)


def test_gymnasium_and_sb3_faces_offer_the_extended_set():
    import gymnasium as gym

    from navsim.env.sb3 import NavsimVecEnv

    env = gym.make("navsim/Channel-v0", channel="straight", scenario="calm", observation="extended")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (14,) and env.observation_space.contains(obs)
    obs, *_ = env.step(2)
    assert env.observation_space.contains(obs)
    vec = NavsimVecEnv(2, channel="straight", scenario="calm", observation="extended", seed=0)
    assert vec.reset().shape == (2, 14) and vec.observation_space.shape == (14,)


def test_unknown_observation_set_is_a_named_error():
    with pytest.raises(SimulationInputError, match="observation set must be one of paper, extended"):
        BatchChannelEnv("straight", ["calm"], 1, observation="wide")
    result = invoke("train", "--algo", "apex-dqn", "--set", "observation=wide", "--out", "/nonexistent/x")
    assert_one_line_error(result, "observation set must be one of")


# ------------------------------------------------------------------ the hard-over rudder set
def test_hard_over_set_extends_the_paper_levels():
    rng = np.random.default_rng(2)
    paper = BatchChannelEnv("s-curve", ["calm"], 4, seed=5, record=True)
    hard = BatchChannelEnv("s-curve", ["calm"], 4, seed=5, record=True, rudder_set="hard-over")
    assert hard.n_actions == 7 and hard.spec.n_actions == 7 and paper.n_actions == 5
    paper.reset(seed=5), hard.reset(seed=5)
    for _ in range(15):  # the paper's five actions are the same actions in both sets
        a = rng.integers(0, 5, 4)
        o1, r1, *_ = paper.step(a)
        o2, r2, *_ = hard.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
    hard.step(np.array([5, 6, 2, 4]))
    commanded = np.degrees(hard.last_records[:, -1, 7])  # R_DELTA_CMD
    np.testing.assert_allclose(commanded, [-35.0, 35.0, 0.0, 17.5], atol=1e-4)
    with pytest.raises(SimulationInputError, match=r"outside \[0, 5\)"):
        paper.step(np.array([5, 0, 0, 0]))
    with pytest.raises(SimulationInputError, match="rudder set must be one of paper, hard-over"):
        BatchChannelEnv("straight", ["calm"], 1, rudder_set="full")


def test_margin_penalty_only_lowers_the_reward_near_the_banks():
    rng = np.random.default_rng(0)
    paper = BatchChannelEnv("s-curve", ["calm"], 8, seed=1)
    shaped = BatchChannelEnv("s-curve", ["calm"], 8, seed=1, margin_penalty=1.0)
    paper.reset(seed=1), shaped.reset(seed=1)
    lowered = 0
    for _ in range(60):
        actions = rng.integers(0, 5, 8)
        o1, r1, *_ = paper.step(actions)
        o2, r2, *_ = shaped.step(actions)
        np.testing.assert_array_equal(o1, o2)  # the same ships: only the reward differs
        assert np.all(r2 <= r1) and np.all(r1 - r2 <= 1.0 + 1e-6)
        lowered += int((r2 < r1).sum())
    assert lowered > 0  # random rudder reaches the banks of the s-curve
    with pytest.raises(SimulationInputError, match="margin_penalty must be a finite number >= 0"):
        BatchChannelEnv("straight", ["calm"], 1, margin_penalty=-1.0)


def test_paper_baselines_refuse_the_hard_over_set():
    from algorithms.registry import get_learner_class
    from navsim.env.batch import LearnerEnvInfo

    info = LearnerEnvInfo.for_observation("paper", "hard-over")
    for algo in ("q-learning", "fqi"):
        cls = get_learner_class(algo)
        with pytest.raises(Exception, match="paper's 5 rudder levels only"):
            cls(info, cls.Config(), 0)


# ------------------------------------------------------------------ the pool
def test_pool_never_uses_the_benchmark_seed():
    with pytest.raises(SimulationInputError, match="benchmark's seed"):
        PoolSettings(pool_seed=RESERVED_SEED).check()
    with pytest.raises(SimulationInputError, match="benchmark's seed"):
        PoolSettings(validation_seed=RESERVED_SEED).check()
    with pytest.raises(SimulationInputError, match="validation channels must not be training channels"):
        PoolSettings(pool_seed=5, validation_seed=5).check()
    result = invoke("train", "--algo", "apex-dqn", "--channel", "generated", "--set", f"pool_seed={RESERVED_SEED}",
                    "--out", "/nonexistent/x")
    assert_one_line_error(result, "benchmark's seed")


def test_conditions_cover_the_ranges():
    conditions = random_conditions(2000, PoolSettings())
    current = np.array([c.current_speed_kn for c in conditions])
    wind = np.array([c.wind_speed_kn for c in conditions])
    assert 0.0 <= current.min() < 0.05 and 1.45 < current.max() <= 1.5
    assert 0.0 <= wind.min() < 1.0 and 29.0 < wind.max() <= 30.0
    tides = [c.tide for c in conditions]
    assert 0.4 < tides.count("ebb") / len(tides) < 0.6
    directions = np.array([c.wind_from_deg for c in conditions])
    assert np.histogram(directions, bins=8, range=(0, 360))[0].min() > 150  # from any direction
    assert random_conditions(5, PoolSettings()) == conditions[:5]  # the first n of any longer draw


def test_pool_batch_gives_each_vessel_its_case_and_worker_slices_agree():
    settings = PoolSettings(pool_size=3, validation_count=1)
    whole = pool_env(settings, 6, seed=1)
    part = pool_env(settings, 3, first_vessel=3, seed=1)
    names = [c.name for c in whole.channels]
    assert len(set(names)) == 3 and all(n.startswith("gen-s1-") for n in names)
    assert [names[c] for c in whole.vessel_channels] == [names[i % 3] for i in range(6)]
    assert [part.channels[c].name for c in part.vessel_channels] == [names[i % 3] for i in range(3, 6)]
    assert list(part.vessel_scenarios) == list(whole.vessel_scenarios[3:])
    grouped = pool_env(settings, 6, cases=2, seed=1)  # the autopilot's search: candidates sail the same cases
    assert list(grouped.vessel_scenarios) == ["cond-0", "cond-1"] * 3


# ------------------------------------------------------------------ train, export, ship
@pytest.fixture(scope="module")
def generated_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("gen") / "run"
    args = ["train", "--algo", "apex-dqn", "--channel", "generated", "--steps", "2000", "--seed", "4", "--out", out]
    for key, value in TINY_POOL.items():
        args += ["--set", f"{key}={value}"]
    result = invoke(*args)
    assert result.exit_code == 0, result.output
    return out


def test_generated_run_validates_on_its_own_channels(generated_run):
    final = json.loads((generated_run / "final_eval.json").read_text())
    assert 0.0 <= final["eval_fraction_E10"] <= 1.0
    meta = json.loads((generated_run / "meta.json").read_text())
    assert "--channel generated" in meta["command"]
    result = invoke("evaluate", generated_run)  # no channel of its own to sail
    assert_one_line_error(result, "trained on generated channels", "--channel")


def test_generated_run_is_bit_for_bit_repeatable(generated_run, tmp_path):
    """The shipped pilot's claim: the recorded command retrains the same weights (deterministic sync mode)."""
    import csv

    import torch

    args = ["train", "--algo", "apex-dqn", "--channel", "generated", "--steps", "2000", "--seed", "4", "--out",
            tmp_path / "again"]
    for key, value in TINY_POOL.items():
        args += ["--set", f"{key}={value}"]
    assert invoke(*args).exit_code == 0

    def rows(run):
        with (run / "metrics.csv").open() as fh:
            return [{k: v for k, v in r.items() if not k.endswith("_s") and k != "env_steps_per_s"}
                    for r in csv.DictReader(fh)]

    assert rows(generated_run) == rows(tmp_path / "again")
    a, _ = load_policy(generated_run)
    b, _ = load_policy(tmp_path / "again")
    for (name, x), (_, y) in zip(a.policy_state()["online"].items(), b.policy_state()["online"].items(), strict=True):
        assert torch.equal(x, y), name


def test_exported_pilot_acts_like_its_run(generated_run, tmp_path):
    root = tmp_path / "pilots"
    export_pilot(generated_run, root / "tiny", name="tiny", description="a test pilot", checkpoint="latest")
    learner, resolved, info = load_pilot("tiny", root)
    assert info.observation == "extended" and info.algo == "apex-dqn" and info.details["trained_env_steps"] >= 2000
    assert info.weights_bytes < 64 * 1024  # weights only: no replay memory
    # what it was trained in (issue 30, item 6): the commit, the physics, the pool's channels
    details = info.details
    assert details["trained_at_commit"] == json.loads((generated_run / "meta.json").read_text())["code_commit"]
    assert details["physics"] == {"depth_field": True, "very_shallow_factors": True, "bank_effect": True,
                                  "squat": True, "shallow_resistance": True, "grounding": True}
    assert details["pool"]["size"] == 2 and len(details["pool"]["channels"]) == 2
    assert (details["pool"]["bathymetry"], details["pool"]["turning_radius_m"]) == ("varied", 1796.1)
    assert len(details["pool"]["channels_sha256"]) == 64
    original, _ = load_policy(generated_run)
    obs = np.random.default_rng(1).uniform(-1, 1, (256, 14)).astype(np.float32)
    np.testing.assert_array_equal(learner.act(obs), original.act(obs))
    with pytest.raises(PilotError, match="not empty; pass --force"):
        export_pilot(generated_run, root / "tiny", name="tiny", description="again", checkpoint="latest")
    (root / "tiny" / "policy.pt").write_bytes(b"not a weights file")
    with pytest.raises(PilotError, match="damaged or holds more than tensors"):
        load_pilot("tiny", root)
    with pytest.raises(PilotError, match="unknown pilot 'nope'; shipped pilots: tiny"):
        load_pilot("nope", root)


def test_shipped_general_pilot_is_listed_and_sails_a_channel_file(tmp_path):
    assert "general" in available()
    listed = json.loads(invoke("pilots", "list", "--json").stdout)
    general = next(p for p in listed if p["name"] == "general")
    assert general["observation"] == "extended" and general["command"].startswith("navsim train")
    assert general["weights_bytes"] < 200 * 1024
    shutil.copyfile(Path(__file__).parents[1] / "channels" / "data" / "s_curve.toml", tmp_path / "mine.toml")
    for name in ("general", "general-hard-over"):
        result = invoke("evaluate", "--pilot", name, "--channel", tmp_path / "mine.toml", "--scenarios", "calm",
                        "--json", "--out", tmp_path / f"eval-{name}")
        assert result.exit_code == 0, result.output
        report = json.loads(result.stdout)["calm"]
        assert 0.0 < report["fraction_reached"] <= 1.0
        # both pools were drawn navigable for 1,796 m: the s-curve's 1,600 m bends are beyond what they trained on
        assert "bend(s) 1 (radius 1600 m), 2 (radius 1600 m) of s-curve are tighter than any it trained on" in \
            result.stderr
        assert ("a pilot with hard-over levels turns tighter" in result.stderr) is (name == "general")
        recorded = json.loads((tmp_path / f"eval-{name}" / "evaluation.json").read_text())["notice"]
        assert "tighter than any it trained on" in recorded
    # the s-curve's 90 deg bends (radius 1,600 m) need more rudder than the paper set's 17.5 deg (a 1,796 m steady
    # turn): measured, the shipped pilot hits the bank there and the hard-over one sails through (docs/general_pilot.md)
    assert report["fraction_reached"] == pytest.approx(1.0) and not report["collided"]


def test_no_pool_warning_on_a_channel_the_pool_rule_admits(tmp_path):
    from navsim.benchmark_suite import VALIDATION_DIR

    result = invoke("evaluate", "--pilot", "general", "--channel", VALIDATION_DIR / "gen-s2-0002.toml", "--scenarios",
                    "calm", "--json", "--out", tmp_path / "eval")
    assert result.exit_code == 0, result.output
    assert "trained on" not in result.stderr


def test_campaign_with_a_shipped_pilot(tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text('[campaign]\nname = "p"\nvessels_per_case = 2\n\n[[grid]]\ntide = ["ebb"]\n'
                    'current_speed_kn = [0.4]\nwind_speed_kn = [20.0]\nwind_from_deg = [0.0]\n')
    result = invoke("campaign", "--pilot", "general", "--channel", "porto-sudeste", "--grid", grid, "--out",
                    tmp_path / "c", "--no-report", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["runs"] == 2
    manifest = json.loads((tmp_path / "c" / "manifest.json").read_text())
    assert "pilot:general#" in json.dumps(manifest)


def test_bench_generalization_takes_runs_and_pilots(generated_run, tmp_path, monkeypatch):
    """The benchmark command on a cut-down suite (two channels, one condition per suite): one row per pilot and
    suite, the default-gain autopilot always among them, every transit written."""
    import navsim.generalization as gen

    full = gen.load_suite()
    cut = gen.FrozenSuite((full.channels[0], full.channels[-1]),
                          {name: c[:1] for name, c in full.conditions.items()}, full.meta, full.digest)
    monkeypatch.setattr(gen, "load_suite", lambda directory: cut)
    result = invoke("bench", "generalization", generated_run, "--pilot", "general", "--json", "--transits",
                    tmp_path / "t.json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    rows = report["rows"]
    assert report["suite"]["sha256"] == full.digest and report["suite"]["name"] == "benchmark"
    assert len(report["paired"]) == 3 * 2  # 3 pilot pairs x 2 suites
    assert {r["pilot"] for r in rows} == {f"{generated_run} (apex-dqn)", "pilot general (apex-dqn)",
                                          "autopilot (default gains)"}
    assert all(r["n_transits"] == 2 for r in rows) and len(rows) == 6
    transits = json.loads((tmp_path / "t.json").read_text())
    assert len(transits) == 12 and {t["suite_sha256"] for t in transits} == {full.digest}
    assert {r["suite_sha256"] for r in rows} == {full.digest}


@pytest.mark.parametrize("args, fragment", [
    (["evaluate", "--pilot", "nope", "--channel", "straight"], "unknown pilot 'nope'"),
    (["evaluate", "some-run", "--pilot", "general"], "not both"),
    (["evaluate"], "give a training run directory (RUN_DIR) or --pilot NAME"),
    (["evaluate", "--pilot", "general"], "trained on generated channels"),
    (["pilots", "show", "nope"], "unknown pilot 'nope'"),
])
def test_pilot_errors_are_one_line(args, fragment):
    assert_one_line_error(invoke(*args), fragment)


def test_the_shipped_general_pilot_was_trained_in_the_studies_default_physics():
    """Pilot v2 (issue 30): the shipped `general` was trained in the restricted-water physics with grounding, on the
    varied-trench pool with a pinned radius; its pilot.toml says so and a study of it raises no warning."""
    from algorithms.run_config import load_run_config
    from navsim.physics.confined import RESTRICTED_TERMS

    shipped = Path(__file__).resolve().parents[1] / "algorithms" / "pilots" / "general"
    run = load_run_config(shipped).run
    assert run.physics_terms() == RESTRICTED_TERMS and run.grounding is True
    assert (run.pool_bathymetry, run.pool_turning_radius_m) == ("varied", 1796.1)
    details = available()["general"].details
    assert details["physics"]["grounding"] is True and details["pool"]["bathymetry"] == "varied"
