"""The fields of named scenarios on one channel (or, for a mixed-channel batch, on several), packed into one
FieldSet so a batch can mix scenarios."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from channels.model import Channel
from channels.scenarios import Scenario
from navsim.errors import SimulationInputError
from navsim.fields.grid import FieldGrid, FieldSet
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
    tc = channel.tidal_current
    if tc is None:
        raise SimulationInputError(
            f"channel {channel.name!r} has no [tidal_current] section, so scenario {scenario.name!r} "
            f"({scenario.tide} {speed} kn) has no current pattern; add one or load an external grid"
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
