"""Channel definitions, scenario tables and their loaders: pure data and validation (no Taichi, no torch).

The public names below are imported lazily, so ``import channels.errors`` (done by every navsim module)
does not pull in numpy or shapely.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Channel": "channels.model",
    "Frame": "channels.tables",
    "TidalCurrentParams": "channels.tables",
    "Leg": "channels.geometry",
    "Bend": "channels.geometry",
    "MarginIndex": "channels.geometry",
    "load_channel": "channels.loader",
    "list_channels": "channels.loader",
    "to_geojson": "channels.geojson",
    "Scenario": "channels.scenarios",
    "all_scenarios": "channels.scenarios",
    "get_scenario": "channels.scenarios",
    "list_scenarios": "channels.scenarios",
    "load_scenario_file": "channels.scenarios",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'channels' has no attribute {name!r}")
