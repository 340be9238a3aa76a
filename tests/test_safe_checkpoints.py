"""Checkpoints are tensors and plain data, read with ``torch.load(weights_only=True)`` only (issue 14).

(a) the codec round-trips nested structures with every array dtype; (b) a checkpoint carrying a pickle payload
(it would create a file when unpickled) is refused, and never run, by every command that reads checkpoints;
(c) a version-1 checkpoint is refused with the conversion hint and ``algorithms.convert_checkpoint --trust``
converts it; (d) FQI's forests, stored as arrays, predict bit-identically after a reload and resume; (e) every
learner's state saves and reloads through the safe format; plus malformed files.
"""

from __future__ import annotations

import collections
import dataclasses
import pathlib
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from test_qlearning import GAMMA, GOAL, ChainSpec, chain_obs, make_chain_env

from algorithms import checkpoints, runner
from algorithms.base import Learner
from algorithms.checkpoints import CheckpointError
from algorithms.common import checkpoint_codec as codec
from algorithms.common.array_forest import ArrayForest
from algorithms.convert_checkpoint import convert
from algorithms.convert_checkpoint import main as convert_main
from algorithms.fqi import Config as FQIConfig
from algorithms.fqi import FittedQIteration, _Constant, model_from_state, model_state
from algorithms.registry import build_learner
from algorithms.run_config import ResolvedConfig, RunConfig
from algorithms.runner import EnvFactory
from algorithms.settings import ConfigError
from cli.main import cli

LEARNERS = ("apex-dqn", "autopilot", "fqi", "ppo", "q-learning")
TINY = {"fqi": {"n_estimators": "5", "n_regression_iterations": "2", "round_steps": "1000"},
        "apex-dqn": {"mode": "sync", "learning_starts": "500", "replay_capacity": "4096"}}
GRID = Path(__file__).resolve().parents[1] / "channels" / "data" / "campaigns" / "campaign_example.toml"


def tiny_config(algo: str, steps: int = 2_000) -> ResolvedConfig:
    return runner.resolve_config(algo, settings={"n_vessels": "8", "eval_every_iterations": "1",
                                                 "eval_scenario": "calm", **TINY.get(algo, {})},
                                 overrides={"steps": steps, "seed": 1, "channel": "straight", "scenarios": ("calm",)})


def probe() -> np.ndarray:
    rng = np.random.default_rng(7)
    obs = rng.uniform(-1.0, 1.0, (128, 7)).astype(np.float32)
    obs[:, 5] = rng.uniform(0.0, 0.65, 128)
    return obs


# ---------------------------------------------------------------------------------------------- (a) the codec
DTYPES = ("bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64", "float16", "float32",
          "float64", "complex64", "complex128")


def test_codec_round_trips_every_dtype_through_weights_only(tmp_path):
    rng = np.random.default_rng(0)
    arrays = {dt: (rng.uniform(0.0, 100.0, (3, 4)) * (rng.random((3, 4)) < 0.7)).astype(dt) for dt in DTYPES}
    payload = {
        "arrays": arrays,
        "shapes": [np.zeros((0, 3), np.float32), np.asarray(7, np.int64), np.arange(12.0)[::-2],  # empty, 0-d, strided
                   np.asfortranarray(np.arange(6, dtype=np.int32).reshape(2, 3)), np.arange(4, dtype=">f8")],
        "strings": (np.array(["a", "bcd"]), np.array([[b"x"], [b"yz"]])),
        "scalars": {"f": np.float64(1.5), "i": np.int32(-3), "b": np.bool_(True), "u": np.uint64(2**63),
                    np.int64(4): "numpy key"},
        "plain": collections.OrderedDict(none=None, t=(1, 2.5, "s", b"b", 1 + 2j, [True]), big=2**100),
        "tensor": torch.arange(3.0), "rng": np.random.default_rng(1).bit_generator.state,
    }
    path = tmp_path / "payload.pt"
    codec.save(path, payload)
    back = codec.decode(torch.load(path, map_location="cpu", weights_only=True))
    for dt, arr in arrays.items():
        assert back["arrays"][dt].dtype == arr.dtype and np.array_equal(back["arrays"][dt], arr), dt
    for got, want in zip(back["shapes"], payload["shapes"], strict=True):
        assert got.dtype == want.dtype and got.shape == want.shape and np.array_equal(got, want)
    assert isinstance(back["strings"], tuple)
    for got, want in zip(back["strings"], payload["strings"], strict=True):
        assert got.dtype == want.dtype and np.array_equal(got, want)
    assert back["scalars"] == {"f": 1.5, "i": -3, "b": True, "u": 2**63, 4: "numpy key"}
    assert [type(v) for v in back["scalars"].values()] == [float, int, bool, int, str]
    assert [type(k) for k in back["scalars"]] == [str, str, str, str, int]
    assert back["plain"] == payload["plain"] and type(back["plain"]) is collections.OrderedDict
    assert torch.equal(back["tensor"], payload["tensor"]) and back["rng"] == payload["rng"]
    np.random.default_rng().bit_generator.state = back["rng"]


@pytest.mark.parametrize("value, message", [
    (np.array([object()]), "dtype object"),
    (np.zeros(2, dtype=[("a", "f4")]), "cannot be stored safely"),
    (pathlib.Path("x"), "PosixPath"),
    ({"a": [1, {"b": object()}]}, "['a'][1]['b']"),
    ({codec.ARRAY_TAG: 1}, "reserved"),
])
def test_codec_refuses_what_has_no_safe_form(value, message):
    with pytest.raises(codec.CodecError) as info:
        codec.encode({"learner": value})
    assert message in str(info.value)


# ---------------------------------------------------------------------------------------------- (b) payloads
class Payload:
    """Unpickling this creates ``marker``: what a crafted "checkpoint for channel X" could do."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


def crafted(path: Path, marker: Path, **save_kwargs) -> None:
    """A file that looks like a checkpoint (version, algo, driver...) with the payload as the learner state."""
    torch.save({"version": checkpoints.CHECKPOINT_VERSION, "algo": "q-learning", "learner": Payload(marker),
                "driver": {"iteration": 2, "env_steps": 2000}, "config": {}}, path, **save_kwargs)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """A real q-learning run (2,000 experiences on the straight channel)."""
    out = tmp_path_factory.mktemp("run") / "q"
    runner.train(tiny_config("q-learning"), out, quiet=True)
    assert (out / "checkpoints" / "latest.pt").is_file()
    return out


@pytest.fixture
def poisoned_run(tiny_run, tmp_path) -> tuple[Path, Path]:
    """A copy of the tiny run with every checkpoint replaced by the payload; (run dir, marker)."""
    run_dir, marker = tmp_path / "shared-run", tmp_path / "PWNED"
    shutil.copytree(tiny_run, run_dir)
    for ckpt in (run_dir / "checkpoints").glob("*.pt"):
        crafted(ckpt, marker)
    return run_dir, marker


def test_the_payload_is_live(tmp_path):
    """The old loader (weights_only=False) runs the payload: the refusals below are not vacuous."""
    marker = tmp_path / "control"
    crafted(tmp_path / "control.pt", marker)
    torch.load(tmp_path / "control.pt", weights_only=False)
    assert marker.exists()


@pytest.mark.parametrize("legacy_format", [False, True])
def test_load_checkpoint_refuses_a_payload(tmp_path, legacy_format):
    marker, path = tmp_path / "PWNED", tmp_path / "latest.pt"
    crafted(path, marker, _use_new_zipfile_serialization=not legacy_format)
    with pytest.raises(CheckpointError) as info:
        checkpoints.load_checkpoint(path)
    message = str(info.value)
    assert str(path) in message and "objects other than tensors and plain data" in message and "refused" in message
    assert "weights_only=False" not in message and "convert_checkpoint" not in message
    assert not marker.exists()


def assert_refused(result, run_dir: Path, marker: Path) -> None:
    assert result.exit_code == 2, (result.exit_code, result.output)
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and "Traceback" not in result.stderr, result.stderr
    assert str(run_dir / "checkpoints") in errors[0] and "refused" in errors[0], errors[0]
    assert not marker.exists()


def test_every_reader_refuses_the_payload(poisoned_run, tmp_path):
    run_dir, marker = poisoned_run
    latest = run_dir / "checkpoints" / "latest.pt"
    before = latest.read_bytes()
    with pytest.raises(CheckpointError, match="refused"):
        runner.load_policy(run_dir)
    invoke = CliRunner().invoke
    assert_refused(invoke(cli, ["evaluate", str(run_dir)]), run_dir, marker)
    assert_refused(invoke(cli, ["train", "--resume", str(run_dir), "--algo", "q-learning", "--steps", "4000"]),
                   run_dir, marker)
    assert_refused(invoke(cli, ["campaign", str(run_dir), "--grid", str(GRID), "--vessels-per-case", "1",
                                "--out", str(tmp_path / "campaign")]), run_dir, marker)
    # navsim figures: the transit evaluation loads the run's final policy
    from paper_figures import transits

    with pytest.raises(CheckpointError, match="refused"):
        transits.ensure_transits(run_dir, "shared", ["calm"], tmp_path / "figures", log=lambda *_: None)
    # the converter reads nothing without --trust
    assert convert_main([str(latest), str(tmp_path / "new.pt")]) == 2
    assert not marker.exists() and latest.read_bytes() == before and not (tmp_path / "new.pt").exists()


# ---------------------------------------------------------------------------------------------- (c) version 1
def write_v1(path: Path, v2: dict) -> None:
    """What an earlier release wrote: the decoded state (numpy arrays) pickled whole, version 1."""
    torch.save({**v2, "version": 1}, path)


def test_version_1_is_refused_with_the_conversion_hint_and_converts(tiny_run, tmp_path, capsys):
    run_dir = tmp_path / "old-run"
    shutil.copytree(tiny_run, run_dir)
    latest = run_dir / "checkpoints" / "latest.pt"
    learner, _ = runner.load_policy(run_dir)
    expected = learner.act(probe())
    write_v1(latest, checkpoints.load_checkpoint(latest))
    with pytest.raises(CheckpointError) as info:
        runner.load_policy(run_dir)
    message = str(info.value)
    assert str(latest) in message and "earlier navsim release" in message and "unsafe pickling" in message
    assert checkpoints.CONVERT_COMMAND in message and "--trust" in message
    with pytest.raises(CheckpointError, match="--trust"):
        convert(latest, latest)
    assert convert_main([str(latest), str(latest), "--trust"]) == 0 and "converted" in capsys.readouterr().out
    assert (run_dir / "checkpoints" / "latest.pt.v1").is_file()
    converted, _ = runner.load_policy(run_dir)
    np.testing.assert_array_equal(converted.act(probe()), expected)
    assert convert_main([str(latest), str(tmp_path / "again.pt"), "--trust"]) == 2  # already safe
    # a version-1 file without numpy objects loads under weights_only: refused by its version, same hint
    plain = tmp_path / "plain-v1.pt"
    torch.save({"version": 1, "algo": "autopilot", "learner": {}, "driver": {}, "config": {}}, plain)
    with pytest.raises(CheckpointError, match="earlier navsim release"):
        checkpoints.load_checkpoint(plain)


def test_converter_turns_pickled_fqi_forests_into_arrays(tmp_path):
    learner = chain_fqi()
    state = learner.state_dict()
    state["models"] = pickle.dumps(learner.models)  # version 1: the scikit-learn objects pickled
    old = tmp_path / "fqi-v1.pt"
    torch.save({"version": 1, "algo": "fqi", "learner": state, "driver": {"iteration": 1, "env_steps": 1000},
                "config": {}}, old)
    with pytest.raises(CheckpointError, match="convert_checkpoint"):
        checkpoints.load_checkpoint(old)
    new = convert(old, tmp_path / "fqi-v2.pt", trust=True)
    clone = fresh_fqi()
    clone.load_state_dict(checkpoints.load_checkpoint(new)["learner"])
    assert isinstance(clone.models[0], ArrayForest)
    np.testing.assert_array_equal(clone._q(clone.models, probe_chain()), learner._q(learner.models, probe_chain()))


# ---------------------------------------------------------------------------------------------- (d) FQI forests
FQI_SETTINGS = {"n_regression_iterations": 3, "n_estimators": 5, "round_steps": 600}


def chain_fqi(encoding: str = "input") -> FittedQIteration:
    config = dataclasses.replace(FQIConfig(), action_encoding=encoding, **FQI_SETTINGS)
    run = RunConfig(steps=1_000, n_vessels=8, gamma=GAMMA, seed=0, steps_per_iteration=200)
    learner = FittedQIteration(ChainSpec(), config, 0, run)
    learner.setup(make_chain_env())
    while learner.env_steps < run.steps:
        learner.run_iteration()
    return learner


def fresh_fqi(encoding: str = "input") -> FittedQIteration:
    config = dataclasses.replace(FQIConfig(), action_encoding=encoding, **FQI_SETTINGS)
    return FittedQIteration(ChainSpec(), config, 0, RunConfig(steps=1_000, n_vessels=8, gamma=GAMMA, seed=0))


def probe_chain() -> np.ndarray:
    rng = np.random.default_rng(3)
    obs = np.concatenate([chain_obs(np.arange(GOAL)), rng.normal(0.0, 1.0, (200, 7)).astype(np.float32)])
    obs[-3:, 2] = np.nan  # scikit-learn's missing-value rule, reproduced
    return obs


@pytest.mark.parametrize("encoding", ["input", "per_action"])
def test_fqi_forests_reload_bit_identical_and_resume(tmp_path, encoding):
    learner = chain_fqi(encoding)
    resolved = ResolvedConfig("fqi", learner.run, learner.config)
    path = tmp_path / "fqi.pt"
    checkpoints.save_checkpoint(path, learner, {"iteration": 5, "env_steps": learner.env_steps}, resolved)
    clone = fresh_fqi(encoding)
    clone.load_state_dict(checkpoints.load_checkpoint(path)["learner"])
    obs = probe_chain()
    assert all(isinstance(m, ArrayForest) for m in clone.models)
    np.testing.assert_array_equal(clone._q(clone.models, obs), learner._q(learner.models, obs))
    np.testing.assert_array_equal(clone.act(obs), learner.act(obs))
    x = np.concatenate([obs, np.zeros((len(obs), 1), np.float32)], axis=1) if encoding == "input" else obs
    for fitted, loaded in zip(learner.models, clone.models, strict=True):
        for tree, array_tree in zip(fitted.estimators_, loaded.estimators_, strict=True):
            np.testing.assert_array_equal(array_tree.predict(x, check_input=False),
                                          tree.predict(x.astype(np.float32), check_input=False))
        fitted.set_params(n_jobs=1)  # scikit-learn then sums its trees in order, too
        np.testing.assert_array_equal(loaded.predict(x), fitted.predict(x))
    # a reloaded model saves again in the same form
    again = fresh_fqi(encoding)
    again.load_state_dict(codec.decode(codec.encode(clone.state_dict())))
    np.testing.assert_array_equal(again._q(again.models, obs), clone._q(clone.models, obs))
    # resume: the loaded forests only predict (warm start); the next round fits new Extra-Trees, identically
    learner.regress()
    clone.regress()
    assert not isinstance(clone.models[0], ArrayForest)
    np.testing.assert_array_equal(clone._q(clone.models, obs), learner._q(learner.models, obs))


def test_fqi_constants_store_and_other_regressors_are_refused():
    assert model_from_state(model_state(_Constant(0.0))).predict(np.zeros((3, 2))).tolist() == [0.0] * 3

    class Custom:
        def predict(self, x):
            return np.zeros(len(x))

    learner = fresh_fqi()
    learner.models = [Custom()]
    with pytest.raises(ConfigError, match="cannot be stored in a checkpoint safely"):
        learner.state_dict()
    with pytest.raises(ValueError, match="numbered after"):  # a crafted tree that would loop
        ArrayForest.from_state({"n_features": 1, "trees": [{
            "children_left": np.array([1, 0, -1]), "children_right": np.array([2, 2, -1]),
            "feature": np.zeros(3, np.int64), "threshold": np.zeros(3), "value": np.zeros(3)}]})


# ---------------------------------------------------------------------------------------------- (e) every learner
@pytest.mark.parametrize("algo", LEARNERS)
def test_every_learner_round_trips_through_the_safe_format(tmp_path, algo):
    resolved = tiny_config(algo)
    run = resolved.run
    learner = build_learner(resolved)
    learner.setup(EnvFactory(run.channel, tuple(run.scenarios), run.dt, run.n_vessels, run.seed))
    result = learner.run_iteration()
    path = tmp_path / "latest.pt"
    checkpoints.save_checkpoint(path, learner, {"iteration": 1, "env_steps": int(result.env_steps)}, resolved)
    torch.load(path, map_location="cpu", weights_only=True)  # nothing but tensors and plain data
    data = checkpoints.load_checkpoint(path)
    assert data["version"] == 2 and data["algo"] == algo
    clone = build_learner(resolved)
    clone.load_state_dict(data["learner"])
    np.testing.assert_array_equal(clone.act(probe()), learner.act(probe()))
    # best.pt / adopted.pt: the policy alone where the learner exports it (no replay), else the whole state
    chosen = tmp_path / "best.pt"
    checkpoints.save_checkpoint(chosen, learner, {"iteration": 1, "env_steps": int(result.env_steps)}, resolved,
                           policy_only=True)
    data = checkpoints.load_checkpoint(chosen)
    exports = type(learner).policy_state is not Learner.policy_state
    assert ("policy" in data) == exports and ("learner" in data) == (not exports)
    again = build_learner(resolved)
    checkpoints.restore_learner(again, data, chosen)
    np.testing.assert_array_equal(again.act(probe()), learner.act(probe()))
    if exports:
        assert chosen.stat().st_size < path.stat().st_size
        with pytest.raises(CheckpointError, match="cannot be resumed from"):
            checkpoints.restore_learner(build_learner(resolved), data, chosen, for_resume=True)
    learner.close()


# ---------------------------------------------------------------------------------------------- malformed files
def _save(path: Path, obj) -> Path:
    torch.save(obj, path)
    return path


def test_malformed_checkpoints_are_checkpoint_errors(tmp_path):
    good = {"version": 2, "algo": "q-learning", "learner": {}, "driver": {"iteration": 1, "env_steps": 9},
            "config": {}}
    bad_array = codec.encode({"a": np.zeros(3)})["a"] | {"shape": [4]}
    cases = {
        "no version": ([1, 2], "not a navsim checkpoint"),
        "newer": (good | {"version": 3}, "has version 3"),
        "no learner": ({k: v for k, v in good.items() if k != "learner"}, "exactly one of a 'learner' state and a"),
        "learner and policy": (good | {"policy": {}}, "exactly one of a 'learner' state and a 'policy'"),
        "bad algo": (good | {"algo": 5}, "'algo' is missing or not a str"),
        "bad driver": (good | {"driver": {"iteration": "1", "env_steps": 9}}, "driver 'iteration'"),
        "bad array": (good | {"learner": {"q": bad_array}}, "malformed encoded array"),
    }
    for name, (obj, message) in cases.items():
        with pytest.raises(CheckpointError, match=message):
            checkpoints.load_checkpoint(_save(tmp_path / f"{name}.pt", obj))
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="is corrupt or holds objects other than .* refused"):
        checkpoints.load_checkpoint(garbage)
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(_save(tmp_path / "whole.pt", good).read_bytes()[:200])
    with pytest.raises(CheckpointError, match="corrupt or unreadable"):
        checkpoints.load_checkpoint(truncated)
