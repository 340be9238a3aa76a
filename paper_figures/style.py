"""The one matplotlib style of navsim figures (Agg backend: no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from navsim.errors import NavsimError
from navsim.files import atomic_path, check_output_file

STYLE = {
    "figure.dpi": 110,
    "savefig.dpi": 130,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "font.size": 9,
    "legend.fontsize": 8,
}


def image_output(path: str | Path, what: str = "figure") -> tuple[Path, str]:
    """``path`` and the image format matplotlib writes for its extension, checked before anything is drawn: a
    NavsimError for an unknown extension or for an existing path that is not a regular file."""
    from matplotlib.backend_bases import FigureCanvasBase

    path = Path(path)
    known = FigureCanvasBase.get_supported_filetypes()
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in known:
        problem = f"extension {path.suffix!r} is not an image format matplotlib writes" if path.suffix else \
            "no extension to choose the image format by"
        raise NavsimError(f"{path}: {problem}; use one of {', '.join('.' + k for k in sorted(known))}")
    check_output_file(path, what)
    return path, fmt


def new_figure(width_in: float = 7.0, height_in: float = 5.0):
    plt.rcParams.update(STYLE)
    return plt.subplots(figsize=(width_in, height_in))


def save(fig, path: str) -> None:
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


#: Colour and legend label of each learner, the same in every figure (paper Figs. 13-15: orange and blue).
ALGO_STYLE = {
    "apex-dqn": ("tab:orange", "Ape-X DQN"),
    "ppo": ("tab:blue", "PPO"),
    "fqi": ("tab:green", "FQI (Extra-Trees)"),
    "q-learning": ("tab:purple", "tabular Q-learning"),
    "autopilot": ("tab:brown", "LOS autopilot (CEM gains search)"),
    "sb3-dqn": ("tab:red", "SB3 DQN (peer)"),
    "sb3-ppo": ("tab:cyan", "SB3 PPO (peer)"),
}
#: Colours of the four ships of paper Figs. 21 and 22: blue, orange, purple, green.
SHIP_COLOURS = ("tab:blue", "tab:orange", "tab:purple", "tab:green", "tab:red", "tab:cyan", "tab:olive", "tab:pink")


def algo_colour(algo: str) -> str:
    """The colour of ``algo`` (grey for a learner without one)."""
    return ALGO_STYLE.get(algo, ("0.4", algo))[0]


def algo_label(algo: str) -> str:
    """The legend label of ``algo`` (its registry name for a learner without one)."""
    return ALGO_STYLE.get(algo, ("0.4", algo))[1]


def figure_grid(width_in: float, height_in: float, nrows: int = 1, ncols: int = 1, **kwargs):
    """A pyplot figure of exactly ``width_in`` x ``height_in`` inches with constrained layout, project style.

    Returns ``(fig, axes)`` as :func:`matplotlib.pyplot.subplots` does (``squeeze`` as given in kwargs).
    """
    plt.rcParams.update(STYLE)
    return plt.subplots(nrows, ncols, figsize=(width_in, height_in), layout="constrained", **kwargs)


def save_figure(fig, path) -> None:
    """Save at the style's dpi without cropping (the PNG is exactly the figure size) and close it."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def pixel_size(width_in: float, height_in: float) -> tuple[int, int]:
    """The (width, height) in pixels of a PNG saved by :func:`save_figure` from a figure of that size."""
    dpi = STYLE["savefig.dpi"]
    return int(round(width_in * dpi)), int(round(height_in * dpi))
