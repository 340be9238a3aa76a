"""The transit figures: E08 in detail (paper Figs. 16-20) and the unseen scenarios (Figs. 21-23).

All are drawn from the cached evaluation (:mod:`paper_figures.transits`): one full-channel transit per
scenario of the first Ape-X seed's policy at dt = 0.1 s, recorded every second. Distances to the margins
are from the hull (the evaluation's ``dist_left_m`` / ``dist_right_m``); the acceptance band is 0.5-1 beam
(paper IV-D).
"""

from __future__ import annotations

import math

import numpy as np

from paper_figures.channel_plot import SYNTHETIC_CURRENT_LABEL, plot_channel
from paper_figures.context import FigureContext, FigureOutput
from paper_figures.data_io import read_table
from paper_figures.fig_channel import channel_arrays, read_channel_npz, sample_current, saved_sampler
from paper_figures.fig_training import _wrap
from paper_figures.style import SHIP_COLOURS, figure_grid, save_figure
from paper_figures.transits import succeeded

SIZES = {"fig16": (12.0, 7.0), "fig17": (8.5, 4.4), "fig18": (8.5, 6.4), "fig19": (8.5, 4.4), "fig20": (8.5, 4.4),
         "fig21": (12.0, 7.0), "fig22": (12.0, 7.0), "fig23": (9.5, 5.2)}
#: ship outlines along the tracks, every this many seconds
OUTLINE_EVERY_S = 240.0
#: Fig. 19 window (paper: "a 1000 s time-window"), centred on the first bend's apex when the ship reaches it
RUDDER_WINDOW_S = 1000.0
#: paper values drawn as references (the paper's text, IV-D)
PAPER_MIN_DISTANCE_M = 64.0
PAPER_SOG_RANGE_MPS = (3.4, 4.5)
PAPER_DRIFT_LIMIT_DEG = 5.0


def ship_outline(x: float, y: float, heading_deg: float, length_m: float, beam_m: float) -> np.ndarray:
    """A (6, 2) closed hull outline (pointed bow) at midship (x, y), nautical heading in deg."""
    h = math.radians(heading_deg)
    forward, starboard = np.array([math.sin(h), math.cos(h)]), np.array([math.cos(h), -math.sin(h)])
    half_l, half_b = 0.5 * length_m, 0.5 * beam_m
    body = [(half_l, 0.0), (half_l - 0.18 * length_m, half_b), (-half_l, half_b), (-half_l, -half_b),
            (half_l - 0.18 * length_m, -half_b), (half_l, 0.0)]
    return np.array([x, y]) + np.array([a * forward + b * starboard for a, b in body])


def outlines_along(t: np.ndarray, x: np.ndarray, y: np.ndarray, heading: np.ndarray, length_m: float,
                   beam_m: float, every_s: float = OUTLINE_EVERY_S) -> np.ndarray:
    """Hull outlines (K, 6, 2) at t = 0, every_s, 2 every_s, ... and at the last sample."""
    ok = np.isfinite(t) & np.isfinite(x) & np.isfinite(y) & np.isfinite(heading)
    if not ok.any():
        return np.zeros((0, 6, 2))
    t, x, y, heading = t[ok], x[ok], y[ok], heading[ok]
    marks = np.arange(0.0, t[-1], every_s)
    picks = sorted(set(np.searchsorted(t, marks).clip(0, len(t) - 1).tolist()) | {len(t) - 1})
    return np.array([ship_outline(x[k], y[k], heading[k], length_m, beam_m) for k in picks])


def _summary_text(summary: dict) -> str:
    return (f"{summary['reason'].replace('_', ' ')}, {summary['fraction_reached']:.0%} of the channel, "
            f"min margin {summary['min_margin_distance_m']:.0f} m")


def _policy_caption(ctx: FigureContext) -> str:
    transits = ctx.require_transits()
    scenarios = ""
    for runs in ctx.runs.values():
        for run in runs:
            if run.label == transits.run_label:
                scenarios = f", trained on {', '.join(run.scenarios)}"
    return f"{ctx.transit_caption()}{scenarios}"


def _tracks_npz(ctx: FigureContext, key: str, stem: str, scenarios: tuple[str, ...], title: str,
                with_fields: bool) -> FigureOutput:
    from channels.scenarios import get_scenario

    transits = ctx.require_transits()
    arrays, meta = channel_arrays(ctx.channel)
    length, beam = float(ctx.vessel.loa_m), float(ctx.vessel.beam_m)
    labels = []
    for k, name in enumerate(scenarios):
        t, x, y = (transits.column(name, c) for c in ("t_s", "x_m", "y_m"))
        heading = transits.column(name, "heading_deg")
        arrays[f"track_{k}"] = np.column_stack([t, x, y, heading])
        arrays[f"outlines_{k}"] = outlines_along(t, x, y, heading, length, beam)
        labels.append(f"{name} ({get_scenario(name).description}): {_summary_text(transits.summary(name))}")
    if with_fields:
        sampled, wind = sample_current(ctx.channel, scenarios[0])
        arrays.update(sampled)
        arrays["wind"] = np.asarray(wind, dtype=np.float64)
    caption = f"{title}. Ship outlines every {OUTLINE_EVERY_S:.0f} s ({length:.0f} m x {beam:.1f} m). " \
              f"{_policy_caption(ctx)}"
    meta.update({"figure": stem, "caption": caption, "scenarios": list(scenarios), "labels": labels,
                 "with_fields": with_fields})
    return ctx.npz_figure(key, stem, arrays, meta, draw_tracks, SIZES[key])


def draw_tracks(data_path, png_path, size: tuple[float, float]) -> None:
    """Channel, tracks and hull outlines (one colour per scenario); current vectors and wind when saved."""
    from channels.scenarios import get_scenario

    arrays, meta, channel = read_channel_npz(data_path)
    fig, ax = figure_grid(*size)
    if meta["with_fields"]:
        sampler = saved_sampler(arrays["current_x"], arrays["current_y"], arrays["current_east"],
                                arrays["current_north"])
        plot_channel(ax, channel, scenario=get_scenario(meta["scenarios"][0]), current_sampler=sampler,
                     wind_vector=tuple(float(v) for v in arrays["wind"]), current_label=SYNTHETIC_CURRENT_LABEL)
    else:
        plot_channel(ax, channel)
    for k, label in enumerate(meta["labels"]):
        colour = SHIP_COLOURS[k % len(SHIP_COLOURS)] if len(meta["labels"]) > 1 else "tab:red"
        track = arrays[f"track_{k}"]
        ax.plot(track[:, 1], track[:, 2], color=colour, lw=1.1, label=label)
        for outline in arrays[f"outlines_{k}"]:
            ax.fill(outline[:, 0], outline[:, 1], facecolor=colour, edgecolor="k", lw=0.4, alpha=0.8, zorder=4)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
    fig.suptitle(_wrap(meta["caption"]), fontsize=8)
    save_figure(fig, png_path)


# ------------------------------------------------------------------ E08 (Figs. 16-20)
def fig16_trajectory(ctx: FigureContext) -> FigureOutput:
    """Fig. 16: the E08 trajectory over the channel with current vectors, wind and the ship at intervals."""
    name = ctx.profile.transit_scenario
    return _tracks_npz(ctx, "fig16", f"fig16_trajectory_{name}", (name,),
                       f"Trajectory in {name} (paper Fig. 16; blue vectors: current, olive arrow: wind)", True)


def _series_table(ctx: FigureContext, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    transits = ctx.require_transits()
    scenario = ctx.profile.transit_scenario
    return {n: transits.column(scenario, n) for n in names}


def fig17_margin_distance(ctx: FigureContext) -> FigureOutput:
    """Fig. 17: minimum distance from the hull to the margins along the E08 transit."""
    name = ctx.profile.transit_scenario
    stem = f"fig17_margin_distance_{name}"
    cols = _series_table(ctx, ("t_s", "dist_left_m", "dist_right_m"))
    cols["min_dist_m"] = np.fmin(cols["dist_left_m"], cols["dist_right_m"])
    summary = ctx.require_transits().summary(name)
    beam = float(ctx.vessel.beam_m)
    caption = (f"Minimum distance between the hull and the margins in {name} (paper Fig. 17; acceptance 0.5-1 beam = "
               f"{0.5 * beam:.0f}-{beam:.0f} m). {_policy_caption(ctx)}")
    meta = {"figure": stem, "caption": caption, "beam_m": beam, "min_m": summary["min_margin_distance_m"],
            "min_at_t_s": summary["min_margin_at_t_s"], "paper_min_m": PAPER_MIN_DISTANCE_M,
            "outcome": _summary_text(summary)}
    return ctx.table_figure("fig17", stem, cols, meta, draw_fig17)


def _acceptance_band(ax, beam: float) -> None:
    ax.axhspan(0.5 * beam, beam, color="tab:orange", alpha=0.12, lw=0,
               label=f"acceptance 0.5-1 beam ({0.5 * beam:.0f}-{beam:.0f} m)")
    ax.axhline(0.0, color="tab:red", lw=0.8)


def draw_fig17(data_path, png_path) -> None:
    table = read_table(data_path)
    fig, ax = figure_grid(*SIZES["fig17"])
    t = table["t_s"]
    ax.plot(t, table["dist_left_m"], color="tab:red", lw=0.7, alpha=0.6, label="to the left (port) margin")
    ax.plot(t, table["dist_right_m"], color="tab:green", lw=0.7, alpha=0.6, label="to the right (starboard) margin")
    ax.plot(t, table["min_dist_m"], color="k", lw=1.3, label="minimum of both")
    _acceptance_band(ax, float(table.meta["beam_m"]))
    ax.axhline(float(table.meta["paper_min_m"]), color="0.4", ls=":", lw=1.0,
               label=f"paper's minimum: {float(table.meta['paper_min_m']):.0f} m")
    low, at = float(table.meta["min_m"]), float(table.meta["min_at_t_s"])
    if math.isfinite(low) and math.isfinite(at):
        ax.plot([at], [low], "v", color="tab:red", ms=8, label=f"ours: {low:.1f} m at t = {at:.0f} s")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance hull to margin (m)")
    ax.set_title(table.meta["outcome"])
    ax.legend(loc="upper right", fontsize=7)
    fig.suptitle(_wrap(table.meta["caption"], 110), fontsize=8)
    save_figure(fig, png_path)


def _heading_deg(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(dx, dy)) % 360.0


def fig18_heading_cog(ctx: FigureContext) -> FigureOutput:
    """Fig. 18: heading, course over ground and channel orientation (path segment, centerline); drift angle."""
    name = ctx.profile.transit_scenario
    stem = f"fig18_heading_cog_{name}"
    channel = ctx.channel
    cols = _series_table(ctx, ("t_s", "heading_deg", "cog_deg", "drift_deg", "segment", "fraction"))
    segment = np.nan_to_num(cols.pop("segment"), nan=0.0).astype(int).clip(0, channel.n_segments - 1)
    cols["path_segment_heading_deg"] = np.degrees(channel.segment_headings_rad)[segment]
    stations = np.nan_to_num(cols.pop("fraction"), nan=0.0) * channel.length_m
    tangents = np.array([channel.centerline_tangent_at(float(s)) for s in stations]).reshape(-1, 2)
    cols["centerline_heading_deg"] = _heading_deg(tangents[:, 0], tangents[:, 1])
    summary = ctx.require_transits().summary(name)
    caption = (f"Heading, course over ground and channel orientation in {name} (paper Fig. 18); drift = COG - "
               f"heading, paper: < {PAPER_DRIFT_LIMIT_DEG:g} deg. {_policy_caption(ctx)}")
    meta = {"figure": stem, "caption": caption, "max_drift_deg": summary["max_drift_deg"],
            "paper_drift_limit_deg": PAPER_DRIFT_LIMIT_DEG, "outcome": _summary_text(summary)}
    return ctx.table_figure("fig18", stem, cols, meta, draw_fig18)


def _unwrap_deg(values: np.ndarray) -> np.ndarray:
    out = np.array(values, dtype=np.float64)
    ok = np.isfinite(out)
    out[ok] = np.degrees(np.unwrap(np.radians(out[ok])))
    return out


def draw_fig18(data_path, png_path) -> None:
    table = read_table(data_path)
    fig, (top, bottom) = figure_grid(*SIZES["fig18"], nrows=2, sharex=True, height_ratios=(2.2, 1.0))
    t = table["t_s"]
    top.plot(t, _unwrap_deg(table["heading_deg"]), color="tab:blue", lw=1.2, label="heading")
    top.plot(t, _unwrap_deg(table["cog_deg"]), color="tab:orange", lw=1.2, label="course over ground")
    top.plot(t, _unwrap_deg(table["path_segment_heading_deg"]), color="k", lw=1.0, drawstyle="steps-post",
             label="path segment orientation (tracked)")
    top.plot(t, _unwrap_deg(table["centerline_heading_deg"]), color="0.5", lw=1.0, ls="--",
             label="channel centerline orientation")
    top.set_ylabel("direction (deg from north)")
    top.set_title(table.meta["outcome"])
    top.legend(loc="best", fontsize=7)
    limit = float(table.meta["paper_drift_limit_deg"])
    bottom.plot(t, table["drift_deg"], color="tab:purple", lw=1.0,
                label=f"drift angle (max |drift| {float(table.meta['max_drift_deg']):.1f} deg)")
    for sign in (1, -1):
        bottom.axhline(sign * limit, color="0.4", ls=":", lw=1.0, label=f"paper: < {limit:g} deg" if sign > 0 else None)
    bottom.set_ylabel("drift angle (deg)")
    bottom.set_xlabel("time (s)")
    bottom.legend(loc="best", fontsize=7)
    fig.suptitle(_wrap(table.meta["caption"], 110), fontsize=8)
    save_figure(fig, png_path)


def rudder_window(t: np.ndarray, fraction: np.ndarray, channel, width_s: float = RUDDER_WINDOW_S
                  ) -> tuple[float, float, bool]:
    """A ``width_s`` window centred on the ship's passage of the first bend's apex, and True; else the first
    ``width_s`` of the transit, and False (the ship never got there)."""
    t_end = float(np.nanmax(t)) if np.isfinite(t).any() else 0.0
    centre = None
    if channel.bends:
        apex = channel.bends[0].apex_station_m / channel.length_m
        passed = np.flatnonzero(np.nan_to_num(fraction, nan=0.0) >= apex)
        if len(passed):
            centre = float(t[passed[0]])
    if centre is None:
        return 0.0, min(width_s, t_end), False
    start = max(0.0, min(centre - width_s / 2, t_end - width_s))
    return start, min(start + width_s, t_end), True


def fig19_rudder(ctx: FigureContext) -> FigureOutput:
    """Fig. 19: rudder angle commanded by the agent and its effective value, over a 1000 s window (E08)."""
    name = ctx.profile.transit_scenario
    stem = f"fig19_rudder_{name}"
    cols = _series_table(ctx, ("t_s", "rudder_cmd_deg", "rudder_deg", "fraction"))
    start, end, at_bend = rudder_window(cols["t_s"], cols["fraction"], ctx.channel)
    where = "around the first bend" if at_bend else "from the start (the ship did not reach the first bend)"
    cols.pop("fraction")
    summary = ctx.require_transits().summary(name)
    cmd = cols["rudder_cmd_deg"]
    inside = (cols["t_s"] >= start) & (cols["t_s"] <= end) & np.isfinite(cmd)
    changes_window = int(np.count_nonzero(np.diff(cmd[inside]) != 0)) if inside.sum() > 1 else 0
    caption = (f"Rudder angle commanded (levels 0, +-20 %, +-50 % of 35 deg, held 10 s) and effective (steering "
               f"gear) in {name}, window {start:.0f}-{end:.0f} s {where} (paper Fig. 19). "
               f"{_policy_caption(ctx)}")
    meta = {"figure": stem, "caption": caption, "window_start_s": start, "window_end_s": end,
            "changes_in_window": changes_window, "changes_per_min": summary["rudder_changes_per_min"],
            "mean_abs_rudder_deg": summary["mean_abs_rudder_deg"]}
    return ctx.table_figure("fig19", stem, cols, meta, draw_fig19)


def draw_fig19(data_path, png_path) -> None:
    table = read_table(data_path)
    fig, ax = figure_grid(*SIZES["fig19"])
    start, end = float(table.meta["window_start_s"]), float(table.meta["window_end_s"])
    t = table["t_s"]
    inside = (t >= start) & (t <= end)
    ax.plot(t[inside], table["rudder_cmd_deg"][inside], color="tab:blue", lw=1.2, drawstyle="steps-post",
            label="commanded")
    ax.plot(t[inside], table["rudder_deg"][inside], color="tab:orange", lw=1.2, label="effective")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("rudder angle (deg, + = starboard)")
    ax.set_title(f"{int(float(table.meta['changes_in_window']))} command changes in the window; "
                 f"{float(table.meta['changes_per_min']):.2f} changes/min over the transit; mean |rudder| "
                 f"{float(table.meta['mean_abs_rudder_deg']):.1f} deg")
    ax.legend(loc="best")
    fig.suptitle(_wrap(table.meta["caption"], 110), fontsize=8)
    save_figure(fig, png_path)


def fig20_sog(ctx: FigureContext) -> FigureOutput:
    """Fig. 20: speed over ground along the E08 transit (fixed propeller command)."""
    name = ctx.profile.transit_scenario
    stem = f"fig20_sog_{name}"
    cols = _series_table(ctx, ("t_s", "sog_mps"))
    sog = cols["sog_mps"]
    low = float(np.nanmin(sog)) if np.isfinite(sog).any() else math.nan
    high = float(np.nanmax(sog)) if np.isfinite(sog).any() else math.nan
    summary = ctx.require_transits().summary(name)
    caption = (f"Speed over ground in {name}, fixed propeller at 60 % power (paper Fig. 20: 3.4-4.5 m/s). "
               f"{_policy_caption(ctx)}")
    meta = {"figure": stem, "caption": caption, "min_mps": low, "max_mps": high,
            "paper_min_mps": PAPER_SOG_RANGE_MPS[0], "paper_max_mps": PAPER_SOG_RANGE_MPS[1],
            "outcome": _summary_text(summary)}
    return ctx.table_figure("fig20", stem, cols, meta, draw_fig20)


def draw_fig20(data_path, png_path) -> None:
    table = read_table(data_path)
    fig, ax = figure_grid(*SIZES["fig20"])
    ax.plot(table["t_s"], table["sog_mps"], color="tab:blue", lw=1.2,
            label=f"ours: {float(table.meta['min_mps']):.2f}-{float(table.meta['max_mps']):.2f} m/s")
    for key in ("paper_min_mps", "paper_max_mps"):
        ax.axhline(float(table.meta[key]), color="0.4", ls=":", lw=1.0,
                   label="paper's range" if key == "paper_min_mps" else None)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed over ground (m/s)")
    ax.set_title(table.meta["outcome"])
    ax.legend(loc="best")
    fig.suptitle(_wrap(table.meta["caption"], 110), fontsize=8)
    save_figure(fig, png_path)


# ------------------------------------------------------------------ unseen scenarios (Figs. 21-23)
def fig21_wind_variants(ctx: FigureContext) -> FigureOutput:
    """Fig. 21: the policy in E08 with the Table 4 wind changes."""
    return _tracks_npz(ctx, "fig21", "fig21_wind_variants", ctx.profile.wind_variants,
                       "Policy tested in E08 with wind changes (paper Fig. 21, Table 4)", False)


def fig22_other_scenarios(ctx: FigureContext) -> FigureOutput:
    """Fig. 22: the policy in other current scenarios (F05, E10, E05, E06)."""
    return _tracks_npz(ctx, "fig22", "fig22_other_scenarios", ctx.profile.other_scenarios,
                       "Policy tested in other scenarios (paper Fig. 22)", False)


def fig23_margin_distance_unseen(ctx: FigureContext) -> FigureOutput:
    """Fig. 23: minimum hull-to-margin distance along the transit in all eight unseen scenarios."""
    transits = ctx.require_transits()
    stem = "fig23_margin_distance_unseen"
    columns: dict[str, list] = {"scenario": [], "t_s": [], "min_dist_m": []}
    outcome = {}
    for name in ctx.profile.unseen_scenarios:
        d = np.fmin(transits.column(name, "dist_left_m"), transits.column(name, "dist_right_m"))
        columns["scenario"] += [name] * len(d)
        columns["t_s"] += transits.column(name, "t_s").tolist()
        columns["min_dist_m"] += d.tolist()
        outcome[name] = _summary_text(transits.summary(name))
    beam = float(ctx.vessel.beam_m)
    reached = sum(succeeded(transits.summary(n)) for n in ctx.profile.unseen_scenarios)
    caption = (f"Distance to the margins in the {len(ctx.profile.unseen_scenarios)} scenarios not seen in training "
               f"(paper Fig. 23): {reached} of {len(ctx.profile.unseen_scenarios)} reach the channel end. "
               f"{_policy_caption(ctx)}")
    meta = {"figure": stem, "caption": caption, "beam_m": beam,
            **{f"outcome_{k}": v for k, v in outcome.items()}}
    return ctx.table_figure("fig23", stem, columns, meta, draw_fig23)


def draw_fig23(data_path, png_path) -> None:
    table = read_table(data_path)
    fig, ax = figure_grid(*SIZES["fig23"])
    for k, name in enumerate(table.unique("scenario")):
        rows = table.where("scenario", name)
        ax.plot(rows["t_s"], rows["min_dist_m"], lw=1.0, color=SHIP_COLOURS[k % len(SHIP_COLOURS)],
                label=f"{k} - {name}: {table.meta[f'outcome_{name}']}")
    _acceptance_band(ax, float(table.meta["beam_m"]))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("minimum distance hull to margin (m)")
    ax.legend(loc="best", fontsize=6.5)
    fig.suptitle(_wrap(table.meta["caption"], 120), fontsize=8)
    save_figure(fig, png_path)
