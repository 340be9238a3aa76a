"""Environmental scenarios: the paper's Tables 3 and 4, a calm control, and user TOML files.

Direction conventions (nautical degrees, clockwise from north, in [0, 360)):

- the current is given by the direction it sets **towards**; its speed ``current_speed_kn`` is the speed
  at the channel's tidal reference point (the main curve, ``[tidal_current] reference_station_m``),
  multiplied by ``current_scale``; the direction itself comes from the channel's flood/ebb pattern;
- the wind is given by the direction it blows **from** (``wind_from_deg``; 000 = a north wind).

Speeds are in knots. The built-in table is defined once, in :data:`_BUILTIN`.

A user scenario file holds one or several ``[[scenario]]`` tables with the fields of :class:`Scenario`
(``name``, ``tide``, ``current_speed_kn``, ``wind_speed_kn``, ``wind_from_deg`` required;
``current_scale`` defaults to 1.0, ``description`` and ``source`` to the file).
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from channels.errors import ScenarioError
from channels.files import finite_float, is_number, kind_hint, read_toml

TIDES = ("ebb", "flood", "none")


@dataclass(frozen=True)
class Scenario:
    """One environmental condition (uniform wind, tidal current pattern scaled to a reference speed).

    ``tide``: "ebb", "flood" or "none" (no current). ``current_speed_kn``: current speed in kn at the
    channel's reference point (main curve), before ``current_scale`` (dimensionless, e.g. a Monte Carlo
    factor). ``wind_speed_kn``: wind speed in kn; ``wind_from_deg``: nautical direction the wind blows
    *from*, deg. The current direction (*towards*) comes from the channel's tidal pattern.
    """

    name: str
    tide: str
    current_speed_kn: float
    wind_speed_kn: float
    wind_from_deg: float
    current_scale: float = 1.0
    description: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        label = f"scenario {self.name!r}"
        if not isinstance(self.name, str) or not self.name.strip():
            raise ScenarioError(f"scenario name: must be a non-empty string, got {self.name!r}")
        if self.tide not in TIDES:
            raise ScenarioError(f"{label}: tide: must be one of {', '.join(TIDES)}, got {self.tide!r}")
        for key in ("current_speed_kn", "wind_speed_kn", "current_scale"):
            value = getattr(self, key)
            if not ((number := finite_float(value)) is not None and number >= 0):
                raise ScenarioError(f"{label}: {key}: must be a finite number >= 0, got {value!r}")
        if not (_is_number(self.wind_from_deg) and 0.0 <= self.wind_from_deg < 360.0):
            raise ScenarioError(f"{label}: wind_from_deg: must be in [0, 360) deg, got {self.wind_from_deg!r}")
        for key in ("current_speed_kn", "wind_speed_kn", "current_scale", "wind_from_deg"):
            object.__setattr__(self, key, float(getattr(self, key)))
        if self.tide == "none" and self.current_speed_kn != 0:
            raise ScenarioError(f"{label}: current_speed_kn: must be 0 with tide 'none', got {self.current_speed_kn!r}")
        for key in ("description", "source"):
            if not isinstance(getattr(self, key), str):
                raise ScenarioError(f"{label}: {key}: must be a string, got {getattr(self, key)!r}")

    @property
    def effective_current_speed_kn(self) -> float:
        """Current speed at the reference point after scaling, kn."""
        return self.current_speed_kn * self.current_scale

    def to_dict(self) -> dict[str, Any]:
        """All fields as a plain dict (for JSON or TOML)."""
        return dataclasses.asdict(self)


_is_number = is_number


def _paper_tables() -> tuple[Scenario, ...]:
    """Paper Table 3 (E04-E10, F04-F10), Table 4 (wind changes from E08) and the calm control."""
    table3 = {
        # tide: (name prefix, wind speed kn, wind from deg, wording)
        "ebb": ("E", 20.0, 0.0, "N"),
        "flood": ("F", 20.0, 270.0, "W"),
    }
    scenarios = [
        Scenario(
            name=f"{prefix}{tenths:02d}",
            tide=tide,
            current_speed_kn=tenths / 10.0,
            wind_speed_kn=wind_kn,
            wind_from_deg=wind_from,
            description=f"{tide} current {tenths / 10.0:.1f} kn at the main curve, wind {wind_kn:.0f} kn from {word}",
            source="paper Table 3",
        )
        for tide, (prefix, wind_kn, wind_from, word) in table3.items()
        for tenths in range(4, 11)
    ]
    e08 = next(s for s in scenarios if s.name == "E08")
    table4 = [
        ("E08WM20-", {"wind_speed_kn": e08.wind_speed_kn * 0.8}, "wind magnitude reduced by 20 %"),
        ("E08WM20+", {"wind_speed_kn": e08.wind_speed_kn * 1.2}, "wind magnitude increased by 20 %"),
        ("E08WD250", {"wind_from_deg": 250.0}, "wind direction changed to 250 deg"),
        ("E08WD290", {"wind_from_deg": 290.0}, "wind direction changed to 290 deg"),
    ]
    for name, change, wording in table4:
        variant = dataclasses.replace(e08, name=name, source="paper Table 4", **change)
        scenarios.append(
            dataclasses.replace(
                variant,
                description=f"E08 with {wording}: wind {variant.wind_speed_kn:.0f} kn from "
                f"{variant.wind_from_deg:03.0f} deg",
            )
        )
    scenarios.append(
        Scenario(
            name="calm",
            tide="none",
            current_speed_kn=0.0,
            wind_speed_kn=0.0,
            wind_from_deg=0.0,
            description="no current, no wind",
            source="navsim control",
        )
    )
    return tuple(scenarios)


_BUILTIN: dict[str, Scenario] = {s.name: s for s in _paper_tables()}

_FIELDS = {f.name: f for f in dataclasses.fields(Scenario)}
_REQUIRED = [name for name, f in _FIELDS.items() if f.default is dataclasses.MISSING]


def all_scenarios(file: str | os.PathLike[str] | None = None) -> tuple[Scenario, ...]:
    """The built-in scenarios (table order), then those of ``file`` when given."""
    found = tuple(_BUILTIN.values())
    return found if file is None else found + load_scenario_file(file)


def list_scenarios(file: str | os.PathLike[str] | None = None) -> list[str]:
    """Names of :func:`all_scenarios`."""
    return [s.name for s in all_scenarios(file)]


def get_scenario(name_or_path: str | os.PathLike[str], *, file: str | os.PathLike[str] | None = None) -> Scenario:
    """A scenario by name (built-in, or from ``file``), or the single scenario of a ``.toml`` path.

    Raises :class:`ScenarioError` for an unknown name (listing the known ones) or a bad file.
    """
    text = os.fspath(name_or_path)
    if isinstance(name_or_path, os.PathLike) or text.endswith(".toml"):
        found = load_scenario_file(text)
        if len(found) != 1:
            raise ScenarioError(
                f"{text}: holds {len(found)} scenarios ({', '.join(s.name for s in found)}); "
                "pick one by name with the file as `file`"
            )
        return found[0]
    known = {s.name: s for s in all_scenarios(file)}
    if text not in known:
        raise ScenarioError(f"unknown scenario {text!r}; known scenarios: {', '.join(known)}")
    return known[text]


def load_scenario_file(path: str | os.PathLike[str]) -> tuple[Scenario, ...]:
    """The scenarios of a TOML file with one or several ``[[scenario]]`` tables."""
    path = Path(path)
    document = read_toml(path, ScenarioError, "scenario file")
    unknown_top = sorted(set(document) - {"scenario"})
    if unknown_top:
        raise ScenarioError(f"{path}: {unknown_top[0]}: unknown key (a scenario file holds [[scenario]] tables)"
                            f"{kind_hint(document, 'scenario file')}")
    tables = document.get("scenario")
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise ScenarioError(f"{path}: scenario: expected one or more [[scenario]] tables")
    scenarios = []
    for k, table in enumerate(tables):
        where = f"{path}: scenario[{k}]"
        unknown = sorted(set(table) - set(_FIELDS))
        if unknown:
            raise ScenarioError(f"{where}: {unknown[0]}: unknown key (allowed: {', '.join(_FIELDS)})")
        missing = [key for key in _REQUIRED if key not in table]
        if missing:
            raise ScenarioError(f"{where}: {missing[0]}: missing required key")
        values = dict(table)
        values.setdefault("source", str(path))
        try:
            scenario = Scenario(**values)
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
        if scenario.name in _BUILTIN:
            builtin_source = _BUILTIN[scenario.name].source
            raise ScenarioError(f"{where}: name: {scenario.name!r} is a built-in scenario ({builtin_source})")
        if any(s.name == scenario.name for s in scenarios):
            raise ScenarioError(f"{where}: name: {scenario.name!r} appears twice in the file")
        scenarios.append(scenario)
    return tuple(scenarios)
