"""The problem figures: channel partitions (Fig. 5), the rate-of-turn reward term (Fig. 6), the channel
(Fig. 9) and the flood and ebb currents with the wind (Fig. 11).

The channel figures save the channel's geometry (centerline, margins, way-point spacing) in their NPZ and
draw a :class:`~channels.model.Channel` rebuilt from it with :func:`paper_figures.channel_plot.plot_channel`;
currents are the simulator's fields sampled at the arrow points and saved, then looked up when drawn.
"""

from __future__ import annotations

import math

import numpy as np

from channels.model import Channel
from navsim.fields.grid import KNOT_MPS
from paper_figures.channel_plot import SYNTHETIC_CURRENT_LABEL, current_arrow_points, plot_channel, scenario_overlays
from paper_figures.context import FigureContext, FigureOutput
from paper_figures.data_io import pack_ragged, read_npz, read_table, unpack_ragged
from paper_figures.fig_training import _wrap
from paper_figures.style import figure_grid, save_figure

SIZES = {"fig05": (10.0, 7.0), "fig06": (6.5, 4.2), "fig09": (12.0, 7.0), "fig11": (12.0, 11.5)}
#: Fig. 6: the scaled rate of turn spans +-2 (about +-0.54 deg/s), K = 1 and the adopted K = 10
FIG6_SCALED_RANGE = 2.0
FIG6_KS = (1.0, 10.0)
#: Fig. 5: way-points shown either side of the sharpest bend
ZOOM_WAYPOINTS = 3


def channel_arrays(channel: Channel) -> tuple[dict[str, np.ndarray], dict[str, object]]:
    """The geometry that rebuilds ``channel`` for drawing: arrays and metadata for an NPZ."""
    arrays = {"centerline": np.asarray(channel.centerline), "left_margin": np.asarray(channel.left_margin),
              "right_margin": np.asarray(channel.right_margin), "waypoints": np.asarray(channel.waypoints)}
    meta = {"channel_name": channel.name, "channel_title": channel.title, "channel_source": channel.source,
            "channel_provenance": channel.provenance, "min_depth_m": float(channel.min_depth_m),
            "waypoint_spacing_m": float(channel.waypoint_spacing_m)}
    return arrays, meta


def channel_from_arrays(arrays: dict[str, np.ndarray], meta: dict) -> Channel:
    """Inverse of :func:`channel_arrays`."""
    return Channel(name=meta["channel_name"], title=meta["channel_title"], source=meta["channel_source"],
                   provenance=meta["channel_provenance"], centerline=arrays["centerline"],
                   left_margin=arrays["left_margin"], right_margin=arrays["right_margin"],
                   min_depth_m=float(meta["min_depth_m"]), waypoint_spacing_m=float(meta["waypoint_spacing_m"]))


def read_channel_npz(path) -> tuple[dict[str, np.ndarray], dict, Channel]:
    """A channel figure's NPZ: its arrays, its metadata and the channel rebuilt from them."""
    arrays, meta = read_npz(path)
    return arrays, meta, channel_from_arrays(arrays, meta)


def saved_sampler(points_x: np.ndarray, points_y: np.ndarray, east: np.ndarray, north: np.ndarray):
    """A current sampler that returns the saved vectors at the saved points (and fails for any other)."""
    table = {(round(float(x), 3), round(float(y), 3)): (float(u), float(v))
             for x, y, u, v in zip(points_x, points_y, east, north, strict=True)}

    def sampler(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        try:
            return np.array([table[(round(float(a), 3), round(float(b), 3))] for a, b in zip(x, y, strict=True)],
                            dtype=np.float64).reshape(-1, 2)
        except KeyError as exc:
            raise ValueError(f"no saved current vector at {exc.args[0]}") from None

    return sampler


def sample_current(channel: Channel, scenario_name: str) -> tuple[dict[str, np.ndarray], tuple[float, float]]:
    """The scenario's current at the arrow points of :func:`current_arrow_points` and its wind vector (m/s)."""
    from channels.scenarios import get_scenario

    sampler, wind = scenario_overlays(channel, get_scenario(scenario_name))
    xs, ys = current_arrow_points(channel)
    values = np.asarray(sampler(xs, ys), dtype=np.float64).reshape(-1, 2)
    return {"current_x": xs, "current_y": ys, "current_east": values[:, 0], "current_north": values[:, 1]}, wind


# ------------------------------------------------------------------ Fig. 5
def fig05_partitions(ctx: FigureContext) -> FigureOutput:
    """Fig. 5: channel partitions, path segments, way-points and next_seg_diff_angle around the sharpest bend."""
    channel = ctx.channel
    stem = "fig05_partitions"
    arrays, meta = channel_arrays(channel)
    parts = [np.asarray(p.exterior.coords) for g in channel.partition_polygons()
             for p in getattr(g, "geoms", [g]) if p.geom_type == "Polygon" and not p.is_empty]
    values, offsets = pack_ragged(parts)
    bend = max(channel.bends, key=lambda b: abs(b.deflection_deg)) if channel.bends else None
    if bend is not None:
        near = np.flatnonzero((channel.waypoint_stations_m >= bend.start_station_m - ZOOM_WAYPOINTS *
                               channel.waypoint_spacing_m) & (channel.waypoint_stations_m <= bend.end_station_m +
                                                              ZOOM_WAYPOINTS * channel.waypoint_spacing_m))
    else:
        near = np.arange(min(channel.n_waypoints, 2 * ZOOM_WAYPOINTS + 1))
    pad = 0.6 * channel.waypoint_spacing_m
    box = channel.waypoints[near]
    zoom = np.array([box[:, 0].min() - pad, box[:, 0].max() + pad, box[:, 1].min() - pad, box[:, 1].max() + pad])
    arrays.update({"partition_points": values, "partition_offsets": offsets, "zoom": zoom, "zoom_waypoints": near,
                   "next_seg_diff_deg": np.degrees(channel.next_segment_diff_rad),
                   "segment_heading_deg": np.degrees(channel.segment_headings_rad)})
    bend_text = (f"the sharpest bend ({bend.deflection_deg:+.0f} deg, radius {bend.radius_m:.0f} m)" if bend else
                 "the entrance")
    caption = (f"Channel partitions (paper Fig. 5): one partition per path segment of {channel.waypoint_spacing_m:g} "
               f"m, split across the channel at every way-point; an episode tracks two path segments (three "
               f"way-points). Around {bend_text} of {channel.title}; labels: next_seg_diff_angle at each way-point "
               f"(deg, + = starboard)")
    meta.update({"figure": stem, "caption": caption})
    return ctx.npz_figure("fig05", stem, arrays, meta, draw_fig05)


def draw_fig05(data_path, png_path) -> None:
    arrays, meta, channel = read_channel_npz(data_path)
    fig, ax = figure_grid(*SIZES["fig05"])
    plot_channel(ax, channel)
    for k, outline in enumerate(unpack_ragged(arrays["partition_points"], arrays["partition_offsets"])):
        ax.plot(*outline.T, color="0.55", lw=0.5)
        centre = outline.mean(axis=0)
        x0, x1, y0, y1 = arrays["zoom"]
        if x0 <= centre[0] <= x1 and y0 <= centre[1] <= y1:
            ax.text(*centre, f"P{k}", fontsize=7, color="0.35", ha="center", va="center")
    for index in arrays["zoom_waypoints"]:
        index = int(index)
        if index >= len(arrays["next_seg_diff_deg"]):
            continue
        x, y = arrays["waypoints"][index + 1] if index + 1 < len(arrays["waypoints"]) else arrays["waypoints"][index]
        ax.annotate(f"{arrays['next_seg_diff_deg'][index]:+.1f} deg", (x, y), textcoords="offset points",
                    xytext=(6, -12), fontsize=7, color="tab:purple")
    x0, x1, y0, y1 = arrays["zoom"]
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_title(f"partitions P0-P{len(arrays['partition_offsets']) - 2} (zoom); purple: next_seg_diff_angle "
                 f"at the way-point")
    fig.suptitle(_wrap(meta["caption"]), fontsize=8)
    save_figure(fig, png_path)


# ------------------------------------------------------------------ Fig. 6
def fig06_reward_rot(ctx: FigureContext) -> FigureOutput:
    """Fig. 6: the reward term 1 / (1 + K |scaled rate_of_turn|) for K = 1 and K = 10 (navsim.env.spec)."""
    from navsim.env.spec import DIVIDING_FACTORS, OBS_NAMES, REWARD_K, reward_term

    stem = "fig06_reward_rot"
    factor = DIVIDING_FACTORS[OBS_NAMES.index("rate_of_turn")]
    scaled = np.linspace(-FIG6_SCALED_RANGE, FIG6_SCALED_RANGE, 401)
    columns = {"scaled_rate_of_turn": scaled, "rate_of_turn_rad_s": scaled * factor,
               "rate_of_turn_deg_s": np.degrees(scaled * factor)}
    for k in FIG6_KS:
        columns[f"reward_K{k:g}"] = np.array([reward_term(float(s), k) for s in scaled])
    caption = (f"Reward term R_rot = 1 / (1 + K |rate_of_turn / {factor:.6f} rad/s|) (paper Eq. 9, Fig. 6), computed "
               f"with navsim.env.spec.reward_term; K = 1 less punitive, K = {REWARD_K:g} adopted")
    meta = {"figure": stem, "caption": caption, "adopted_K": REWARD_K, "dividing_factor_rad_s": factor}
    return ctx.table_figure("fig06", stem, columns, meta, draw_fig06)


def draw_fig06(data_path, png_path) -> None:
    table = read_table(data_path)
    fig, ax = figure_grid(*SIZES["fig06"])
    adopted = float(table.meta["adopted_K"])
    for name in table.columns:
        if name.startswith("reward_K"):
            k = float(name.removeprefix("reward_K"))
            label = f"K = {k:g}" + (" (adopted, punitive)" if k == adopted else " (less punitive)")
            ax.plot(table["rate_of_turn_deg_s"], table[name], lw=1.5, label=label)
    ax.set_xlabel("rate of turn (deg/s, + = clockwise)")
    ax.set_ylabel("reward term R_rot (-)")
    factor = float(table.meta["dividing_factor_rad_s"])
    top = ax.secondary_xaxis("top", functions=(lambda d: np.radians(d) / factor, lambda s: np.degrees(s * factor)))
    top.set_xlabel("scaled rate_of_turn (Table 2 factor 0.0015 pi rad/s)")
    ax.set_ylim(0, 1.05)
    ax.legend()
    fig.suptitle(_wrap(table.meta["caption"], 90), fontsize=8)
    save_figure(fig, png_path)


# ------------------------------------------------------------------ Fig. 9
def fig09_channel(ctx: FigureContext) -> FigureOutput:
    """Fig. 9: the whole channel with margins, centerline, way-points, partitions, legs and bends."""
    channel = ctx.channel
    stem = "fig09_channel"
    arrays, meta = channel_arrays(channel)
    legs = np.array([[leg.start_xy[0], leg.start_xy[1], leg.end_xy[0], leg.end_xy[1], leg.heading_deg, leg.length_m]
                     for leg in channel.legs]).reshape(-1, 6)
    bends = np.array([[b.apex_station_m, b.deflection_deg, b.radius_m] for b in channel.bends]).reshape(-1, 3)
    apex_xy = np.array([[np.interp(s, channel.stations_m, channel.centerline[:, 0]),
                         np.interp(s, channel.stations_m, channel.centerline[:, 1])] for s in bends[:, 0]]
                       ).reshape(-1, 2)
    arrays.update({"legs": legs, "bends": bends, "bend_apex_xy": apex_xy})
    caption = (f"{channel.title} (paper Fig. 9; provenance: {channel.provenance}, not a nautical chart): "
               f"{channel.length_m / 1000:.1f} km, minimum width {channel.min_width_m:.0f} m, minimum depth "
               f"{channel.min_depth_m:g} m, {channel.n_segments} path segments of {channel.waypoint_spacing_m:g} m")
    meta.update({"figure": stem, "caption": caption})
    return ctx.npz_figure("fig09", stem, arrays, meta, draw_fig09)


def draw_fig09(data_path, png_path) -> None:
    arrays, meta, channel = read_channel_npz(data_path)
    fig, ax = figure_grid(*SIZES["fig09"])
    plot_channel(ax, channel)
    for x0, y0, x1, y1, heading, length in arrays["legs"]:
        ax.annotate(f"leg {heading:.0f} deg, {length / 1000:.1f} km", ((x0 + x1) / 2, (y0 + y1) / 2),
                    textcoords="offset points", xytext=(0, -22), ha="center", fontsize=8, color="tab:blue")
    for (x, y), (_, deflection, radius) in zip(arrays["bend_apex_xy"], arrays["bends"], strict=True):
        ax.annotate(f"bend {deflection:+.0f} deg\nR = {radius:.0f} m", (x, y), textcoords="offset points",
                    xytext=(10, 18), fontsize=8, color="tab:purple", arrowprops={"arrowstyle": "-", "color": "0.5"})
    fig.suptitle(_wrap(meta["caption"]), fontsize=8)
    save_figure(fig, png_path)


# ------------------------------------------------------------------ Fig. 11
def fig11_currents(ctx: FigureContext) -> FigureOutput:
    """Fig. 11: the flood (top) and ebb (bottom) current vectors with the wind direction, as simulated."""
    from channels.scenarios import get_scenario

    channel = ctx.channel
    stem = "fig11_currents"
    arrays, meta = channel_arrays(channel)
    panels = (ctx.profile.flood_scenario, ctx.profile.ebb_scenario)
    for k, name in enumerate(panels):
        sampled, wind = sample_current(channel, name)
        arrays.update({f"p{k}_{key}": value for key, value in sampled.items()})
        arrays[f"p{k}_wind"] = np.asarray(wind, dtype=np.float64)
    caption = ("Current vectors and wind direction (paper Fig. 11): top flood, bottom ebb, as the simulator builds "
               f"them: {SYNTHETIC_CURRENT_LABEL} (the paper's come from a validated hydrodynamic model). "
               + "; ".join(f"{n}: {get_scenario(n).description}" for n in panels))
    meta.update({"figure": stem, "caption": caption, "scenarios": list(panels)})
    return ctx.npz_figure("fig11", stem, arrays, meta, draw_fig11)


def draw_fig11(data_path, png_path) -> None:
    from channels.scenarios import get_scenario

    arrays, meta, channel = read_channel_npz(data_path)
    fig, axes = figure_grid(*SIZES["fig11"], nrows=2)
    for k, (ax, name) in enumerate(zip(axes, meta["scenarios"], strict=True)):
        sampler = saved_sampler(arrays[f"p{k}_current_x"], arrays[f"p{k}_current_y"], arrays[f"p{k}_current_east"],
                                arrays[f"p{k}_current_north"])
        wind = tuple(float(v) for v in arrays[f"p{k}_wind"])
        plot_channel(ax, channel, scenario=get_scenario(name), current_sampler=sampler, wind_vector=wind,
                     current_label=SYNTHETIC_CURRENT_LABEL)
        peak = float(np.max(np.hypot(arrays[f"p{k}_current_east"], arrays[f"p{k}_current_north"]), initial=0.0))
        ax.set_title(f"{'flood' if k == 0 else 'ebb'}: {name}, peak current {peak:.2f} m/s "
                     f"({peak / KNOT_MPS:.2f} kn)" + (", wind " + _from_text(wind) if any(wind) else ""))
    fig.suptitle(_wrap(meta["caption"]), fontsize=8)
    save_figure(fig, png_path)


def _from_text(wind: tuple[float, float]) -> str:
    east, north = wind
    return f"from {round(math.degrees(math.atan2(-east, -north))) % 360:03d} deg, {math.hypot(east, north):.1f} m/s"
