"""The error family of navsim.

It lives in ``channels`` (the leftmost package, which imports nothing else of navsim) so that every
package can raise and catch the same base class. ``navsim.errors`` re-exports it.
"""

from __future__ import annotations


class NavsimError(Exception):
    """Base of every error navsim raises on bad input. The CLI prints it as one line and exits 2."""


class ChannelFileError(NavsimError):
    """A channel file is missing, malformed or geometrically invalid (names file, field and problem)."""


class ScenarioError(NavsimError):
    """An unknown scenario name or a malformed scenario file."""
