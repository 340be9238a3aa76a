"""Errors raised by the simulator. All derive from :class:`NavsimError`."""

from __future__ import annotations

from channels.errors import ChannelFileError, NavsimError, ScenarioError

__all__ = ["NavsimError", "ChannelFileError", "ScenarioError", "SimulationInputError", "RuntimeConfigError",
           "VesselFileError"]


class SimulationInputError(NavsimError, ValueError):
    """Bad input at the simulator's Python boundary (shape, dtype, range, unknown field id, dt <= 0)."""


class RuntimeConfigError(NavsimError):
    """Taichi was asked to initialise twice with different settings, or an unavailable arch was requested."""


class VesselFileError(NavsimError):
    """An unknown vessel name, or a vessel TOML file that is missing, malformed or out of range."""
