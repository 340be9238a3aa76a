"""Tracks of an evaluation over the channel (``navsim evaluate --plot``): one colour per scenario."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from channels.model import Channel
from paper_figures.channel_plot import plot_channel
from paper_figures.style import SHIP_COLOURS, figure_grid, save_figure

SIZE_IN = (12.0, 7.0)


def plot_tracks(result, channel: Channel | str, path: str | Path) -> Path:
    """Draw the midship track of every vessel of ``result`` (a navsim.evaluation.EvaluationResult) over
    ``channel`` (a Channel or its name) to the PNG ``path``; the legend gives each transit's outcome."""
    from navsim.evaluation import SERIES_COLUMNS

    if isinstance(channel, str):
        from channels.loader import load_channel

        channel = load_channel(channel)
    ix, iy = SERIES_COLUMNS.index("x_m"), SERIES_COLUMNS.index("y_m")
    fig, ax = figure_grid(*SIZE_IN)
    plot_channel(ax, channel)
    for k, (summary, series) in enumerate(zip(result.summaries, result.series, strict=True)):
        colour = SHIP_COLOURS[k % len(SHIP_COLOURS)]
        series = np.asarray(series)
        if len(series):
            ax.plot(series[:, ix], series[:, iy], color=colour, lw=1.2,
                    label=f"{summary.scenario}: {summary.reason.replace('_', ' ')}, {summary.fraction_reached:.0%} "
                          f"of the channel, min margin {summary.min_margin_distance_m:.0f} m")
            ax.plot(series[-1, ix], series[-1, iy], "o", color=colour, ms=4)
    ax.set_title(f"{channel.title}: full-channel transits at dt = {result.dt:g} s")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
    path = Path(path)
    save_figure(fig, path)
    return path
