"""`navsim vessels list|show|check`: the ship library's commands and their one-line errors."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error
from click.testing import CliRunner

from cli.main import cli

SUEZMAX = Path(__file__).resolve().parents[1] / "navsim" / "vessels" / "suezmax.toml"


def run(*args: str):
    return CliRunner().invoke(cli, ["vessels", *map(str, args)])




def test_list_show_and_check_the_built_in_ships():
    listing = run("list")
    assert listing.exit_code == 0 and {line.split()[0] for line in listing.stdout.splitlines()} >= {"kvlcc2", "suezmax"}
    shown = run("show", "kvlcc2")
    assert shown.exit_code == 0
    for section in ("particulars", "added_mass", "hull", "propeller", "rudder", "wind", "engine"):
        assert f"  [{section}]" in shown.stdout
    assert "    Yv = -0.315" in shown.stdout and "Lpp 320 m" in shown.stdout and "findings: none" in shown.stdout
    for name in ("kvlcc2", "suezmax", SUEZMAX):
        checked = run("check", name)
        assert checked.exit_code == 0 and ": ok (" in checked.stdout, checked.output
    assert_one_line_error(run("show", "no-such-ship"), "unknown vessel 'no-such-ship'", "kvlcc2", "suezmax")


@pytest.mark.parametrize(("edit", "fragments"), [
    (lambda t: t.replace("beam_m = ", "beam_m = -", 1), ["[particulars] beam_m must be > 0"]),
    (lambda t: re.sub(r"\nYv = [^\n]*", '\nYv = "big"', t, count=1), ["[hull] Yv must be a finite number", "'big'"]),
    (lambda t: re.sub(r"\nNr = [^\n]*", "", t, count=1), ["missing key(s) ['Nr']"]),
    (lambda t: t.replace("[hull]", "[hull]\nYq = 1.0", 1), ["[hull] unknown key 'Yq'"]),
    (lambda t: t.replace("[rudder]", "[rudder]\nR0 = 0.02", 1), ["R0 is given twice"]),
    (lambda t: t.replace("[wind]", "[wind_tables]", 1), ["unknown key(s) ['wind_tables']"]),
    (lambda t: re.sub(r"\nblock_coefficient = [0-9.]+", "\nblock_coefficient = 0.60", t, count=1),
     ["block_coefficient 0.6 differs from displacement_m3 / (lpp_m beam_m draft_m)"]),
])
def test_check_names_the_bad_field(tmp_path, edit, fragments):
    bad = tmp_path / "ship.toml"
    bad.write_text(edit(SUEZMAX.read_text(encoding="utf-8")), encoding="utf-8")
    assert_one_line_error(run("check", bad), str(bad), *fragments)


def test_check_of_a_file_that_is_not_toml(tmp_path):
    bad = tmp_path / "ship.toml"
    bad.write_text("name = [unclosed", encoding="utf-8")
    assert_one_line_error(run("check", bad), str(bad))
    assert_one_line_error(run("check", tmp_path / "missing.toml"), "missing.toml")
