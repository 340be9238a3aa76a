"""Tracks of the demo simulation."""

from __future__ import annotations

import numpy as np

from paper_figures.style import new_figure, save


def plot_demo_tracks(track: np.ndarray, names: list[str], path: str, *, title: str = "") -> None:
    """Midship tracks, ``track`` shaped (T, N, 7) in the simulator's state columns (x east, y north, m)."""
    fig, ax = new_figure(7, 7)
    for i, name in enumerate(names):
        ax.plot(track[:, i, 0], track[:, i, 1], lw=1.4, label=name)
        ax.plot(track[-1, i, 0], track[-1, i, 1], "o", ms=3, color=ax.lines[-1].get_color())
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=8)
    ax.legend()
    save(fig, path)
