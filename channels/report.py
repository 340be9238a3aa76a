"""Plain-text summaries of channels and scenarios (what ``navsim channels check`` and ``scenarios`` print)."""

from __future__ import annotations

import math
from collections.abc import Iterable

from channels.model import Channel
from channels.scenarios import Scenario
from channels.tables import DirectionSpec


def channel_report(channel: Channel) -> str:
    """Length, widths, depth, way-points, legs (heading, length) and bends (deflection, radius) as text."""
    lines = [
        f"{channel.name}: {channel.title}",
        f"  provenance: {channel.provenance}; source: {channel.source}",
        f"  length {channel.length_m:.1f} m, minimum width {channel.min_width_m:.1f} m, "
        f"minimum depth {channel.min_depth_m:g} m",
        f"  way-points: {channel.n_waypoints} every {channel.waypoint_spacing_m:g} m "
        f"({channel.n_segments} path segments, last {channel.segment_lengths_m[-1]:.1f} m)",
    ]
    if channel.frame is not None:
        frame = channel.frame
        lines.append(f"  frame: {frame.crs}, origin E {frame.origin_easting_m} m, N {frame.origin_northing_m} m")
    lines.append(f"  legs: {len(channel.legs)}")
    for leg in channel.legs:
        lines.append(
            f"    {leg.index + 1}: heading {leg.heading_deg:05.1f} deg, length {leg.length_m:.1f} m "
            f"(stations {leg.start_station_m:.1f}-{leg.end_station_m:.1f} m)"
        )
    lines.append(f"  bends: {len(channel.bends)}")
    for bend in channel.bends:
        side = "starboard" if bend.deflection_deg > 0 else "port"
        lines.append(
            f"    {bend.index + 1}: {abs(bend.deflection_deg):.1f} deg to {side}, radius {bend.radius_m:.1f} m, "
            f"arc {bend.arc_length_m:.1f} m (stations {bend.start_station_m:.1f}-{bend.end_station_m:.1f} m, "
            f"apex {bend.apex_station_m:.1f} m)"
        )
    if channel.tidal_current is not None:
        tidal = channel.tidal_current
        lines.append(
            f"  tidal pattern: reference station {tidal.reference_station_m:.1f} m, decay {tidal.decay_length_m:g} m, "
            f"min speed ratio {tidal.min_speed_ratio:g}"
        )
        lines.append(f"    flood towards {_direction_text(tidal.flood_towards_deg)}")
        lines.append(f"    ebb towards {_direction_text(tidal.ebb_towards_deg)}")
    if channel.current_grids is not None:
        g = channel.current_grids
        station = (g.reference_station_m if g.reference_station_m is not None
                   else channel.tidal_current.reference_station_m)
        files = ", ".join(f"{tide} {getattr(g, tide)}" for tide in ("ebb", "flood") if getattr(g, tide) is not None)
        lines.append(f"  model currents: {files}; scaled to the scenario's speed at station {station:.1f} m")
    return "\n".join(lines)


def _direction_text(spec: DirectionSpec) -> str:
    if isinstance(spec, (int, float)):
        return f"{spec:05.1f} deg"
    return ", ".join(f"{deg:05.1f} deg at {station:g} m" for station, deg in spec)


def scenario_table(scenarios: Iterable[Scenario]) -> str:
    """One line per scenario: name, tide, current (kn, x scale), wind (kn, from deg), source."""
    rows = [f"{'name':<10} {'tide':<6} {'current kn':>10} {'wind kn':>8} {'from deg':>8}  source"]
    for s in scenarios:
        current = f"{s.current_speed_kn:.1f}" + ("" if math.isclose(s.current_scale, 1.0) else f"x{s.current_scale:g}")
        rows.append(
            f"{s.name:<10} {s.tide:<6} {current:>10} {s.wind_speed_kn:>8.1f} {s.wind_from_deg:>8.0f}  {s.source}"
        )
    return "\n".join(rows)
