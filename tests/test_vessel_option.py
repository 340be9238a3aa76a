"""`--vessel NAME|FILE` in `navsim train`, `evaluate`, `campaign` and the benchmarks (issue 19, part 5).

A run records its ship (config.toml's ``[run] vessel``, meta.json) and sails it in training and in its periodic
evaluations; ``--resume`` keeps it and refuses another; a vessel FILE is copied into the run (RUN/vessel.toml) and
the run keeps working after the original is deleted; ``evaluate`` / ``campaign`` sail the policy's own ship or
``--vessel``'s and record which; bad names and files are one-line errors. Tiny q-learning runs on the straight
channel (19 m deep) in calm water; the KVLCC2 (draft 20.8 m) would ground there at once, so its runs and
evaluations sail with ``grounding=false`` (their under-keel clearance is negative: a real check of the ship).
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import tomllib
from cli_helpers import assert_one_line_error
from click.testing import CliRunner

from algorithms import periodic_eval, runner
from algorithms.run_config import VESSEL_FILE, load_run_config
from channels.campaign import load_campaign
from cli.main import cli
from navsim.campaign import sailing_vessel
from navsim.vessels import _DATA_DIR, load_vessel

KVLCC2_BEAM_M = 58.0
SUEZMAX_BEAM_M = 47.85
TINY_RUN = ["--algo", "q-learning", "--steps", "1000", "--seed", "1", "--channel", "straight", "--scenarios", "calm",
            "--set", "n_vessels=8", "--set", "eval_every_iterations=1", "--set", "eval_scenario=calm"]
NO_GROUNDING = ["--set", "grounding=false"]
GRID = """
[campaign]
name = "one"
vessels_per_case = 1
{vessel}
[[grid]]
tide = ["none"]
current_speed_kn = [0.0]
wind_speed_kn = [0.0]
wind_from_deg = [0.0]
"""


def invoke(*args) -> object:
    return CliRunner().invoke(cli, [str(a) for a in args])


def train_recording(*args) -> tuple[object, list[str]]:
    """``navsim train ARGS`` and the names of the ships of every environment it built (training and evaluation)."""
    import navsim.evaluation

    ships: list[str] = []
    factory_call, evaluation_env = runner.EnvFactory.__call__, navsim.evaluation.evaluation_env

    def recording_call(self, *a, **kw):
        env = factory_call(self, *a, **kw)
        ships.append(env.vessel.name)
        return env

    def recording_eval(*a, **kw):
        env = evaluation_env(*a, **kw)
        ships.append(env.vessel.name)
        return env

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(runner.EnvFactory, "__call__", recording_call)
        mp.setattr(navsim.evaluation, "evaluation_env", recording_eval)
        periodic_eval._EVAL_ENVS.clear()  # every evaluation batch is built (and seen) again
        result = invoke("train", *args)
    return result, ships


def vessel_file(path: Path, name: str = "testship") -> Path:
    """A vessel file: the KVLCC2's data under another name."""
    text = (_DATA_DIR / "kvlcc2.toml").read_text()
    first = next(line for line in text.splitlines() if line.startswith("name"))
    path.write_text(text.replace(first, f'name = "{name}"', 1))
    return path


@pytest.fixture(scope="module")
def kvlcc2_run(tmp_path_factory) -> tuple[Path, list[str]]:
    out = tmp_path_factory.mktemp("kvlcc2") / "run"
    result, ships = train_recording(*TINY_RUN, *NO_GROUNDING, "--vessel", "kvlcc2", "--out", out)
    assert result.exit_code == 0, result.output
    return out, ships


@pytest.fixture(scope="module")
def suezmax_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("suezmax") / "run"
    result = invoke("train", *TINY_RUN, "--out", out)
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def file_run(tmp_path_factory) -> tuple[Path, Path, bytes]:
    """A run on a vessel FILE whose original has been deleted after training: (run, original path, its bytes)."""
    base = tmp_path_factory.mktemp("file")
    original = vessel_file(base / "testship.toml")
    data = original.read_bytes()
    result = invoke("train", *TINY_RUN, *NO_GROUNDING, "--vessel", original, "--out", base / "run")
    assert result.exit_code == 0, result.output
    original.unlink()
    return base / "run", original, data


# ------------------------------------------------------------------ train
def test_train_records_and_sails_the_vessel(kvlcc2_run):
    run_dir, ships = kvlcc2_run
    config = tomllib.loads((run_dir / "config.toml").read_text())
    assert config["run"]["vessel"] == "kvlcc2"
    meta = json.loads((run_dir / "meta.json").read_text())
    assert meta["vessel"] == {"name": "kvlcc2", "builtin": "kvlcc2"} and "--vessel kvlcc2" in meta["command"]
    assert not (run_dir / VESSEL_FILE).exists()  # a built-in ship is kept by name
    assert len(ships) >= 2 and set(ships) == {"kvlcc2"}  # the training batch and the evaluation batch
    resolved = load_run_config(run_dir)
    assert resolved.run.vessel == "kvlcc2"
    env = runner.EnvFactory.for_run(resolved.run)(n_vessels=2)
    assert env.vessel.beam_m == KVLCC2_BEAM_M != SUEZMAX_BEAM_M


def test_set_and_config_file_name_the_vessel_too(tmp_path):
    assert runner.resolve_config("q-learning", settings={"vessel": "kvlcc2"}).run.vessel == "kvlcc2"
    config = tmp_path / "run.toml"
    config.write_text('[run]\nvessel = "kvlcc2"\n')
    assert runner.resolve_config("q-learning", config_file=str(config)).run.vessel == "kvlcc2"
    assert runner.resolve_config("q-learning").run.vessel == "suezmax"  # the paper's ship by default


def test_a_run_from_before_the_vessel_setting_sails_suezmax(suezmax_run, tmp_path):
    old = tmp_path / "old"
    shutil.copytree(suezmax_run, old)
    config = tomllib.loads((old / "config.toml").read_text())
    del config["run"]["vessel"]
    import tomli_w

    (old / "config.toml").write_text(tomli_w.dumps(config))
    assert load_run_config(old).run.vessel == "suezmax"
    result = invoke("evaluate", old, "--scenarios", "calm", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["calm"]["vessel"] == "suezmax"


# ------------------------------------------------------------------ a vessel file
def test_a_vessel_file_is_copied_into_the_run(file_run):
    run_dir, original, data = file_run
    assert (run_dir / VESSEL_FILE).read_bytes() == data
    config = tomllib.loads((run_dir / "config.toml").read_text())
    assert config["run"]["vessel"] == VESSEL_FILE  # relative to the run directory
    meta = json.loads((run_dir / "meta.json").read_text())["vessel"]
    assert meta == {"name": "testship", "source": str(original.resolve()), "sha256": hashlib.sha256(data).hexdigest(),
                    "copy": VESSEL_FILE}
    assert load_run_config(run_dir).run.vessel == str((run_dir / VESSEL_FILE).resolve())


def test_a_run_on_a_vessel_file_evaluates_moves_and_resumes_without_the_original(file_run, tmp_path):
    run_dir, original, _ = file_run
    assert not original.exists()
    result = invoke("evaluate", run_dir, "--scenarios", "calm", "--json", *NO_GROUNDING)
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["calm"]["vessel"] == "testship"
    moved = tmp_path / "moved"
    shutil.copytree(run_dir, moved)
    assert load_run_config(moved).run.vessel == str((moved / VESSEL_FILE).resolve())
    result, ships = train_recording("--resume", moved, "--steps", "2000")
    assert result.exit_code == 0, result.output
    assert "finished: 2 iterations" in result.stdout and set(ships) == {"testship"}


def test_resume_keeps_the_vessel_and_refuses_another(file_run, kvlcc2_run, tmp_path):
    run_dir, _, data = file_run
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
    assert_one_line_error(invoke("train", "--resume", run_dir, "--vessel", "kvlcc2"), "--vessel kvlcc2",
                          "does not match the run", "'testship'", "leave --vessel out")
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == before
    kv_dir, _ = kvlcc2_run
    assert_one_line_error(invoke("train", "--resume", kv_dir, "--vessel", "suezmax"), "sails 'kvlcc2'")
    same = vessel_file(tmp_path / "same.toml")  # the same particulars from another file: the run's own ship
    assert same.read_bytes() == data
    result = invoke("train", "--resume", run_dir, "--vessel", same)
    assert result.exit_code == 0, result.output  # the budget is spent: nothing more to train


def test_force_over_the_run_that_holds_the_vessel_file(file_run, tmp_path):
    run_dir, _, data = file_run
    again = tmp_path / "again"
    shutil.copytree(run_dir, again)
    result = invoke("train", *TINY_RUN, *NO_GROUNDING, "--vessel", again / VESSEL_FILE, "--out", again, "--force")
    assert result.exit_code == 0, result.output
    assert (again / VESSEL_FILE).read_bytes() == data


# ------------------------------------------------------------------ evaluate on another ship
def test_evaluate_sails_the_runs_ship_or_another(suezmax_run, kvlcc2_run, tmp_path):
    own = invoke("evaluate", suezmax_run, "--scenarios", "calm", "--json")
    assert own.exit_code == 0, own.output
    own = json.loads(own.stdout)["calm"]
    out = tmp_path / "on-kvlcc2"
    other = invoke("evaluate", suezmax_run, "--scenarios", "calm", "--json", "--vessel", "kvlcc2", "--out", out,
                   *NO_GROUNDING)
    assert other.exit_code == 0, other.output
    other = json.loads(other.stdout)["calm"]
    assert own["vessel"] == "suezmax" and other["vessel"] == "kvlcc2"
    assert own["min_ukc_m"] > 0 > other["min_ukc_m"]  # 17.16 m of draft in 19 m of water; 20.8 m aground
    record = json.loads((out / "evaluation.json").read_text())
    assert record["vessel"] == "kvlcc2" and record["trained_vessel"] == "suezmax"
    assert record["scenarios"]["calm"]["min_ukc_m"] == other["min_ukc_m"]
    assert str(np.load(out / "evaluation.npz")["vessel"]) == "kvlcc2"
    text = invoke("evaluate", suezmax_run, "--scenarios", "calm", "--vessel", "kvlcc2", "--out", out, *NO_GROUNDING)
    assert "vessel kvlcc2 (the policy was trained on suezmax)" in text.stdout
    kv_dir, _ = kvlcc2_run
    default = invoke("evaluate", kv_dir, "--scenarios", "calm", "--json", *NO_GROUNDING)
    assert default.exit_code == 0, default.output
    assert json.loads(default.stdout)["calm"]["vessel"] == "kvlcc2"  # the run's own ship by default


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("command", ["train", "evaluate", "campaign", "bench-physics", "bench-env", "bench-apex"])
def test_unknown_vessel_is_a_one_line_error(command, suezmax_run, tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text(GRID.format(vessel=""))
    args = {"train": ["train", *TINY_RUN, "--out", tmp_path / "run"],
            "evaluate": ["evaluate", suezmax_run, "--scenarios", "calm"],
            "campaign": ["campaign", suezmax_run, "--grid", grid, "--out", tmp_path / "c", "--no-report"],
            "bench-physics": ["bench", "physics", "--sizes", "1", "--min-time", "0.01"],
            "bench-env": ["bench", "env", "--sizes", "1", "--min-time", "0.01"],
            "bench-apex": ["bench", "apex", "--seconds", "0.1", "--end-to-end-steps", "0"]}[command]
    assert_one_line_error(invoke(*args, "--vessel", "nope"), "unknown vessel 'nope'", "kvlcc2", "suezmax")
    assert not (tmp_path / "run").exists() and not (tmp_path / "c").exists()


@pytest.mark.parametrize("command", ["train", "evaluate"])
def test_bad_vessel_file_is_a_one_line_error(command, suezmax_run, tmp_path):
    bad = vessel_file(tmp_path / "bad.toml")
    bad.write_text(bad.read_text().replace("\nbeam_m =", "\nbeam_m_typo =", 1))
    missing = tmp_path / "missing.toml"
    args = ["train", *TINY_RUN, "--out", tmp_path / "run"] if command == "train" else \
        ["evaluate", suezmax_run, "--scenarios", "calm"]
    assert_one_line_error(invoke(*args, "--vessel", bad), str(bad), "beam_m_typo")
    assert_one_line_error(invoke(*args, "--vessel", missing), str(missing))
    assert not (tmp_path / "run").exists()


def test_a_run_missing_its_vessel_copy_is_a_one_line_error(file_run, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(file_run[0], broken)
    (broken / VESSEL_FILE).unlink()
    assert_one_line_error(invoke("evaluate", broken, "--json"), "vessel.toml", "missing")
    assert_one_line_error(invoke("train", "--resume", broken), "vessel.toml", "missing")


# ------------------------------------------------------------------ campaign
def test_campaign_vessel_precedence(tmp_path):
    plain, named = tmp_path / "plain.toml", tmp_path / "named.toml"
    plain.write_text(GRID.format(vessel=""))
    named.write_text(GRID.format(vessel='vessel = "suezmax"'))
    assert sailing_vessel(load_campaign(plain), None, "kvlcc2") == "kvlcc2"  # the policy's ship
    assert sailing_vessel(load_campaign(named), None, "kvlcc2") == "suezmax"  # the file names one
    assert sailing_vessel(load_campaign(named), "kvlcc2", "suezmax") == "kvlcc2"  # --vessel first
    assert sailing_vessel(load_campaign(plain)) == "suezmax"


def test_campaign_records_the_ship_and_refuses_to_mix_ships(suezmax_run, tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text(GRID.format(vessel=""))
    out = tmp_path / "campaign"
    args = ["campaign", suezmax_run, "--grid", grid, "--out", out, "--no-report"]
    result = invoke(*args, "--json", "--vessel", "kvlcc2", *NO_GROUNDING)
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["vessel"] == "kvlcc2" and data["runs"] == 1
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["vessel"] == {"name": "kvlcc2", "source": "kvlcc2", "sha256": None}
    assert data["conditions"][0]["min_ukc_min_m"] < 0  # the KVLCC2's draft: 20.8 m in 19 m of water
    before = (out / "manifest.json").read_bytes()
    assert_one_line_error(invoke(*args, *NO_GROUNDING), "sailed by 'kvlcc2'", "sails 'suezmax'", "--force")
    assert (out / "manifest.json").read_bytes() == before
    again = invoke(*args, "--vessel", "kvlcc2", *NO_GROUNDING)
    assert again.exit_code == 0 and "vessel kvlcc2" in again.stdout and "1 skipped" in again.stdout


# ------------------------------------------------------------------ benchmarks
def test_bench_sails_the_vessel(monkeypatch):
    import navsim.bench

    built = []
    simulator = navsim.bench.BatchSimulator

    def recording(n, vessel, **kw):
        built.append(vessel.name)
        return simulator(n, vessel, **kw)

    monkeypatch.setattr(navsim.bench, "BatchSimulator", recording)
    result = invoke("bench", "physics", "--sizes", "1", "--min-time", "0.01", "--vessel", "kvlcc2", "--json")
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout)
    assert [r["vessel"] for r in rows] == ["kvlcc2"] and rows[0]["taichi_transitions_per_s"] > 0
    assert built == ["kvlcc2", "kvlcc2"]  # the paper's model and the restricted-water one
    result = invoke("bench", "env", "--sizes", "1", "--min-time", "0.01", "--vessel", "kvlcc2", "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["vessel"] == "kvlcc2" and data["batch"][0]["vessel"] == "kvlcc2"
    text = invoke("bench", "env", "--sizes", "1", "--min-time", "0.01")
    assert "vessel=suezmax" in text.stdout  # the paper's ship by default
    assert load_vessel("kvlcc2").beam_m == KVLCC2_BEAM_M



def test_a_pilot_exported_from_a_vessel_file_run_keeps_the_ship(tmp_path):
    from algorithms.pilots import export_pilot, load_pilot

    original = vessel_file(tmp_path / "testship.toml")
    data = original.read_bytes()
    run_args = [a if a != "q-learning" else "ppo" for a in TINY_RUN]
    result = invoke("train", *run_args, *NO_GROUNDING, "--vessel", original, "--out", tmp_path / "run")
    assert result.exit_code == 0, result.output
    original.unlink()
    export_pilot(tmp_path / "run", tmp_path / "pilots" / "tanker", name="tanker", description="on a vessel file",
                 checkpoint="latest")
    assert (tmp_path / "pilots" / "tanker" / VESSEL_FILE).read_bytes() == data
    _, resolved, info = load_pilot("tanker", root=tmp_path / "pilots")
    assert load_vessel(resolved.run.vessel).name == "testship" and info.details["vessel"] == "testship"
