"""The fields of named scenarios on one channel (or, for a mixed-channel batch, on several), packed into one
FieldSet so a batch can mix scenarios."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from channels.model import Channel
from channels.scenarios import Scenario
from navsim.errors import SimulationInputError
from navsim.fields.grid import KNOT_MPS, FieldGrid, FieldSet
from navsim.fields.tidal import synthetic_tidal_current, uniform_wind


@dataclass
class ScenarioFields:
    """A FieldSet with one current and one wind field per scenario; ``ids[name] = (current_id, wind_id)``."""

    fields: FieldSet
    scenarios: tuple[Scenario, ...]
    ids: dict[str, tuple[int, int]]

    def ids_for(self, names: list[str] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Current and wind field ids (int32 arrays) for a list of scenario names, one per vessel."""
        try:
            pairs = np.array([self.ids[str(n)] for n in names], dtype=np.int32).reshape(-1, 2)
        except KeyError as exc:
            raise SimulationInputError(
                f"scenario {exc.args[0]!r} is not in this field set; it holds {', '.join(self.ids)}"
            ) from None
        return pairs[:, 0], pairs[:, 1]


def current_field(channel: Channel, scenario: Scenario, unit_grids: dict | None = None) -> FieldGrid:
    """The scenario's current on the channel: the channel's synthetic tidal pattern, scaled (or calm).

    The pattern is linear in the reference speed, so with a ``unit_grids`` dict (one per channel, filled on
    use) each tide's pattern is computed once, at 1 kn, and scaled for every other speed.
    """
    speed = scenario.effective_current_speed_kn
    if scenario.tide == "none" or speed == 0.0:
        return FieldGrid.uniform(0.0, 0.0, name=f"{scenario.name}:current")
    if unit_grids is not None:
        if scenario.tide not in unit_grids:
            unit = Scenario(f"unit-{scenario.tide}", scenario.tide, 1.0, 0.0, 0.0)
            unit_grids[scenario.tide] = current_field(channel, unit)
        g = unit_grids[scenario.tide]
        return FieldGrid(g.x0, g.y0, g.dx, g.dy, g.values * speed, name=f"{scenario.name}:current")
    if channel.current_grids is not None and channel.current_grids.file_for(scenario.tide) is not None:
        unit = model_current_unit(channel, scenario.tide)
        return FieldGrid(unit.x0, unit.y0, unit.dx, unit.dy, unit.values * speed, name=f"{scenario.name}:current")
    tc = channel.tidal_current
    if tc is None:
        raise SimulationInputError(
            f"channel {channel.name!r} has no [tidal_current] section and no {scenario.tide} file in "
            f"[current_grids], so scenario {scenario.name!r} ({scenario.tide} {speed} kn) has no current pattern"
        )
    return synthetic_tidal_current(
        channel.centerline,
        tide=scenario.tide,
        reference_speed_kn=scenario.current_speed_kn,
        current_scale=scenario.current_scale,
        towards_deg=tc.flood_towards_deg,
        ebb_towards_deg=tc.ebb_towards_deg,
        reference_station_m=tc.reference_station_m,
        decay_length_m=tc.decay_length_m,
        min_speed_ratio=tc.min_speed_ratio,
        resolution_m=tc.grid_resolution_m,
        margin_m=tc.grid_margin_m,
        name=f"{scenario.name}:current",
    )


def current_grid_path(channel: Channel, tide: str) -> Path:
    """The ``[current_grids]`` file of ``tide``, relative paths resolved against the channel file."""
    name = channel.current_grids.file_for(tide) if channel.current_grids is not None else None
    if name is None:
        raise SimulationInputError(f"channel {channel.name!r} has no {tide} file in [current_grids]")
    path = Path(name)
    if not path.is_absolute() and channel.path is not None:
        path = Path(channel.path).parent / path
    return path


def reference_point(channel: Channel) -> tuple[float, float, float]:
    """(station m, x m, y m) of the point where a scenario's current speed applies to a ``[current_grids]`` file."""
    g = channel.current_grids
    station = g.reference_station_m if g is not None and g.reference_station_m is not None else (
        channel.tidal_current.reference_station_m)
    x = float(np.interp(station, channel.stations_m, channel.centerline[:, 0]))
    y = float(np.interp(station, channel.stations_m, channel.centerline[:, 1]))
    return float(station), x, y


@lru_cache(maxsize=64)
def model_current_unit(channel: Channel, tide: str) -> FieldGrid:
    """The channel's ``[current_grids]`` field of ``tide`` on its local frame, scaled to 1 kn at the reference
    point (reprojected through ``[frame]`` when the file is geographic; checked to cover the margins)."""
    from navsim.fields.geographic import load_channel_field

    g = channel.current_grids
    path = current_grid_path(channel, tide)
    loaded = load_channel_field(channel, path, variables=g.variables, coords=g.coords)
    station, x, y = reference_point(channel)
    speed = float(np.hypot(*loaded.grid.sample(np.array([x]), np.array([y]))[0]))
    if not speed > 1e-6:
        raise SimulationInputError(f"{path}: the current at the reference station ({station:g} m, x {x:.0f} m, "
                                   f"y {y:.0f} m) is {speed:g} m/s: it cannot be scaled to a scenario's speed; "
                                   "move current_grids.reference_station_m to where the current runs")
    grid = loaded.grid
    return FieldGrid(grid.x0, grid.y0, grid.dx, grid.dy, grid.values * (KNOT_MPS / speed),
                     name=f"{channel.name}:{tide} model current at 1 kn")


def build_scenario_fields(channel: Channel, scenarios: list[Scenario] | tuple[Scenario, ...]) -> ScenarioFields:
    """One current and one wind field per distinct scenario (order kept), packed together."""
    unique: dict[str, Scenario] = {}
    for s in scenarios:
        unique.setdefault(s.name, s)
    grids: list[FieldGrid] = []
    ids: dict[str, tuple[int, int]] = {}
    for s in unique.values():
        grids.append(current_field(channel, s))
        grids.append(uniform_wind(s.wind_speed_kn, s.wind_from_deg, name=f"{s.name}:wind"))
        ids[s.name] = (len(grids) - 2, len(grids) - 1)
    return ScenarioFields(FieldSet(grids), tuple(unique.values()), ids)


@dataclass
class ChannelScenarioFields:
    """The fields of a mixed-channel batch: one FieldSet holding the current of every (channel, scenario) pair
    in use and one wind field per scenario; ``ids[(channel_index, name)] = (current_id, wind_id)``. A calm
    scenario's uniform current is shared by all channels."""

    fields: FieldSet
    scenarios: tuple[Scenario, ...]
    ids: dict[tuple[int, str], tuple[int, int]]

    def ids_for(self, names: list[str] | np.ndarray, channels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Current and wind field ids (int32 arrays) per vessel, from its scenario name and channel index."""
        try:
            pairs = np.array([self.ids[(int(c), str(n))] for n, c in zip(names, channels, strict=True)],
                             dtype=np.int32).reshape(-1, 2)
        except KeyError as exc:
            raise SimulationInputError(f"no field for (channel, scenario) {exc.args[0]!r} in this field set") from None
        return pairs[:, 0], pairs[:, 1]


def build_channel_scenario_fields(channels: list[Channel] | tuple[Channel, ...],
                                  scenarios: list[Scenario] | tuple[Scenario, ...],
                                  pairs: list[tuple[int, str]]) -> ChannelScenarioFields:
    """Fields for the (channel index, scenario name) pairs in ``pairs`` (each built once, in order of first use),
    packed into one FieldSet: a current grid per channel and scenario, a wind field per scenario."""
    unique: dict[str, Scenario] = {}
    for s in scenarios:
        unique.setdefault(s.name, s)
    grids: list[FieldGrid] = []
    current_ids: dict[tuple[int | None, str], int] = {}
    unit_grids: dict[int, dict] = {}
    wind_ids: dict[str, int] = {}
    ids: dict[tuple[int, str], tuple[int, int]] = {}
    for c, name in pairs:
        key = (int(c), str(name))
        if key in ids:
            continue
        if name not in unique:
            raise SimulationInputError(f"scenario {name!r} is not among this batch's scenarios ({', '.join(unique)})")
        s = unique[name]
        calm = s.tide == "none" or s.effective_current_speed_kn == 0.0
        ckey = (None if calm else key[0], name)
        if ckey not in current_ids:
            grids.append(current_field(channels[key[0]], s, unit_grids.setdefault(key[0], {})))
            current_ids[ckey] = len(grids) - 1
        if name not in wind_ids:
            grids.append(uniform_wind(s.wind_speed_kn, s.wind_from_deg, name=f"{s.name}:wind"))
            wind_ids[name] = len(grids) - 1
        ids[key] = (current_ids[ckey], wind_ids[name])
    return ChannelScenarioFields(FieldSet(grids), tuple(unique.values()), ids)
