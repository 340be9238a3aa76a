"""The generalisation benchmark's runner and summary (issue 16, item 6; the frozen suite: test_benchmark_suite.py)."""

from __future__ import annotations

from dataclasses import asdict

import pytest

from algorithms.autopilot import Autopilot, AutopilotConfig
from channels.loader import load_channel
from channels.scenarios import Scenario
from navsim.benchmark_suite import IN_RANGE
from navsim.env.batch import LearnerEnvInfo
from navsim.generalization import SuiteChannel, Transit, mcnemar_exact_p, paired_safe, run_suite, summarize


def test_summary_rates_and_margin_rule():
    def t(ok, margin, suite="in_range", cmd=2.0):
        return Transit("p", suite, "c", "s", ok, not ok, margin, cmd, 30.0, 1000.0, 200.0)

    rows = summarize([t(True, 30.0), t(True, 10.0), t(False, -1.0), t(True, 50.0, "beyond_range", 4.0)], beam_m=40.0)
    first, second = rows
    assert (first["suite"], first["n_transits"]) == ("in_range", 3)
    assert first["success_rate"] == pytest.approx(2 / 3)
    assert first["safe_success_rate"] == pytest.approx(1 / 3)  # 10 m < 0.5 x 40 m
    assert first["median_min_margin_m"] == 10.0 and first["commands_per_min"] == 2.0
    assert (second["suite"], second["success_rate"], second["commands_per_min"]) == ("beyond_range", 1.0, 4.0)


def test_run_suite_sails_every_channel_and_condition():
    autopilot = Autopilot(LearnerEnvInfo(), AutopilotConfig(), 0)
    s_curve = load_channel("s-curve")
    channels = [SuiteChannel(s_curve, "built-in", 90.0, 1600.0, s_curve.min_width_m, 1.107)]
    suites = {"in_range": (Scenario("calm-a", "none", 0.0, 0.0, 0.0),), "beyond_range": (IN_RANGE[0],)}
    transits = run_suite("autopilot", lambda o: autopilot.act(o), channels, reset=autopilot.reset_state, dt=0.5,
                         suites=suites)
    assert [(t.suite, t.scenario) for t in transits] == [("in_range", "calm-a"), ("beyond_range", "in-E04")]
    assert {(t.channel_kind, t.depth_to_draft) for t in transits} == {("built-in", 1.107)}
    calm = transits[0]
    assert calm.reached_end and not calm.collided and calm.min_margin_m > 0


def test_evaluate_takes_any_channel_file(autopilot_run, tmp_path):
    import json

    from click.testing import CliRunner

    from cli.main import cli

    result = CliRunner().invoke(cli, ["evaluate", str(autopilot_run), "--channel", "s-curve", "--scenarios", "calm",
                                      "--dt", "0.5", "--json", "--out", str(tmp_path / "eval")])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout[result.stdout.index("{"):])
    assert report["calm"]["fraction_reached"] > 0.9
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe not a channel")
    failed = CliRunner().invoke(cli, ["evaluate", str(autopilot_run), "--channel", str(bad)])
    assert failed.exit_code == 2 and "bad.toml" in failed.output


def test_generalization_figure_bins_the_safe_success(tmp_path):
    from paper_figures.data_io import read_table
    from paper_figures.fig_generalization import plot_generalization

    def row(bend, width, ok, margin):  # a row as transit_rows writes it
        return asdict(Transit("p", "in_range", "c", "s", ok, not ok, margin, 1.0, bend, 1000.0, width))

    rows = [row(20.0, 200.0, True, 30.0), row(25.0, 200.0, True, 10.0), row(80.0, 250.0, False, -1.0)]
    png = plot_generalization(rows, 40.0, tmp_path / "gen.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = read_table(tmp_path / "gen.csv")
    bends = table.where("axis", "sharpest_bend_deg")
    assert list(bends["transits"]) == [2, 0, 0, 1]
    assert bends["safe_success_rate"][0] == 0.5 and bends["safe_success_rate"][3] == 0.0


def test_the_safe_rule_counts_the_ukc_only_where_it_is_computed():
    def t(ukc, pilot="p"):
        return Transit(pilot, "in_range", "c", "s", True, False, 30.0, 1.0, 30.0, 1000.0, 200.0, min_ukc_m=ukc)

    rows = summarize([t(1.2), t(0.3), t(float("nan"))], beam_m=40.0)
    assert rows[0]["safe_success_rate"] == pytest.approx(2 / 3)  # 0.3 m < the acceptance's 0.5 m
    assert rows[0]["ukc_criterion"] == "partly assessed"
    assert summarize([t(float("nan"))], 40.0)[0]["ukc_criterion"] == "not assessed"


def test_exact_mcnemar_against_hand_values():
    assert mcnemar_exact_p(0, 0) == 1.0
    assert mcnemar_exact_p(5, 0) == pytest.approx(2 / 32)  # 2 x (1/2)^5
    assert mcnemar_exact_p(1, 9) == pytest.approx(2 * (1 + 10) / 1024)
    assert mcnemar_exact_p(9, 1) == mcnemar_exact_p(1, 9) and mcnemar_exact_p(3, 3) == 1.0


def test_paired_comparison_counts_the_same_transits():
    def t(pilot, scenario, margin):
        return Transit(pilot, "in_range", "c", scenario, True, False, margin, 1.0, 30.0, 1000.0, 200.0)

    transits = [t("a", "s1", 30.0), t("a", "s2", 30.0), t("a", "s3", 5.0), t("a", "only-a", 30.0),
                t("b", "s1", 30.0), t("b", "s2", 5.0), t("b", "s3", 5.0)]
    (row,) = paired_safe(transits, beam_m=40.0)
    assert (row["n_paired"], row["both_safe"], row["a_only"], row["b_only"], row["neither"]) == (3, 1, 1, 0, 1)
    assert row["mcnemar_p"] == 1.0


def test_run_suite_measures_the_rudder_as_the_campaign_accepts_it():
    autopilot = Autopilot(LearnerEnvInfo(), AutopilotConfig(), 0)
    s_curve = load_channel("s-curve")
    channels = [SuiteChannel(s_curve, "built-in", 90.0, 1600.0, s_curve.min_width_m, 1.107)]
    (calm,) = run_suite("autopilot", lambda o: autopilot.act(o), channels, reset=autopilot.reset_state, dt=0.5,
                        suites={"in_range": (Scenario("calm-a", "none", 0.0, 0.0, 0.0),)})
    assert 0.0 < calm.mean_abs_rudder_deg <= calm.peak_abs_rudder_deg <= 35.0
    assert 0.0 <= calm.beyond_20_deg_s <= calm.duration_s and calm.duration_s > 1000.0
    assert calm.rudder_accepted == (calm.peak_abs_rudder_deg <= 20.0 and calm.mean_abs_rudder_deg <= 15.0
                                    and calm.commands_per_min <= 4.0)
    assert calm.min_ukc_m > 0.5
