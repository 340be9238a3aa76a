"""`navsim bench all`: its parts run and report what they measured (figures are never asserted: not a timed test)."""

from __future__ import annotations

from cli_helpers import assert_one_line_error
from click.testing import CliRunner

from algorithms.benchmarks import bench_campaign, machine_description
from cli.main import cli


def test_machine_description_names_the_machine():
    m = machine_description()
    assert m["cores"] >= 1 and m["cpu"] and m["torch"] and m["taichi"].count(".") == 2


def test_campaign_benchmark_sails_the_table3_example():
    result = bench_campaign(runs_per_case=1)
    assert result["transits"] == 14 and result["dt_s"] == 1.0
    assert result["transits_per_min_simulation"] > 0 and result["total_s"] >= result["simulation_s"]


def test_bench_all_refuses_a_campaign_without_runs():
    assert_one_line_error(CliRunner().invoke(cli, ["bench", "all", "--campaign-runs", "0"]), "--campaign-runs",
                          ">= 1")
