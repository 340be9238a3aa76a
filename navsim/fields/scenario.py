"""The fields of named scenarios on one channel, packed into one FieldSet so a batch can mix scenarios."""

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


def current_field(channel: Channel, scenario: Scenario) -> FieldGrid:
    """The scenario's current on the channel: the channel's synthetic tidal pattern, scaled (or calm)."""
    speed = scenario.effective_current_speed_kn
    if scenario.tide == "none" or speed == 0.0:
        return FieldGrid.uniform(0.0, 0.0, name=f"{scenario.name}:current")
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
