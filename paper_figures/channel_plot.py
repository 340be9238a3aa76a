"""Channel map (paper Figs. 5, 9, 11): margins, centerline, way-points, path-segment partitions.

Axes are the channel's local frame in metres (x east, y north), north up, equal aspect. Optional
overlays: current vectors from a sampler and a wind arrow. Figures are built without pyplot, so they
render with the Agg canvas whatever the session's backend; :func:`channel_figure` uses the project style.
"""

from __future__ import annotations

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
from paper_figures.style import STYLE

#: (x (N,), y (N,)) in m -> (N, 2) current velocity (east, north) in m/s.
CurrentSampler = Callable[[np.ndarray, np.ndarray], np.ndarray]

_PARTITION_COLOURS = ("#cfe3f3", "#f3e6cf")
_MAX_WAYPOINT_LABELS = 30
_CURRENT_ARROWS_ALONG = 28


def _shade(ax: Axes, geometry, colour: str) -> None:
    polygons = getattr(geometry, "geoms", [geometry])
    for polygon in polygons:
        if polygon.geom_type == "Polygon" and not polygon.is_empty:
            outline = np.asarray(polygon.exterior.coords)
            ax.add_patch(PolygonPatch(outline, closed=True, facecolor=colour, edgecolor="none"))


def plot_channel(
    ax: Axes,
    channel: Channel,
    *,
    scenario: Scenario | None = None,
    current_sampler: CurrentSampler | None = None,
    wind_vector: tuple[float, float] | None = None,
) -> Axes:
    """Draw ``channel`` on ``ax`` and return it.

    Partitions (one per path segment, split across the channel at each way-point) are shaded in
    alternating colours; path segments are dashed, way-points numbered. ``current_sampler`` adds current
    vectors (m/s) on a grid inside and around the channel; ``wind_vector`` (east, north), m/s, the
    direction the air moves *towards*, adds a wind arrow; ``scenario`` labels the plot.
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

    if current_sampler is not None:
        _draw_current(ax, channel, current_sampler)
    if wind_vector is not None:
        _draw_wind(ax, wind_vector)
    if scenario is not None:
        ax.text(
            0.99,
            0.01,
            f"{scenario.name}: {scenario.tide} {scenario.effective_current_speed_kn:.1f} kn, "
            f"wind {scenario.wind_speed_kn:.0f} kn from {scenario.wind_from_deg:03.0f} deg",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=8,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.7"},
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_title(f"{channel.title}\n{channel.n_segments} path segments of {channel.waypoint_spacing_m:g} m")
    ax.legend(loc="upper left", fontsize=7)
    return ax


def _draw_current(ax: Axes, channel: Channel, sampler: CurrentSampler) -> None:
    x_min, y_min, x_max, y_max = channel.polygon.bounds
    spacing = max(x_max - x_min, y_max - y_min) / _CURRENT_ARROWS_ALONG
    gx, gy = np.meshgrid(np.arange(x_min, x_max + spacing, spacing), np.arange(y_min, y_max + spacing, spacing))
    near = channel.polygon.buffer(spacing)
    keep = shapely.contains_xy(near, gx.ravel(), gy.ravel())
    xs, ys = gx.ravel()[keep], gy.ravel()[keep]
    values = np.asarray(sampler(xs, ys), dtype=np.float64)
    if values.shape != (len(xs), 2):
        raise ValueError(f"current_sampler must return an (N, 2) array for N = {len(xs)} points, got {values.shape}")
    quiver = ax.quiver(xs, ys, values[:, 0], values[:, 1], color="tab:blue", width=0.002, zorder=3)
    ax.quiverkey(quiver, 0.80, 0.96, 0.5, "current 0.5 m/s", coordinates="axes", fontproperties={"size": 7})


def _draw_wind(ax: Axes, wind_vector: tuple[float, float]) -> None:
    """A wind arrow (pointing where the air goes) centred near the lower-right corner, with its speed."""
    east, north = float(wind_vector[0]), float(wind_vector[1])
    speed = float(np.hypot(east, north))
    centre = (0.92, 0.18)
    label = offset_copy(ax.transAxes, fig=ax.figure, y=-32.0, units="points")
    box = {"facecolor": "white", "alpha": 0.8, "edgecolor": "none"}
    ax.text(
        *centre,
        f"wind {speed:.1f} m/s",
        transform=label,
        ha="center",
        va="top",
        fontsize=8,
        color="tab:olive",
        bbox=box,
    )
    if speed == 0.0:
        return
    ux, uy = east / speed, north / speed
    half_pt = 22.0
    head = offset_copy(ax.transAxes, fig=ax.figure, x=ux * half_pt, y=uy * half_pt, units="points")
    tail = offset_copy(ax.transAxes, fig=ax.figure, x=-ux * half_pt, y=-uy * half_pt, units="points")
    ax.annotate(
        "",
        xy=centre,
        xycoords=head,
        xytext=centre,
        textcoords=tail,
        arrowprops={"arrowstyle": "-|>", "color": "tab:olive", "lw": 2},
    )


def channel_figure(
    channel: Channel,
    *,
    scenario: Scenario | None = None,
    current_sampler: CurrentSampler | None = None,
    wind_vector: tuple[float, float] | None = None,
) -> Figure:
    """A new figure (not registered with pyplot, any backend) with :func:`plot_channel` on one axes."""
    with matplotlib.rc_context(STYLE):
        figure = Figure(figsize=(10, 8), dpi=100)
        ax = figure.add_subplot()
        plot_channel(ax, channel, scenario=scenario, current_sampler=current_sampler, wind_vector=wind_vector)
        figure.tight_layout()
    return figure
