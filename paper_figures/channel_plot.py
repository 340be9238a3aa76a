"""Channel map (paper Figs. 5, 9, 11): margins, centerline, way-points, partitions, current and wind.

Axes are the channel's local frame in metres (x east, y north), north up, equal aspect. Optional
overlays: current vectors from a sampler (m/s, with a key) and a wind arrow. :func:`channel_figure` given a
scenario draws that scenario's fields as the simulator builds them (:mod:`navsim.fields.scenario`: the
channel's SYNTHETIC flood/ebb pattern and a uniform wind). Figures are built without pyplot, so they render
with the Agg canvas whatever the session's backend; :func:`channel_figure` uses the project style.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import matplotlib
import numpy as np
import shapely
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as PolygonPatch
from matplotlib.transforms import offset_copy

from channels.model import Channel
from channels.scenarios import Scenario
from navsim.fields.grid import KNOT_MPS
from paper_figures.style import STYLE

#: (x (N,), y (N,)) in m -> (N, 2) current velocity (east, north) in m/s.
CurrentSampler = Callable[[np.ndarray, np.ndarray], np.ndarray]

#: Spacing of the current arrows, m (nodes on multiples of it), and how far around the channel they reach.
CURRENT_SPACING_M = 600.0
CURRENT_BAND_SPACINGS = 1.5
#: The longest current arrow is this fraction of the arrow spacing.
_LONGEST_ARROW = 0.85
#: Candidate speeds (m/s) for the quiver key: the largest not above the peak is drawn.
_KEY_SPEEDS_MPS = (0.02, 0.05, 0.1, 0.2, 0.25, 0.3, 0.4, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
#: What the current of :func:`scenario_overlays` is, for the title.
SYNTHETIC_CURRENT_LABEL = "SYNTHETIC pattern, not a hydrodynamic model"

_PARTITION_COLOURS = ("#cfe3f3", "#f3e6cf")
_MAX_WAYPOINT_LABELS = 30
_WIND_COLOUR = "tab:olive"
_CURRENT_COLOUR = "tab:blue"


def _shade(ax: Axes, geometry, colour: str) -> None:
    polygons = getattr(geometry, "geoms", [geometry])
    for polygon in polygons:
        if polygon.geom_type == "Polygon" and not polygon.is_empty:
            outline = np.asarray(polygon.exterior.coords)
            ax.add_patch(PolygonPatch(outline, closed=True, facecolor=colour, edgecolor="none"))


def scenario_title(scenario: Scenario, current_label: str | None = None) -> str:
    """One line: the scenario's current at the channel's reference station (Porto Sudeste: the main curve), with
    ``current_label`` (synthetic or model), and its wind."""
    if scenario.tide == "none" or scenario.effective_current_speed_kn == 0.0:
        current = "no current"
    else:
        current = f"{scenario.tide} current {scenario.effective_current_speed_kn:.1f} kn at the reference station"
        if current_label:
            current += f" ({current_label})"
    wind = (f"wind {scenario.wind_speed_kn:.0f} kn from {scenario.wind_from_deg:03.0f} deg"
            if scenario.wind_speed_kn > 0 else "no wind")
    return f"{scenario.name}: {current}; {wind}"


def plot_channel(
    ax: Axes,
    channel: Channel,
    *,
    scenario: Scenario | None = None,
    current_sampler: CurrentSampler | None = None,
    wind_vector: tuple[float, float] | None = None,
    current_label: str | None = None,
    current_spacing_m: float = CURRENT_SPACING_M,
) -> Axes:
    """Draw ``channel`` on ``ax`` and return it.

    Partitions (one per path segment, split across the channel at each way-point) are shaded in
    alternating colours; path segments are dashed, way-points numbered. ``current_sampler`` adds current
    vectors (m/s, to scale, with a key) every ``current_spacing_m`` (m) in and around the channel;
    ``wind_vector`` (east, north), m/s, the direction the air moves *towards*, adds a wind arrow (labelled
    with where it comes *from*); ``scenario`` adds a title line, ``current_label`` says what the current is.
    """
    for index, part in enumerate(channel.partition_polygons()):
        _shade(ax, part, _PARTITION_COLOURS[index % 2])
    ax.plot(*channel.left_margin.T, color="tab:red", lw=1.2, label="left (port) margin")
    ax.plot(*channel.right_margin.T, color="tab:green", lw=1.2, label="right (starboard) margin")
    ax.plot(*channel.centerline.T, color="0.4", lw=0.8, ls=":", label="centerline")
    ax.plot(*channel.waypoints.T, color="k", lw=0.9, ls="--", marker="o", ms=3, label="path segments / way-points")
    step = max(1, int(np.ceil(channel.n_waypoints / _MAX_WAYPOINT_LABELS)))
    for index in range(0, channel.n_waypoints, step):
        x, y = channel.waypoints[index]
        ax.annotate(f"{index}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)

    x_min, y_min, x_max, y_max = channel.polygon.bounds
    pad = 0.06 * max(x_max - x_min, y_max - y_min)
    if current_sampler is not None:
        pad = max(pad, CURRENT_BAND_SPACINGS * current_spacing_m)
        _draw_current(ax, channel, current_sampler, current_spacing_m)
    ax.set_xlim(x_min - pad, x_max + pad)
    ax.set_ylim(y_min - pad, y_max + pad)
    ax.set_aspect("equal", adjustable="box")
    if wind_vector is not None:
        _draw_wind(ax, wind_vector)
    _draw_north(ax)
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    title = f"{channel.title}\n{channel.n_segments} path segments of {channel.waypoint_spacing_m:g} m"
    if scenario is not None:
        title += "\n" + scenario_title(scenario, current_label)
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
    return ax


def current_arrow_points(channel: Channel, spacing_m: float = CURRENT_SPACING_M) -> tuple[np.ndarray, np.ndarray]:
    """Arrow positions (x, y), m: nodes on multiples of ``spacing_m`` within 1.5 spacings of the channel."""
    if not (math.isfinite(spacing_m) and spacing_m > 0):
        raise ValueError(f"current spacing must be a finite number of metres > 0, got {spacing_m!r}")
    band = CURRENT_BAND_SPACINGS * spacing_m
    x_min, y_min, x_max, y_max = channel.polygon.bounds
    gx = spacing_m * np.arange(math.floor((x_min - band) / spacing_m), math.ceil((x_max + band) / spacing_m) + 1)
    gy = spacing_m * np.arange(math.floor((y_min - band) / spacing_m), math.ceil((y_max + band) / spacing_m) + 1)
    xs, ys = (a.ravel() for a in np.meshgrid(gx, gy))
    keep = shapely.contains_xy(channel.polygon.buffer(band), xs, ys)
    return xs[keep], ys[keep]


def _key_speed(peak_mps: float) -> float:
    """A round speed (m/s) for the quiver key: the largest candidate not above the peak."""
    fitting = [s for s in _KEY_SPEEDS_MPS if s <= peak_mps]
    return fitting[-1] if fitting else peak_mps


def _draw_current(ax: Axes, channel: Channel, sampler: CurrentSampler, spacing_m: float) -> None:
    """Current vectors to scale (the longest 0.85 spacings long) and a key in m/s (and kn)."""
    xs, ys = current_arrow_points(channel, spacing_m)
    values = np.asarray(sampler(xs, ys), dtype=np.float64)
    if values.shape != (len(xs), 2):
        raise ValueError(f"current_sampler must return an (N, 2) array for N = {len(xs)} points, got {values.shape}")
    peak = float(np.max(np.hypot(values[:, 0], values[:, 1]), initial=0.0))
    if peak == 0.0:
        ax.text(0.97, 0.30, "no current", transform=ax.transAxes, ha="right", va="center", fontsize=8,
                color=_CURRENT_COLOUR)
        return
    quiver = ax.quiver(xs, ys, values[:, 0], values[:, 1], color=_CURRENT_COLOUR, angles="xy", scale_units="xy",
                       scale=peak / (_LONGEST_ARROW * spacing_m), width=0.0025, zorder=3)
    key = _key_speed(peak)
    ax.quiverkey(quiver, 0.97, 0.30, key, f"current {key:g} m/s ({key / KNOT_MPS:.2f} kn)", labelpos="W",
                 coordinates="axes", color=_CURRENT_COLOUR, fontproperties={"size": 8})


def _draw_wind(ax: Axes, wind_vector: tuple[float, float]) -> None:
    """A wind arrow (pointing where the air goes) near the lower-right corner, labelled with where it comes from."""
    east, north = float(wind_vector[0]), float(wind_vector[1])
    speed = float(np.hypot(east, north))
    centre = (0.90, 0.16)
    label = offset_copy(ax.transAxes, fig=ax.figure, y=-30.0, units="points")
    box = {"facecolor": "white", "alpha": 0.8, "edgecolor": "none"}
    if speed == 0.0:
        text = "no wind"
    else:
        from_deg = round(math.degrees(math.atan2(-east, -north))) % 360  # -0 deg is 000, not 360
        text = f"wind from {from_deg:03d} deg\n{speed / KNOT_MPS:.0f} kn ({speed:.1f} m/s)"
    ax.text(*centre, text, transform=label, ha="center", va="top", fontsize=8, color=_WIND_COLOUR, bbox=box)
    if speed == 0.0:
        return
    ux, uy = east / speed, north / speed
    half_pt = 22.0
    head = offset_copy(ax.transAxes, fig=ax.figure, x=ux * half_pt, y=uy * half_pt, units="points")
    tail = offset_copy(ax.transAxes, fig=ax.figure, x=-ux * half_pt, y=-uy * half_pt, units="points")
    ax.annotate("", xy=centre, xycoords=head, xytext=centre, textcoords=tail,
                arrowprops={"arrowstyle": "-|>", "color": _WIND_COLOUR, "lw": 2.5, "mutation_scale": 18})


def _draw_north(ax: Axes) -> None:
    """A north arrow in the lower-right corner (the y axis points north)."""
    base = (0.975, 0.05)
    tip = offset_copy(ax.transAxes, fig=ax.figure, y=26.0, units="points")
    ax.annotate("N", xy=base, xycoords=tip, xytext=base, textcoords=ax.transAxes, ha="center", va="top",
                fontsize=8, arrowprops={"arrowstyle": "-|>", "color": "0.2", "lw": 1.2})


def scenario_overlays(channel: Channel, scenario: Scenario) -> tuple[CurrentSampler, tuple[float, float]]:
    """The scenario's current sampler and wind vector (east, north), m/s, as the simulator builds them.

    Raises a NavsimError where the channel has no tidal pattern and the scenario has a current.
    """
    from navsim.fields.scenario import build_scenario_fields

    fields = build_scenario_fields(channel, [scenario])
    current_id, wind_id = fields.ids[scenario.name]

    def sampler(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        return fields.fields.sample_numpy(np.full(x.shape, current_id), x, y)[0]

    centre = channel.polygon.centroid
    wind = fields.fields.sample_numpy(np.array([wind_id]), np.array([centre.x]), np.array([centre.y]))[0][0]
    return sampler, (float(wind[0]), float(wind[1]))


def channel_figure(
    channel: Channel,
    *,
    scenario: Scenario | None = None,
    current_sampler: CurrentSampler | None = None,
    wind_vector: tuple[float, float] | None = None,
    current_label: str | None = None,
    current_spacing_m: float = CURRENT_SPACING_M,
) -> Figure:
    """A new figure (not registered with pyplot, any backend) with :func:`plot_channel` on one axes.

    With a ``scenario`` and neither ``current_sampler`` nor ``wind_vector``, both come from
    :func:`scenario_overlays` (the synthetic current, labelled so in the title).
    """
    if scenario is not None and current_sampler is None and wind_vector is None:
        current_sampler, wind_vector = scenario_overlays(channel, scenario)
        model = channel.current_grids.file_for(scenario.tide) if channel.current_grids is not None else None
        current_label = current_label or (f"model current {model}, scaled" if model else SYNTHETIC_CURRENT_LABEL)
    x_min, y_min, x_max, y_max = channel.polygon.bounds
    ratio = (y_max - y_min + 1.0) / (x_max - x_min + 1.0)
    width = 12.0 if ratio < 1.0 else 8.5
    height = float(np.clip(width * ratio + 1.8, 4.5, 11.0))
    with matplotlib.rc_context(STYLE):
        figure = Figure(figsize=(width, height), dpi=100)
        ax = figure.add_subplot()
        plot_channel(ax, channel, scenario=scenario, current_sampler=current_sampler, wind_vector=wind_vector,
                     current_label=current_label, current_spacing_m=current_spacing_m)
        figure.tight_layout()
    return figure
