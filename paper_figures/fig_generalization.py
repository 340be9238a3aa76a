"""Generalisation figure: safe-success rate against bend sharpness and channel width, per pilot and suite.

Drawn from the transits of ``navsim bench generalization --transits F.json`` (one row per transit with
``pilot``, ``suite``, ``reached_end``, ``min_margin_m``, ``sharpest_bend_deg``, ``width_m``); the data
drawn is written beside the PNG as CSV.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from navsim.generalization import Transit, is_safe
from paper_figures.data_io import write_table
from paper_figures.style import figure_grid, save_figure

#: bins of the sharpest bend of a channel, deg, and of its width, in beams
BEND_BINS_DEG = (0.0, 30.0, 50.0, 70.0, 91.0)
WIDTH_BINS_BEAMS = (3.0, 4.0, 5.0, 6.5)


def _rates(values: np.ndarray, ok: np.ndarray, edges: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    index = np.digitize(values, edges) - 1
    rate = np.full(len(edges) - 1, np.nan)
    count = np.zeros(len(edges) - 1, dtype=np.int64)
    for b in range(len(edges) - 1):
        mine = index == b
        count[b] = int(mine.sum())
        if count[b]:
            rate[b] = float(ok[mine].mean())
    return rate, count


def plot_generalization(transits: Sequence[dict], beam_m: float, path: str | Path) -> Path:
    """Two panels (bend sharpness, width) of safe-success rate; one line per (pilot, suite)."""
    path = Path(path)
    fig, (left, right) = figure_grid(11.0, 6.5, 1, 2)
    columns: dict[str, list] = {"pilot": [], "suite": [], "axis": [], "bin_low": [], "bin_high": [], "transits": [],
                                "safe_success_rate": []}
    keys = sorted({(t["pilot"], t["suite"]) for t in transits})
    pilots = list(dict.fromkeys(t["pilot"] for t in transits))  # one colour per pilot, in order of appearance
    for pilot, suite in keys:
        colour = f"C{pilots.index(pilot) % 10}"
        mine = [t for t in transits if t["pilot"] == pilot and t["suite"] == suite]
        ok = np.array([is_safe(Transit(**t), beam_m) for t in mine])  # the benchmark's one rule
        for ax, axis, values, edges in (
            (left, "sharpest_bend_deg", np.array([t["sharpest_bend_deg"] for t in mine]), BEND_BINS_DEG),
            (right, "width_beams", np.array([t["width_m"] for t in mine]) / beam_m, WIDTH_BINS_BEAMS),
        ):
            rate, count = _rates(values, ok, edges)
            centres = 0.5 * (np.asarray(edges[:-1]) + np.asarray(edges[1:]))
            ax.plot(centres, rate, marker="o", ls="-" if suite == "in_range" else "--", color=colour,
                    label=f"{pilot}, {suite}")
            for b in range(len(edges) - 1):
                for key, value in (("pilot", pilot), ("suite", suite), ("axis", axis), ("bin_low", edges[b]),
                                   ("bin_high", edges[b + 1]), ("transits", int(count[b])),
                                   ("safe_success_rate", rate[b])):
                    columns[key].append(value)
    left.set(xlabel="sharpest bend of the channel (deg)", ylabel="safe success rate (end, margin >= 0.5 B, UKC)",
             ylim=(-0.05, 1.05))
    right.set(xlabel="channel width (beams)", ylim=(-0.05, 1.05))
    fig.legend(*left.get_legend_handles_labels(), loc="outside lower center", ncol=2, fontsize=7)
    for ax in (left, right):
        ax.grid(alpha=0.3)
    write_table(path.with_suffix(".csv"), columns, {"source": "navsim bench generalization --transits",
                                                    "beam_m": beam_m})
    save_figure(fig, path)
    return path
