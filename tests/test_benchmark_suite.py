"""The frozen generalisation benchmark and the general pilot's validation set (issue 30, items 1 and 3): committed
files that no later change can move silently."""

from __future__ import annotations

import hashlib
import shutil

import numpy as np
import pytest

from navsim.benchmark_suite import (
    RECIPE_RULE,
    SUITE_DIR,
    VALIDATION_DIR,
    SuiteFileError,
    load_suite,
    sha256,
    write_suite,
)
from navsim.env.pool import PoolSettings
from navsim.vessels import load_vessel

#: the manifests' SHA-256 as committed (each manifest holds every file's digest): a suite changes only by
#: editing this test, in the open
FROZEN = {SUITE_DIR: "a2d6b511ad690aba1b09ac0aa1fb104016e9912f5483f7f04c46f67ae3a21b8d",
          VALIDATION_DIR: "ee230705968e23087c31464e94f2d45df1f5ced5a33cdb503879c297aa780173"}


@pytest.mark.parametrize("directory", [SUITE_DIR, VALIDATION_DIR], ids=["benchmark", "validation"])
def test_the_committed_suites_are_the_frozen_ones(directory):
    suite = load_suite(directory)  # every file checked against the manifest
    assert suite.digest == FROZEN[directory]
    listed = {c.channel.path.name for c in suite.channels} | {"suite.toml"}
    listed |= {c.channel.depth_spec.grid for c in suite.channels if c.channel.depth_spec.grid}
    assert {p.name for p in directory.iterdir()} == listed  # nothing in the directory the manifest does not name


def test_the_benchmark_holds_every_kind_of_channel_and_conditions_beyond_the_pool():
    suite = load_suite()
    kinds = [c.kind for c in suite.channels]
    assert kinds.count("trench") == 20 and kinds.count("quay") == kinds.count("pier") == 1
    assert [c.channel.name for c in suite.channels if c.kind == "built-in"] == ["porto-sudeste", "s-curve"]
    draft = load_vessel(suite.meta["vessel"]).draft_m
    trenches = [c for c in suite.channels if c.kind == "trench"]
    assert sorted({c.depth_to_draft for c in trenches}) == [1.1, 1.2, 1.3, 1.4, 1.5]
    for c in trenches:  # the channel's own depth field says what the manifest says
        spec = c.channel.depth_spec
        assert spec.dredged_depth_m == pytest.approx(c.depth_to_draft * draft, abs=0.06)
        assert 3.0 <= spec.bank_slope <= 7.0 and spec.outside_depth_m < spec.dredged_depth_m
    pool = PoolSettings()
    assert {s.current_speed_kn for s in suite.conditions["in_range"]} <= {0.4, 0.7, 1.0}  # paper Tables 3/4
    beyond = suite.conditions["beyond_range"]
    assert min(s.current_speed_kn for s in beyond) > pool.current_kn[1]
    assert min(s.wind_speed_kn for s in beyond) > pool.wind_kn[1]


def test_the_quay_and_the_pier_are_land_in_their_depth_grids():
    from navsim.fields.bathymetry import channel_depth_field

    suite = load_suite()
    land = {c.kind: int((channel_depth_field(c.channel).values[..., 0] <= 0).sum()) for c in suite.channels
            if c.kind in ("quay", "pier")}
    assert land["quay"] >= 600 and 40 <= land["pier"] <= 100  # 900 x 300 m and 600 x 40 m at 20 m nodes


def test_the_validation_set_is_disjoint_from_the_benchmark_and_states_its_rule():
    validation, benchmark = load_suite(VALIDATION_DIR), load_suite()
    assert len(validation.channels) == 32 and list(validation.conditions) == ["in_range"]
    assert not {c.channel.name for c in validation.channels} & {c.channel.name for c in benchmark.channels}
    assert validation.meta["generator_seed"] == PoolSettings().validation_seed != PoolSettings().pool_seed
    assert "highest safe-success rate" in validation.meta["selection_rule"]


def test_the_recipe_rule_is_the_one_committed_before_its_candidates_were_trained():
    # the rule that chooses the general pilot's rudder set (issue 30, item 4): it changes only by editing this test
    digest = hashlib.sha256(RECIPE_RULE.encode()).hexdigest()
    assert digest == "192726c304c09db60b19894a1a439ca4f8e9d0e9e62821db80529d5e6ceb3752"


def test_a_changed_or_missing_file_is_refused_by_name(tmp_path):
    copy = tmp_path / "suite"
    shutil.copytree(SUITE_DIR, copy)
    victim = copy / "gen-s900001-quay.npz"
    data = dict(np.load(victim))
    data["depth"] = data["depth"] + 0.5  # half a metre of dredging the benchmark never had
    np.savez_compressed(victim, **data)
    with pytest.raises(SuiteFileError, match="gen-s900001-quay.npz: changed since the suite was frozen"):
        load_suite(copy)
    victim.unlink()
    with pytest.raises(SuiteFileError, match="gen-s900001-quay.npz: missing"):
        load_suite(copy)


def test_the_writer_writes_once_into_a_new_directory(tmp_path):
    manifest = write_suite(tmp_path / "s", turning_radius_m=1796.1, commit="test", trench_count=2, built_ins=False)
    suite = load_suite(manifest.parent)
    assert [c.kind for c in suite.channels] == ["trench", "trench", "quay", "pier"]
    assert suite.digest == sha256(manifest)
    with pytest.raises(SuiteFileError, match="not empty"):
        write_suite(manifest.parent, turning_radius_m=1796.1)


def test_bench_generalization_sails_the_validation_set_when_asked(monkeypatch):
    import json

    from click.testing import CliRunner

    import navsim.generalization as gen
    from cli.main import cli

    asked = []

    def one_channel(directory):
        asked.append(directory)
        full = load_suite(directory)
        return gen.FrozenSuite(full.channels[:1], {"in_range": full.conditions["in_range"][:1]}, full.meta,
                               full.digest)

    monkeypatch.setattr(gen, "load_suite", one_channel)
    result = CliRunner().invoke(cli, ["bench", "generalization", "--suite", "validation", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert asked == [VALIDATION_DIR] and report["suite"]["name"] == "validation"
    assert report["suite"]["sha256"] == FROZEN[VALIDATION_DIR] and report["suite"]["generator_seed"] == 2
