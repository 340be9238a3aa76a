"""Every study says its physics (issue 29 item 6): ``--set physics=paper|restricted``, the first-line notice,
the physics recorded in evaluation.json, the campaign's manifest, rows and report, and ``bench generalization``;
a criterion the physics cannot assess (the UKC in the paper's model) is "not assessed", never met."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import pytest
from click.testing import CliRunner

from algorithms.run_config import (
    PHYSICS_SETTINGS,
    ConfigError,
    RunConfig,
    expand_physics,
    load_run_config,
    resolve_config,
    study_physics,
)
from channels.loader import load_channel
from channels.scenarios import Scenario
from cli.main import cli
from navsim.evaluation import physics_name, physics_record
from navsim.physics.confined import PAPER_TERMS, RESTRICTED_TERMS, PhysicsTerms
from navsim.provenance import code_commit
from tests.cli_helpers import assert_one_line_error

ROOT = Path(__file__).resolve().parents[1]
GENERAL = ROOT / "algorithms" / "pilots" / "general-paper"
#: the first line of a study sailed by the pilot trained in the paper's model, and the start of its evaluate call
WARNED = "WARNING: pilot general-paper (apex-dqn) was trained in the paper physics"
EVALUATE = ("evaluate", "--pilot", "general-paper", "--channel", "straight")
EVERY_FIELD = {f.name for f in dataclasses.fields(PhysicsTerms)}
GRID = ('[campaign]\nname = "phys"\nvessels_per_case = 2\n\n[[grid]]\ntide = ["ebb"]\ncurrent_speed_kn = [0.0]\n'
        'wind_speed_kn = [20.0]\nwind_from_deg = [0.0]\n\n[acceptance]\nmin_distance_m = 0.0\n'
        'max_mean_abs_rudder_deg = 90.0\nmax_peak_rudder_deg = 90.0\nmax_commands_per_min = 60.0\n'
        'max_drift_straight_deg = 90.0\nmax_drift_bend_deg = 90.0\n')


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def first_line(text: str) -> str:
    """The first line navsim printed (Taichi's start-up banner, when it comes in this process, is not ours)."""
    return next(line for line in text.splitlines() if not line.startswith("[Taichi]"))


def tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


# ------------------------------------------------------------------ the one switch
def test_physics_switch_sets_every_term_and_per_term_settings_win():
    assert expand_physics({"physics": "paper"}, "--set") == dict.fromkeys(PHYSICS_SETTINGS, False)
    assert expand_physics({"physics": " Restricted "}, "--set") == dict.fromkeys(PHYSICS_SETTINGS, True)
    mixed = expand_physics({"bank_effect": "true", "physics": "paper"}, "--set")  # the term wins, in any order
    assert mixed["bank_effect"] == "true" and not any(v for k, v in mixed.items() if k != "bank_effect")
    assert expand_physics({"seed": 3}, "--set") == {"seed": 3}
    with pytest.raises(ConfigError, match=r"physics = 'shallow'.*paper.*restricted.*very_shallow_factors"):
        expand_physics({"physics": "shallow"}, "--set")
    run = resolve_config("q-learning", settings={"physics": "paper"}).run  # train takes it too
    assert run.physics_terms() == PAPER_TERMS and run.grounding is False
    assert resolve_config("q-learning", settings={"physics": "paper", "squat": "on"}).run.physics_terms() == \
        dataclasses.replace(PAPER_TERMS, squat=True)


def test_physics_names_and_records_name_every_term():
    assert physics_name(RESTRICTED_TERMS, True) == "restricted" and physics_name(PAPER_TERMS, False) == "paper"
    assert physics_name(RESTRICTED_TERMS, False) == "custom (restricted with grounding off)"
    assert physics_name(dataclasses.replace(PAPER_TERMS, squat=True), False) == "custom (paper with squat on)"
    record = physics_record(PAPER_TERMS, False)
    assert set(record["terms"]) == EVERY_FIELD and record["grounding"] is False and not record["ukc_computed"]


def test_a_study_sails_the_default_physics_and_says_the_pilot_was_trained_in_the_papers():
    trained = load_run_config(GENERAL).run  # the first general pilot: trained before the restricted-water terms
    assert trained.physics_terms() == PAPER_TERMS
    default = study_physics(trained)
    assert default.env_kwargs() == {"physics": RESTRICTED_TERMS, "grounding": True}
    assert default.notice("pilot general-paper").startswith(
        "WARNING: pilot general-paper was trained in the paper physics.")
    paper = study_physics(trained, {"physics": "paper"})
    assert paper.notice("pilot general-paper").startswith(
        "WARNING: the paper physics, not the default (restricted).")
    assert study_physics(RunConfig()).notice().startswith("physics restricted: depth_field on")  # no warning
    with pytest.raises(ConfigError, match="only the physics can be changed here"):
        study_physics(trained, {"seed": "1"})


# ------------------------------------------------------------------ evaluate
def test_evaluate_names_its_physics_first_and_records_every_term(tmp_path):
    before = tree(tmp_path)
    out = tmp_path / "eval"
    result = invoke(*EVALUATE, "--scenarios", "calm", "--dt", "0.5",
                    "--out", out)
    assert result.exit_code == 0, result.output
    assert first_line(result.stdout).startswith(WARNED)
    assert "physics restricted: depth_field on" in first_line(result.stdout)
    saved = json.loads((out / "evaluation.json").read_text())
    physics = saved["physics"]
    assert physics["name"] == "restricted" and set(physics["terms"]) == EVERY_FIELD and physics["grounding"] is True
    assert physics["trained"]["name"] == "paper" and saved["vessel"] == "suezmax" and "navsim_version" in saved
    assert saved["code_commit"] == code_commit()
    assert saved["scenarios"]["calm"]["min_ukc_m"] > 0 and saved["scenarios"]["calm"]["physics"] == "restricted"

    paper = invoke(*EVALUATE, "--scenarios", "calm", "--dt", "0.5",
                   "--out", out, "--set", "physics=paper")
    assert paper.exit_code == 0, paper.output
    assert first_line(paper.stdout).startswith("WARNING: the paper physics, not the default (restricted).")
    row = next(line for line in paper.stdout.splitlines() if line.startswith("calm"))
    assert row.split()[-2] == "n/a"  # the min UKC column: not computed, said so (it printed "-")
    assert "computes no under-keel clearance" in paper.stdout
    saved = json.loads((out / "evaluation.json").read_text())
    assert saved["physics"]["name"] == "paper" and saved["physics"]["ukc_computed"] is False
    assert saved["scenarios"]["calm"]["min_ukc_m"] is None
    as_json = invoke(*EVALUATE, "--scenarios", "calm", "--dt", "0.5",
                     "--out", out, "--set", "physics=paper", "--json")
    assert json.loads(as_json.stdout)["calm"]["physics"] == "paper"  # stdout stays one JSON document
    assert tree(tmp_path) - before <= {"eval", *(f"eval/evaluation.{x}" for x in ("json", "csv", "npz"))}


def test_a_bad_physics_is_one_line():
    assert_one_line_error(invoke(*EVALUATE, "--set", "physics=deep"),
                          "physics = 'deep'", "paper", "restricted")
    assert_one_line_error(invoke(*EVALUATE, "--set", "dt=1"),
                          "only the physics can be changed here")


# ------------------------------------------------------------------ campaign
def _campaign(tmp_path: Path, *sets: str):
    grid = tmp_path / "grid.toml"
    grid.write_text(GRID)
    out = tmp_path / "c"
    args = ["campaign", "--pilot", "general-paper", "--channel", "straight", "--grid", grid, "--out", out, "--force"]
    for item in sets:
        args += ["--set", item]
    result = invoke(*args)
    assert result.exit_code == 0, result.output
    with (out / "runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    with (out / "conditions.csv").open() as fh:
        conditions = list(csv.DictReader(fh))
    return (result, rows, conditions, json.loads((out / "manifest.json").read_text()),
            (out / "report.md").read_text())


def test_a_campaign_in_the_papers_model_does_not_pass_the_ukc_criterion(tmp_path):
    result, rows, conditions, manifest, report = _campaign(tmp_path, "physics=paper")
    assert first_line(result.stdout).startswith("WARNING: the paper physics, not the default (restricted).")
    assert manifest["physics"]["name"] == "paper" and set(manifest["physics"]["terms"]) == EVERY_FIELD
    assert manifest["physics"]["grounding"] is False and manifest["physics"]["trained"]["name"] == "paper"
    assert {r["physics"] for r in rows} == {"paper"}
    assert {r["ukc_criterion"] for r in rows} == {"not assessed"} and {r["below_min_ukc"] for r in rows} == {"false"}
    assert {r["criteria_not_assessed"] for r in rows} == {"min_ukc_m"}
    # accepted is on the assessed criteria only (here all loose): never "the UKC criterion passed"
    assert all(r["accepted"] == "true" for r in rows if r["success"] == "true")
    assert conditions[0]["ukc_assessed_runs"] == "0" and conditions[0]["p_below_min_ukc"] == ""
    assert "- Physics: **paper**" in report and "`grounding` off" in report
    assert "**not assessed**: the physics computes no under-keel clearance" in report
    assert "on the assessed criteria (not assessed: under-keel clearance)" in report
    assert f"| {conditions[0]['condition']} | 2 | not assessed | not assessed | not assessed |" in report
    assert "UKC n/a" in result.stdout


def test_a_campaign_of_a_paper_trained_pilot_sails_the_default_and_says_so(tmp_path):
    result, rows, conditions, manifest, report = _campaign(tmp_path)
    assert first_line(result.stdout).startswith(WARNED)
    assert manifest["physics"]["name"] == "restricted" and manifest["physics"]["trained"]["name"] == "paper"
    assert {r["physics"] for r in rows} == {"restricted"} and {r["criteria_not_assessed"] for r in rows} == {""}
    assert {r["ukc_criterion"] for r in rows} <= {"met", "not met"}
    assert all(math.isfinite(float(r["min_ukc_m"])) for r in rows) and conditions[0]["ukc_assessed_runs"] == "2"
    assert "- Physics: **restricted**" in report and "was trained in the paper physics" in report
    assert manifest["code_commits"] == [code_commit()] and f"- Code: `{code_commit()}`." in report
    assert "| not assessed |" not in report and "**not assessed**" not in report
    assert "on the assessed criteria" not in report


# ------------------------------------------------------------------ bench generalization
def test_bench_generalization_names_its_physics(tmp_path, monkeypatch):
    import navsim.generalization as gen

    straight = load_channel("straight")  # one short channel, one calm condition: the physics is what is tested
    suite = gen.FrozenSuite((gen.SuiteChannel(straight, "trench", 0.0, math.inf, straight.min_width_m, 1.107),),
                            {"in_range": (Scenario("calm-20", "none", 0.0, 20.0, 0.0),)},
                            {"written_at_commit": "test"}, "0" * 64)
    monkeypatch.setattr(gen, "load_suite", lambda directory: suite)
    result = invoke("bench", "generalization", "--pilot", "general-paper", "--set", "physics=paper", "--transits",
                    tmp_path / "t.json")
    assert result.exit_code == 0, result.output
    assert first_line(result.stdout).startswith("WARNING: the paper physics, not the default (restricted).")
    transits = json.loads((tmp_path / "t.json").read_text())
    assert {t["physics"] for t in transits} == {"paper"} and len(transits) == 2
    rows = gen.summarize([gen.Transit(**t) for t in transits], 48.0)
    assert {r["physics"] for r in rows} == {"paper"}  # the --json rows


# ------------------------------------------------------------------ docs
@pytest.mark.parametrize("doc", ["README.md", "docs/study_your_channel.md", "docs/general_pilot.md",
                                 "docs/commands.md", "docs/campaigns.md", "docs/campaign_file.md"])
def test_a_restricted_water_recipe_names_every_switch(doc):
    """A paragraph that turns restricted-water terms on one by one names them all (or uses ``physics=``)."""
    text = (ROOT / doc).read_text(encoding="utf-8")
    for paragraph in text.split("\n\n"):
        flat = " ".join(paragraph.split())
        on = [k for k in PHYSICS_SETTINGS if f"{k}=true" in flat]
        if len(on) >= 2:
            missing = [k for k in PHYSICS_SETTINGS if f"{k}=" not in flat]
            assert not missing, f"{doc}: a recipe turns on {on} but omits {missing}: {flat[:100]}..."
