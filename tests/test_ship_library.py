"""The KCS entry, `navsim vessels new` (a ship from main particulars) and `navsim vessels validate`."""

from __future__ import annotations

import math

import pytest
from cli_helpers import assert_one_line_error
from click.testing import CliRunner

from cli.main import cli
from navsim.errors import VesselFileError
from navsim.maneuvers import turning_circle, zigzag
from navsim.physics.params import build_params, equilibrium_rps
from navsim.ship_validation import PUBLISHED, validate_ship
from navsim.vessels import load_vessel
from navsim.vessels.regression import (
    Particulars,
    estimate_vessel,
    estimate_vessel_toml,
    kijima_linear,
    particulars_of,
    zhou_added_masses,
)

KCS = load_vessel("kcs")
KVLCC2 = load_vessel("kvlcc2")


def run(*args: str):
    return CliRunner().invoke(cli, ["vessels", *map(str, args)])


def test_kcs_self_propulsion_point_matches_the_published_shaft_speed():
    # Yoshimura, Ueno & Tsukada (2008): 115.5 rpm at 24 kn; our R'_0, K_T and wake must balance there
    n = equilibrium_rps(build_params(KCS, math.inf), 24.0 * 0.514444)
    assert n * 60 == pytest.approx(115.5, rel=0.01)
    assert KCS.rps_60pct == pytest.approx(equilibrium_rps(build_params(KCS, 19.0), 4.0), rel=1e-4)


def test_kcs_maneuvers_against_the_marin_free_running_tests():
    """A wide band, as MMG with this set is known to turn less sharply and overshoot less than the model does:
    tactical diameter within 40 %, overshoots within a factor of 2."""
    efd = PUBLISHED["kcs"].values
    turn = turning_circle("kcs", speed_kn=24.0, rudder_deg=35.0)
    assert abs(turn.tactical_diameter_L / efd["tactical_diameter_L"] - 1) < 0.40
    assert turn.imo_pass
    for angle in (10, 20):
        z = zigzag("kcs", angle_deg=float(angle), speed_kn=24.0, dt=0.1)
        for k, value in ((1, z.overshoot1_deg), (2, z.overshoot2_deg)):
            published = efd[f"zigzag{angle}_overshoot{k}_deg"]
            assert 0.5 < value / published < 2.0, (angle, k, value, published)


def test_zhou_added_masses_reproduce_the_measured_kvlcc2_values():
    mx, my, jz = zhou_added_masses(320.0, 58.0, 20.8, 0.81, 312600.0)
    assert mx == pytest.approx(KVLCC2.mx, rel=0.06)
    assert my == pytest.approx(KVLCC2.my, rel=0.02)
    assert jz == pytest.approx(KVLCC2.jz, rel=0.03)


def test_kijima_linear_derivatives_by_hand():
    k, c = 2 * 20.8 / 320, 0.81 * 58 / 320
    m = 2 * 312600 / (320**2 * 20.8)
    out = kijima_linear(320.0, 58.0, 20.8, 0.81, 312600.0, 0.02)
    assert out == pytest.approx({"Yv": -(math.pi / 2 * k + 1.4 * c), "Yr": m + 0.02 - 1.5 * c, "Nv": -k,
                                 "Nr": -(0.54 * k - k * k)})


def test_estimated_file_carries_its_sources_and_loads():
    text = estimate_vessel_toml(particulars_of(KCS), name="kcs-est", parent="kvlcc2")
    for line in text.splitlines():
        if " = " in line and not line.startswith(("#", "name", "description", "water_density", "rps_60pct ")):
            assert "#" in line or line.split(" = ")[0] in {"mx", "my", "jz", "tP", "wP0", "xP", "k0", "k1", "k2",
                                                          "C1", "C2_pos", "C2_neg", "lateral_centroid_loa", "CDt",
                                                          "CDl_bow", "CDl_stern", "delta_B"}, line
    v = estimate_vessel(particulars_of(KCS), name="kcs-est", parent="kvlcc2")
    assert v.lpp_m == KCS.lpp_m and v.R0 == KVLCC2.R0 and v.Nvvr == KVLCC2.Nvvr
    ratio = kijima_linear(230, 32.2, 10.8, 0.651, 52030, v.mx)["Yv"] / kijima_linear(
        320, 58, 20.8, 0.81, 312600, zhou_added_masses(320, 58, 20.8, 0.81, 312600)[0])["Yv"]
    assert v.Yv == pytest.approx(KVLCC2.Yv * ratio, rel=1e-5)
    assert v.rps_60pct == pytest.approx(equilibrium_rps(build_params(v, 19.0), 4.0), rel=1e-4)
    kij = estimate_vessel(particulars_of(KCS), name="kcs-kij", parent="kvlcc2", method="kijima")
    assert kij.tR == pytest.approx(1 - (0.28 * 0.651 + 0.55)) and kij.Yv == pytest.approx(
        kijima_linear(230, 32.2, 10.8, 0.651, 52030, kij.mx)["Yv"])


@pytest.mark.parametrize(("target", "parent"), [
    ("kvlcc2", "kcs"),
    pytest.param("kcs", "kvlcc2", marks=pytest.mark.xfail(
        strict=True, reason="measured: the estimated KCS tactical diameter is 18 % below the measured-set model's")),
])
def test_a_ship_estimated_from_its_particulars_alone_turns_like_its_measured_model(tmp_path, target, parent):
    """The rule set before the runs: tactical diameter within 15 % of the measured-coefficient model and the
    zig-zag overshoots within a factor of 2, the other library ship as the parent (never the ship itself)."""
    path = tmp_path / f"{target}.toml"
    path.write_text(estimate_vessel_toml(particulars_of(load_vessel(target)), name=f"{target}-est", parent=parent))
    _, rows, _ = validate_ship(str(path), against=target)
    by = {r.quantity: r for r in rows}
    for q in ("zigzag10_overshoot1_deg", "zigzag10_overshoot2_deg", "zigzag20_overshoot1_deg",
              "zigzag20_overshoot2_deg"):
        assert 0.5 < by[q].simulated / by[q].reference < 2.0, q
    assert abs(by["tactical_diameter_L"].off_reference) < 0.15, by["tactical_diameter_L"]


def test_vessels_new_cli_writes_a_file_that_checks(tmp_path):
    out = tmp_path / "feeder.toml"
    made = run("new", "--name", "feeder", "--length-m", 140, "--beam-m", 22, "--draft-m", 8, "--block-coeff", 0.68,
               "--propeller-diameter-m", 5.2, "--out", out)
    assert made.exit_code == 0, made.output
    assert run("check", out).exit_code == 0
    v = load_vessel(out)
    assert (v.lpp_m, v.beam_m, v.draft_m, v.block_coefficient) == (140, 22, 8, 0.68)
    assert v.displacement_m3 == pytest.approx(0.68 * 140 * 22 * 8)
    assert v.R0 == KCS.R0  # C_b < 0.75: the container ship is the parent
    assert v.rudder_area_m2 == pytest.approx(140 * 8 / 100 * (1 + 25 * (22 / 140) ** 2))
    assert_one_line_error(run("new", "--name", "feeder", "--like", "kcs", "--out", out), "exists", "--force")
    assert run("new", "--name", "feeder", "--like", "kcs", "--out", out, "--force").exit_code == 0
    assert load_vessel(out).lpp_m == 230.0


@pytest.mark.parametrize(("args", "fragments"), [
    (["--length-m", 140], ["missing --beam-m, --draft-m, --block-coeff, --propeller-diameter-m"]),
    (["--like", "kcs", "--beam-m", -3], ["beam-m must be a positive number", "-3"]),
    (["--like", "kcs", "--block-coeff", 1.2], ["block-coeff must lie in [0.3, 0.95]"]),
    (["--like", "kcs", "--propeller-diameter-m", 11], ["propeller-diameter-m 11", "below the draft"]),
    (["--like", "kcs", "--parent", "no-such"], ["unknown vessel 'no-such'"]),
    (["--like", "kcs", "--channel-depth-m", 10], ["no water under the keel", "--channel-depth-m above"]),
    (["--like", "no-such"], ["unknown vessel 'no-such'"]),
])
def test_vessels_new_bad_input_gets_a_named_error(tmp_path, args, fragments):
    result = run("new", "--name", "x", "--out", tmp_path / "x.toml", *args)
    assert_one_line_error(result, *fragments)
    assert not (tmp_path / "x.toml").exists()


def test_bad_particulars_in_the_api():
    with pytest.raises(VesselFileError, match="draft < beam < length"):
        Particulars(100, 200, 5, 0.7, 3).check()
    with pytest.raises(VesselFileError, match="unknown method"):
        estimate_vessel_toml(particulars_of(KCS), name="x", method="guess")


def test_vessels_validate_cli():
    shown = run("validate", "kcs")
    assert shown.exit_code == 0, shown.output
    assert "| tactical_diameter_L | 3.5" in shown.stdout and "| 2.64 |" in shown.stdout and "MARIN" in shown.stdout
    from navsim.ship_validation import ManeuverRow, validation_table

    table = validation_table("suezmax", [ManeuverRow("advance_L", 3.0)], against=None, source="")
    assert "| advance_L | 3.00 | - | - |" in table and "no model tests on record" in table
    assert_one_line_error(run("validate", "kcs", "--published", "titanic"), "no published maneuvers for 'titanic'")
