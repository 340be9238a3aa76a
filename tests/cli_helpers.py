"""What the CLI tests share: the check that a command failed with one clear line."""

from __future__ import annotations


def assert_one_line_error(result, *fragments: str) -> str:
    """``result`` (a click ``CliRunner`` result) exited 2 with exactly one ``error: ...`` line on stderr, no
    traceback, and every fragment in that line; returns the line."""
    assert result.exit_code == 2, (result.exit_code, result.output)
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and "Traceback" not in result.stderr, result.stderr
    for fragment in fragments:
        assert fragment in errors[0], errors[0]
    return errors[0]
