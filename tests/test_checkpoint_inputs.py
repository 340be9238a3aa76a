"""Checkpoint inputs (issue 27): NaN or infinite weights and out-of-range counters are refused with a named error
naming the file and the tensor or counter, by every reader; an Ape-X actor that cannot start ends the run instead
of restarting for ever."""

from __future__ import annotations

import collections
import dataclasses
import math
import types
from pathlib import Path

import pytest
import torch
from actor_failures import failing_env, vanishing_env
from cli_helpers import assert_one_line_error
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from algorithms.checkpoints import CheckpointError, load_checkpoint
from algorithms.common import checkpoint_codec as codec
from algorithms.runner import resolve_config, train
from channels.limits import MAX_CHECKPOINT_COUNTER
from cli.main import cli

DRIVER = {"iteration": 3, "env_steps": 3000, "wall_s": 1.5, "episodes": 4, "returns": [1.0], "lengths": [5],
          "last_eval": math.nan}


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _payload(**entry) -> dict:
    return {"version": 2, "algo": "ppo", "driver": dict(DRIVER), "config": {}, **entry}


def _policy() -> dict:
    return {"actor": collections.OrderedDict(
        [("0.weight", torch.zeros(4, 3)), ("0.bias", torch.zeros(4)), ("2.weight", torch.ones(5, 4))])}


@pytest.fixture(scope="module")
def ql_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("inputs") / "ql"
    resolved = resolve_config("q-learning", settings={"n_vessels": "8", "eval_every_iterations": "1",
                                                      "checkpoint_every_iterations": "1"},
                              overrides={"steps": 2000, "seed": 0})
    train(resolved, out, quiet=True)
    return out


# ------------------------------------------------------------------ finite weights
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(bad=st.sampled_from([math.nan, math.inf, -math.inf]), tensor=st.sampled_from(["0.weight", "0.bias", "2.weight"]),
       index=st.integers(0, 3), dtype=st.sampled_from([torch.float32, torch.float64, torch.float16]))
def test_a_policy_with_nan_or_inf_weights_is_refused_naming_file_and_tensor(tmp_path, bad, tensor, index, dtype):
    policy = _policy()
    weights = policy["actor"][tensor].to(dtype)
    weights.view(-1)[index] = bad
    policy["actor"][tensor] = weights
    path = tmp_path / "best.pt"
    codec.save(path, _payload(policy=policy))
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(path)
    message = str(err.value)
    assert str(path) in message and f"policy['actor'][{tensor!r}]" in message and "NaN or infinite" in message
    codec.save(path, _payload(policy=_policy()))  # the same file with finite weights loads
    assert set(load_checkpoint(path)["policy"]["actor"]) == {"0.weight", "0.bias", "2.weight"}


def test_numpy_weights_of_a_learner_state_are_checked_but_recorded_experience_is_not(tmp_path):
    import numpy as np

    table = np.zeros((6, 5))
    table[2, 1] = np.inf
    state = {"table": {"q": table}, "env_steps": 3000, "replay": {"obs": np.full(3, np.nan)}}
    path = tmp_path / "latest.pt"
    codec.save(path, _payload(algo="q-learning", learner=state))
    with pytest.raises(CheckpointError, match=r"learner\['table'\]\['q'\] holds 1 NaN or infinite value"):
        load_checkpoint(path)
    state["table"]["q"][2, 1] = 0.0  # the replay's NaN (not a weight) is no reason to refuse
    codec.save(path, _payload(algo="q-learning", learner=state))
    assert load_checkpoint(path)["learner"]["env_steps"] == 3000


def _poison(path: Path, edit) -> None:
    data = torch.load(path, weights_only=True)
    edit(data)
    torch.save(data, path)


def test_evaluate_and_resume_refuse_nan_weights_and_touch_nothing(ql_run, tmp_path):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(ql_run, run)

    def nan_table(data):
        data["learner"]["table"]["q"]["data"][0, 0] = math.nan

    _poison(run / "checkpoints" / "latest.pt", nan_table)
    _poison(run / "checkpoints" / "best.pt", nan_table)
    before = _tree(run)
    for args in (["evaluate", str(run), "--scenarios", "calm", "--channel", "straight"],
                 ["evaluate", str(run), "--checkpoint", str(run / "checkpoints" / "best.pt")],
                 ["train", "--resume", str(run), "--steps", "4000"]):
        result = CliRunner().invoke(cli, args)
        assert_one_line_error(result, "latest.pt" if "--checkpoint" not in args else "best.pt",
                              "learner['table']['q']", "NaN or infinite")
    assert _tree(run) == before


# ------------------------------------------------------------------ counters
COUNTER_VALUES = st.one_of(st.integers(max_value=-1), st.integers(min_value=MAX_CHECKPOINT_COUNTER + 1),
                           st.floats(allow_nan=True), st.booleans(), st.none(), st.text(max_size=3),
                           st.lists(st.integers(0, 3), max_size=2))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(["env_steps", "updates", "trained_samples", "target_updates", "owed_updates"]),
       value=COUNTER_VALUES)
def test_edited_counters_are_a_named_checkpoint_error(tmp_path, key, value):
    if key == "owed_updates" and type(value) in (int, float) and math.isfinite(value) and \
            0 <= value <= MAX_CHECKPOINT_COUNTER:
        return  # a fractional counter may be any finite amount in range
    counters = {"env_steps": 3000, "updates": 10, "trained_samples": 1280, "last_target_at": 0, "target_updates": 0,
                "owed_updates": 0.5, "actor_restarts": 0, key: value}
    path = tmp_path / "latest.pt"
    codec.save(path, _payload(algo="apex-dqn", learner={"online": _policy()["actor"], "counters": counters}))
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(path)
    assert str(path) in str(err.value) and f"['counters'][{key!r}]" in str(err.value)


@pytest.mark.parametrize("edit, fragment", [
    ({"iteration": -1}, "driver 'iteration'"), ({"env_steps": 1e20}, "driver 'env_steps'"),
    ({"episodes": "4"}, "driver 'episodes'"), ({"wall_s": math.inf}, "driver 'wall_s'"),
    ({"returns": [1.0, "2"]}, "driver 'returns'"), ({"best_eval": math.inf}, "driver 'best_eval'"),
    ({"last_eval": "0.5"}, "driver 'last_eval'"), ({"lengths": {"a": 1}}, "driver 'lengths'"),
    ({"adopted_at_env_steps": 2**60}, "driver 'adopted_at_env_steps'"),
])
def test_an_edited_driver_entry_is_a_named_checkpoint_error(tmp_path, edit, fragment):
    path = tmp_path / "latest.pt"
    codec.save(path, {**_payload(policy=_policy()), "driver": {**DRIVER, **edit}})
    with pytest.raises(CheckpointError, match="malformed") as err:
        load_checkpoint(path)
    assert fragment in str(err.value) and str(path) in str(err.value)


def test_unknown_counters_are_refused(tmp_path):
    path = tmp_path / "latest.pt"
    counters = {"env_steps": 3000, "online": 1}  # setattr(learner, "online", ...) would replace the network
    codec.save(path, _payload(algo="apex-dqn", learner={"online": _policy()["actor"], "counters": counters}))
    with pytest.raises(CheckpointError, match=r"unknown entry 'online'"):
        load_checkpoint(path)


def test_resume_with_edited_counters_in_latest_pt_is_one_line_and_touches_nothing(ql_run, tmp_path):
    import shutil

    for value in (-5, "300", 2.5, 10**30):
        run = tmp_path / f"run-{value}"
        shutil.copytree(ql_run, run)
        _poison(run / "checkpoints" / "latest.pt", lambda data, v=value: data["learner"].__setitem__("env_steps", v))
        before = _tree(run)
        result = CliRunner().invoke(cli, ["train", "--resume", str(run), "--steps", "4000"])
        assert_one_line_error(result, "latest.pt", "learner['env_steps']", "whole number")
        assert _tree(run) == before


# ------------------------------------------------------------------ Ape-X actors that cannot start
def _fake_actors(n: int = 1):
    from algorithms.apex.actor_pools import ProcessActors

    actors = object.__new__(ProcessActors)
    actors.procs = [types.SimpleNamespace(pid=100 + p, exitcode=1, is_alive=lambda: False) for p in range(n)]
    actors.restarts = 0
    actors._delivered, actors._in_a_row = [False] * n, [0] * n
    actors._start_failure, actors._reasons = [None] * n, {}
    started = []

    def start(p):
        started.append(p)
        return types.SimpleNamespace(pid=200 + len(started), exitcode=1, is_alive=lambda: False)

    actors._start = start
    return actors, started


def test_an_actor_failing_the_same_way_at_start_ends_the_run():
    from algorithms.apex.actor_pools import ActorFailedError

    actors, started = _fake_actors()
    actors._reasons[100] = "SimulationInputError: dt must be positive"
    actors._restart_dead()  # once: it may have been a passing trouble
    assert started == [0] and actors.restarts == 1
    actors._reasons[201] = "SimulationInputError: dt must be positive"
    with pytest.raises(ActorFailedError, match="failed twice at its start, the same way: SimulationInputError"):
        actors._restart_dead()


def test_an_actor_ending_again_and_again_ends_the_run_after_the_limit():
    from algorithms.apex.actor_pools import MAX_ACTOR_FAILURES_IN_A_ROW, ActorFailedError

    actors, started = _fake_actors()
    actors._delivered[0] = True  # it had delivered: each failure differs, none at its start ...
    with pytest.raises(ActorFailedError, match=f"{MAX_ACTOR_FAILURES_IN_A_ROW} times in a row"):
        for attempt in range(MAX_ACTOR_FAILURES_IN_A_ROW + 1):
            actors._reasons[actors.procs[0].pid] = f"failure {attempt}"
            actors._restart_dead()
    assert len(started) == MAX_ACTOR_FAILURES_IN_A_ROW - 1


def test_a_delivering_actor_restarts_without_end():
    actors, started = _fake_actors()
    for _ in range(10):  # killed after delivering each time: restarted every time, counted
        actors._delivered[0], actors._in_a_row[0] = True, 0
        actors._restart_dead()
    assert len(started) == 10 and actors.restarts == 10


@pytest.mark.parametrize("make_env, fragment", [(failing_env, "RuntimeError: this environment cannot be built"),
                                                (vanishing_env, "exit code 9")])
def test_real_actor_processes_that_cannot_start_end_with_a_named_error(make_env, fragment):
    import numpy as np

    from algorithms.apex.actor_pools import ActorFailedError, ProcessActors
    from algorithms.apex.config import ApexConfig
    from algorithms.run_config import RunConfig

    config = dataclasses.replace(ApexConfig(), actor_processes=1, n_actors=1)
    weights = [(np.zeros((2, 2), np.float32), np.zeros(2, np.float32))]
    actors = ProcessActors(make_env, config, RunConfig(n_vessels=2), weights, 0)
    try:
        with pytest.raises(ActorFailedError, match=fragment):
            for _ in range(20):
                actors.next_message(0)
    finally:
        actors.close()


def test_a_shipped_pilot_with_nan_weights_is_refused(tmp_path):
    """Reproducer 7: NaN weights in a pilot's policy.pt (the policy would always take the first action)."""
    import shutil

    from algorithms.pilots import PILOTS_DIR, PilotError, load_pilot

    shutil.copytree(PILOTS_DIR / "general", tmp_path / "general")
    weights = tmp_path / "general" / "policy.pt"
    data = torch.load(weights, map_location="cpu", weights_only=True)
    name, tensor = next((k, v) for k, v in data["policy"]["online"].items() if v.is_floating_point())
    tensor.view(-1)[3] = math.nan
    torch.save(data, weights)
    with pytest.raises(PilotError, match=r"policy\.pt.*not finite|NaN") as info:
        load_pilot("general", root=tmp_path)
    assert name in str(info.value)
