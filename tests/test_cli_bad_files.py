"""Every command that reads a file turns a damaged file into one ``error: ...`` line naming it, exit code 2.

A file of random bytes (and a few other bad files) given to ``channels check``, ``channels show``,
``scenarios --file``, ``train --config``, ``campaign RUN --grid``, ``maneuver turning-circle --vessel`` and
``evaluate RUN`` (a garbled RUN/config.toml): no traceback, nothing trained or written.
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import cli

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN_EXAMPLE = ROOT / "channels" / "data" / "campaigns" / "campaign_example.toml"
RANDOM_BYTES = b"\x89PNG\r\n\x1a\n\xff\xfe\x00" + random.Random(14).randbytes(512)


def invoke(*args: object):
    return CliRunner().invoke(cli, [str(a) for a in args])


def assert_one_line_error(result, *fragments: str) -> str:
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert isinstance(result.exception, SystemExit), result.exception
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


def commands(tmp_path: Path, bad: Path) -> dict[str, list[object]]:
    """The commands that read ``bad`` (a file) as their input, with the file's name they must report."""
    run = tmp_path / "run"
    run.mkdir(exist_ok=True)
    (run / "config.toml").write_bytes(bad.read_bytes())
    return {
        "channels check": ["channels", "check", bad],
        "channels show": ["channels", "show", bad, "-o", tmp_path / "out.png"],
        "scenarios --file": ["scenarios", "--file", bad],
        "train --config": ["train", "--algo", "q-learning", "--config", bad, "--out", tmp_path / "trained"],
        "campaign --grid": ["campaign", tmp_path / "no-run", "--grid", bad],
        "maneuver --vessel": ["maneuver", "turning-circle", "--vessel", bad],
        "evaluate RUN": ["evaluate", run],
    }


NAMES = ["channels check", "channels show", "scenarios --file", "train --config", "campaign --grid",
         "maneuver --vessel", "evaluate RUN"]


@pytest.mark.parametrize("name", NAMES)
def test_random_bytes(tmp_path: Path, name: str) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_bytes(RANDOM_BYTES)
    args = commands(tmp_path, bad)[name]
    expected = "config.toml" if name == "evaluate RUN" else "bad.toml"
    assert_one_line_error(invoke(*args), expected, "not UTF-8")
    assert not (tmp_path / "trained").exists() and not (tmp_path / "out.png").exists()


@pytest.mark.parametrize("name", NAMES)
def test_utf16_and_wrong_types(tmp_path: Path, name: str) -> None:
    utf16 = tmp_path / "wide.toml"
    utf16.write_bytes('name = "x"\n'.encode("utf-16"))
    expected = "config.toml" if name == "evaluate RUN" else "wide.toml"
    assert_one_line_error(invoke(*commands(tmp_path, utf16)[name]), expected, "UTF-16")
    typed = tmp_path / "typed.toml"  # valid TOML, wrong types everywhere
    typed.write_text('name = [1, [2]]\nalgo = 3\n[run]\nsteps = "many"\n[grid]\ntide = {a = 1}\n'
                     '[particulars]\nbeam_m = true\n')
    expected = "config.toml" if name == "evaluate RUN" else "typed.toml"
    assert_one_line_error(invoke(*commands(tmp_path, typed)[name]), expected)
    assert not (tmp_path / "trained").exists()


def test_wrong_kind_and_directory(tmp_path: Path) -> None:
    line = assert_one_line_error(invoke("channels", "check", CAMPAIGN_EXAMPLE), "campaign_example.toml")
    assert "looks like a campaign file (navsim campaign --grid)" in line
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    assert_one_line_error(invoke("channels", "check", folder), "folder.toml", "is a directory")
    assert_one_line_error(invoke("maneuver", "turning-circle", "--vessel", folder), "folder.toml", "is a directory")
    assert_one_line_error(invoke("scenarios", "--file", tmp_path / "absent.toml"), "absent.toml", "no such")


def test_train_config_names_the_file_and_the_key(tmp_path: Path) -> None:
    config = tmp_path / "cfg.toml"
    config.write_text("[run]\nn_vessels = 1e400\n")
    assert_one_line_error(invoke("train", "--algo", "q-learning", "--config", config, "--out", tmp_path / "r"),
                          "cfg.toml", "'n_vessels'")
    config.write_text("[algo_config]\nlr = true\n")
    assert_one_line_error(invoke("train", "--algo", "q-learning", "--config", config, "--out", tmp_path / "r"),
                          "cfg.toml", "'lr'")
    assert not (tmp_path / "r").exists()
