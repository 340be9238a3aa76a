"""The error family of navsim.

It lives in ``channels`` (the leftmost package, which imports nothing else of navsim) so that every
package can raise and catch the same base class. ``navsim.errors`` re-exports it.
"""

from __future__ import annotations


class NavsimError(Exception):
    """Base of every error navsim raises on bad input. The CLI prints it as one line and exits 2."""

    def __str__(self) -> str:
        # one line, whatever a file put into the message (a key or value with a line break in it)
        text = super().__str__()
        return text.replace("\r", "\\r").replace("\n", "\\n") if ("\n" in text or "\r" in text) else text


class ChannelFileError(NavsimError):
    """A channel file is missing, malformed or geometrically invalid (names file, field and problem)."""


class ScenarioError(NavsimError):
    """An unknown scenario name or a malformed scenario file."""
