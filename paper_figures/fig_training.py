"""Training figures: paper Figs. 12-15 and, beyond the paper, every learner side by side and wall times.

Curves are the mean over a learner's seeds with a +-1 std band (population std, so one seed gives a band
of zero width), on a common grid of collected experiences: each seed is linearly interpolated inside its
own range of rows where the column is finite, and a grid point averages the seeds that cover it
(``n_seeds``). Every function computes its table, writes it beside the figure, then draws from the file.
"""

from __future__ import annotations

import json
import math
import textwrap

import numpy as np

from algorithms.trainer import ADOPTION_FRACTION
from paper_figures.context import FigureContext, FigureOutput, MissingInputError
from paper_figures.data_io import Table, read_table
from paper_figures.figure_runs import RunData
from paper_figures.style import algo_colour, algo_label, figure_grid, save_figure

#: paper IV-D: "the policy can be adopted as soon as the evaluation satisfies ... 95 % of the channel"
GRID_POINTS = 400
PAPER_PAIR = ("apex-dqn", "ppo")
#: the outside peers (algorithms.sb3_peers): drawn beside the paper's pair where a profile trains them
PEERS = ("sb3-dqn", "sb3-ppo")
COMPARISON = PAPER_PAIR + PEERS
#: learners whose episodes are segment episodes (comparable rewards and lengths); the autopilot's search
#: episodes are full-channel transits, drawn in its own figure
SEGMENT_LEARNERS = ("apex-dqn", "ppo", *PEERS, "fqi", "q-learning")
ALL_LEARNERS = ("apex-dqn", "ppo", *PEERS, "fqi", "q-learning", "autopilot")

SIZES = {
    "fig12": (7.0, 4.2), "fig13": (7.5, 4.6), "fig14": (7.5, 4.6), "fig15": (7.5, 4.6),
    "fig24": (12.0, 4.8), "fig25": (8.0, 4.8), "fig26": (11.0, 4.6), "fig27": (11.0, 4.6),
}
EPISODE_LENGTH_LABEL = "episode length (control steps of 10 s)"


def aggregate(runs: list[RunData], column: str, n_grid: int = GRID_POINTS) -> dict[str, np.ndarray]:
    """Mean and std over seeds of ``column`` against ``env_steps`` on a common grid (see module doc)."""
    curves = []
    for run in runs:
        if column not in run.metrics:
            continue
        x, y = run.metrics["env_steps"], run.metrics[column]
        keep = np.isfinite(x) & np.isfinite(y)
        if keep.any():
            curves.append((x[keep], y[keep]))
    if not curves:
        empty = np.zeros(0)
        return {"env_steps": empty, "mean": empty, "std": empty, "n_seeds": empty}
    lo, hi = min(c[0][0] for c in curves), max(c[0][-1] for c in curves)
    grid = np.linspace(lo, hi, n_grid) if hi > lo else np.array([lo])
    stack = np.full((len(curves), len(grid)), np.nan)
    for k, (x, y) in enumerate(curves):
        inside = (grid >= x[0]) & (grid <= x[-1])
        stack[k, inside] = np.interp(grid[inside], x, y)
    n = np.sum(np.isfinite(stack), axis=0)
    mean = np.nanmean(stack, axis=0)
    std = np.sqrt(np.nanmean((stack - mean) ** 2, axis=0))
    return {"env_steps": grid, "mean": mean, "std": std, "n_seeds": n.astype(np.float64)}


def first_reaching(run: RunData, column: str, level: float) -> float:
    """Experiences at the first row where ``column`` >= ``level``; NaN if never."""
    if column not in run.metrics:
        return math.nan
    values = run.metrics[column]
    hits = np.flatnonzero(np.isfinite(values) & (values >= level))
    return float(run.metrics["env_steps"][hits[0]]) if len(hits) else math.nan


def _long_table(ctx: FigureContext, algos: list[str], column_of, x_max: float = math.inf) -> dict[str, list]:
    out: dict[str, list] = {"algo": [], "env_steps": [], "mean": [], "std": [], "n_seeds": []}
    for algo in algos:
        agg = aggregate(ctx.runs_of(algo), column_of(algo))
        keep = agg["env_steps"] <= x_max
        out["algo"] += [algo] * int(keep.sum())
        for key in ("env_steps", "mean", "std", "n_seeds"):
            out[key] += agg[key][keep].tolist()
    return out


def comparison_budget(ctx: FigureContext, algos: list[str]) -> tuple[float, str]:
    """Figs. 13-15 draw the peers up to the paper pair's experience budget (their runs may be longer, to cover
    Ape-X's wall time): (largest env_steps of the pair's runs, the caption's sentence); (inf, "") without peers."""
    pair = [a for a in algos if a in PAPER_PAIR]
    if not pair or not any(a in PEERS for a in algos):
        return math.inf, ""
    budget = max(r.env_steps for a in pair for r in ctx.runs_of(a))
    return float(budget), (f" The SB3 peers are drawn to the same {budget:,} experiences (their longer runs count "
                           f"in the results table's wall-clock comparison).")


def _eval_column(ctx: FigureContext, algo: str) -> str:
    return ctx.runs_of(algo)[0].eval_column


def _wrap(text: str, width: int = 120) -> str:
    return "\n".join(textwrap.wrap(text, width))


def _draw_bands(ax, table: Table, *, show_seeds: bool = True) -> None:
    for algo in table.unique("algo"):
        rows = table.where("algo", algo)
        x, mean, std = rows["env_steps"], rows["mean"], rows["std"]
        n = int(np.nanmax(rows["n_seeds"])) if len(rows) else 0
        label = f"{algo_label(algo)} (mean of {n} seed{'s' if n != 1 else ''} +- 1 std)" if show_seeds else \
            algo_label(algo)
        colour = algo_colour(algo)
        ax.plot(x, mean, color=colour, lw=1.4, label=label)
        ax.fill_between(x, mean - std, mean + std, color=colour, alpha=0.22, lw=0)


def _finish(fig, ax_list, caption: str, png) -> None:
    for ax in ax_list:
        ax.set_xlabel("collected experiences (environment steps)")
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 4))
    fig.suptitle(_wrap(caption), fontsize=8)
    save_figure(fig, png)


def _band_figure(ctx: FigureContext, key: str, stem: str, algos: list[str], column_of, ylabel: str, title: str,
                 extra_meta: dict | None = None, draw=None) -> FigureOutput:
    if not algos:
        raise MissingInputError(f"{stem}: none of the learners it draws has a loaded run")
    x_max, note = comparison_budget(ctx, algos) if key in ("fig13", "fig14", "fig15") else (math.inf, "")
    caption = f"{title}. {ctx.training_caption(algos)}" + (f".{note}" if note else "")
    meta = {"figure": stem, "caption": caption, "ylabel": ylabel, "title": title, **(extra_meta or {})}
    table = _long_table(ctx, algos, column_of, x_max)
    return ctx.table_figure(key, stem, table, meta, draw or draw_band_figure, SIZES[key])


def draw_band_figure(data_path, png_path, size: tuple[float, float]) -> None:
    """Mean +- std curves of a long table (algo, env_steps, mean, std, n_seeds); labels from its metadata."""
    table = read_table(data_path)
    fig, ax = figure_grid(*size)
    _draw_bands(ax, table)
    ax.set_ylabel(table.meta["ylabel"])
    if "hline" in table.meta:
        level = float(table.meta["hline"])
        ax.axhline(level, color="k", ls="--", lw=0.9, label=table.meta.get("hline_label", ""))
    ax.legend(loc="best")
    _finish(fig, [ax], table.meta["caption"], png_path)


# ------------------------------------------------------------------ paper figures
def fig12_epsilon(ctx: FigureContext) -> FigureOutput:
    """Fig. 12: exploration epsilon along training (every learner that logs one; Ape-X is the paper's)."""
    algos = [a for a in ctx.available(ALL_LEARNERS)
             if any(np.isfinite(r.metrics.get("epsilon", np.zeros(0))).any() for r in ctx.runs_of(a))]
    return _band_figure(ctx, "fig12", "fig12_epsilon", algos, lambda a: "epsilon", "exploration epsilon (-)",
                        "Exploration epsilon along training (paper Fig. 12: Ape-X DQN, linear 1.0 -> 0.1 over 2e6)")


def fig13_reward(ctx: FigureContext) -> FigureOutput:
    """Fig. 13: average accumulated reward per episode (100-episode moving average), Ape-X vs PPO."""
    return _band_figure(ctx, "fig13", "fig13_reward", ctx.available(COMPARISON), lambda a: "reward_mean_100",
                        "accumulated reward per episode (-), 100-episode moving average",
                        "Average accumulated reward per episode (paper Fig. 13)")


def fig14_episode_length(ctx: FigureContext) -> FigureOutput:
    """Fig. 14: average episode length (100-episode moving average), Ape-X vs PPO."""
    return _band_figure(ctx, "fig14", "fig14_episode_length", ctx.available(COMPARISON),
                        lambda a: "episode_len_mean_100", f"{EPISODE_LENGTH_LABEL}, 100-episode moving average",
                        "Average episode length (paper Fig. 14)")


def adoption_steps(ctx: FigureContext, algos: list[str]) -> dict[str, dict[str, float | None]]:
    """Per learner and seed: experiences at the first evaluation reaching 95 % of the channel (None: never)."""
    out: dict[str, dict[str, float | None]] = {}
    for algo in algos:
        column = _eval_column(ctx, algo)
        out[algo] = {}
        for run in ctx.runs_of(algo):
            hit = first_reaching(run, column, ADOPTION_FRACTION)
            out[algo][str(run.seed)] = None if math.isnan(hit) else hit
    return out


def _eval_figure(ctx: FigureContext, key: str, stem: str, algos: list[str], title: str) -> FigureOutput:
    scenario = ctx.runs_of(algos[0])[0].eval_scenario if algos else "E10"
    x_max = comparison_budget(ctx, algos)[0] if key == "fig15" else math.inf
    adoption = {algo: {seed: (v if v is not None and v <= x_max else None) for seed, v in seeds.items()}
                for algo, seeds in adoption_steps(ctx, algos).items()}  # markers inside the drawn range only
    meta = {"hline": ADOPTION_FRACTION, "hline_label": f"adoption condition: {ADOPTION_FRACTION:.0%} of the channel",
            "adoption_json": json.dumps(adoption)}
    return _band_figure(ctx, key, stem, algos, lambda a: _eval_column(ctx, a),
                        f"fraction of the channel reached in {scenario} (-)", title, meta, draw=draw_eval_figure)


def draw_eval_figure(data_path, png_path, size: tuple[float, float]) -> None:
    """Mean +- std evaluation fractions, the 95 % line and each seed's adoption point (triangles)."""
    table = read_table(data_path)
    fig, ax = figure_grid(*size)
    _draw_bands(ax, table)
    ax.axhline(float(table.meta["hline"]), color="k", ls="--", lw=0.9, label=table.meta["hline_label"])
    adoption = json.loads(table.meta["adoption_json"])
    for algo, seeds in adoption.items():
        hits = [v for v in seeds.values() if v is not None]
        if hits:
            ax.plot(hits, [float(table.meta["hline"])] * len(hits), "v", color=algo_colour(algo), ms=7,
                    label=f"{algo_label(algo)}: first evaluation >= 95 % ({len(hits)} of {len(seeds)} seeds)")
        else:
            ax.plot([], [], " ", label=f"{algo_label(algo)}: no seed reached 95 %")
    ax.set_ylim(-0.02, 1.05)
    ax.set_ylabel(table.meta["ylabel"])
    ax.legend(loc="lower right")
    _finish(fig, [ax], table.meta["caption"], png_path)


def fig15_eval_fraction(ctx: FigureContext) -> FigureOutput:
    """Fig. 15: fraction of the channel reached by the periodic greedy evaluation in E10, with the 95 % line."""
    return _eval_figure(ctx, "fig15", "fig15_eval_fraction", ctx.available(COMPARISON),
                        "Fraction of the channel reached by the periodic greedy evaluation (paper Fig. 15)")


# ------------------------------------------------------------------ beyond the paper
def fig24_learning_all(ctx: FigureContext) -> FigureOutput:
    """Beyond the paper: reward and episode length of every segment-episode learner, side by side."""
    algos = ctx.available(SEGMENT_LEARNERS)
    if not algos:
        raise MissingInputError("fig24: no learner run is loaded")
    stem = "fig24_learning_all"
    title = ("Learning curves of every learner (beyond the paper): reward and episode length, 100-episode moving "
             "averages; the autopilot's search transits are in fig26")
    caption = f"{title}. {ctx.training_caption(algos)}"
    columns: dict[str, list] = {"panel": [], "algo": [], "env_steps": [], "mean": [], "std": [], "n_seeds": []}
    for panel, column in (("reward", "reward_mean_100"), ("episode_length", "episode_len_mean_100")):
        part = _long_table(ctx, algos, lambda a, c=column: c)
        columns["panel"] += [panel] * len(part["algo"])
        for key, values in part.items():
            columns[key] += values
    meta = {"figure": stem, "caption": caption, "ylabel_reward": "accumulated reward per episode (-)",
            "ylabel_episode_length": EPISODE_LENGTH_LABEL}
    return ctx.table_figure("fig24", stem, columns, meta, draw_fig24)


def draw_fig24(data_path, png_path) -> None:
    table = read_table(data_path)
    fig, axes = figure_grid(*SIZES["fig24"], ncols=2)
    for ax, panel in zip(axes, ("reward", "episode_length"), strict=True):
        _draw_bands(ax, table.where("panel", panel))
        ax.set_ylabel(table.meta[f"ylabel_{panel}"])
        ax.legend(loc="best")
    _finish(fig, list(axes), table.meta["caption"], png_path)


def fig25_eval_fraction_all(ctx: FigureContext) -> FigureOutput:
    """Beyond the paper: the E10 evaluation of every learner (FQI, Q-learning, autopilot next to Ape-X and PPO)."""
    algos = ctx.available(ALL_LEARNERS)
    if not algos:
        raise MissingInputError("fig25: no learner run is loaded")
    return _eval_figure(ctx, "fig25", "fig25_eval_fraction_all", algos,
                        "Periodic greedy evaluation of every learner (beyond the paper)")


def fig26_autopilot_search(ctx: FigureContext) -> FigureOutput:
    """Beyond the paper: the autopilot's cross-entropy gains search (scores) and its E10 evaluation."""
    runs = ctx.runs_of("autopilot")
    stem = "fig26_autopilot_search"
    title = ("Autopilot gains search (beyond the paper): objective = fraction reached - margin shortfall - rudder "
             "changes penalty, mean over the training scenarios")
    caption = f"{title}. {ctx.training_caption(['autopilot'])}"
    columns: dict[str, list] = {"series": [], "env_steps": [], "mean": [], "std": [], "n_seeds": []}
    for series in ("best_score", "generation_best_score", "generation_mean_score", runs[0].eval_column):
        agg = aggregate(runs, series)
        columns["series"] += [series] * len(agg["env_steps"])
        for key in ("env_steps", "mean", "std", "n_seeds"):
            columns[key] += agg[key].tolist()
    meta = {"figure": stem, "caption": caption, "eval_series": runs[0].eval_column,
            "eval_scenario": runs[0].eval_scenario}
    return ctx.table_figure("fig26", stem, columns, meta, draw_fig26)


def draw_fig26(data_path, png_path) -> None:
    table = read_table(data_path)
    fig, (left, right) = figure_grid(*SIZES["fig26"], ncols=2)
    styles = {"best_score": ("k", "best so far"), "generation_best_score": ("tab:brown", "generation best"),
              "generation_mean_score": ("tab:gray", "generation mean")}
    for series, (colour, label) in styles.items():
        rows = table.where("series", series)
        left.plot(rows["env_steps"], rows["mean"], color=colour, label=label, drawstyle="steps-post")
        left.fill_between(rows["env_steps"], rows["mean"] - rows["std"], rows["mean"] + rows["std"], color=colour,
                          alpha=0.2, lw=0, step="post")
    left.set_ylabel("search objective (-)")
    left.legend(loc="lower right")
    rows = table.where("series", table.meta["eval_series"])
    right.plot(rows["env_steps"], rows["mean"], color=algo_colour("autopilot"), label="best gains, greedy")
    right.fill_between(rows["env_steps"], rows["mean"] - rows["std"], rows["mean"] + rows["std"],
                       color=algo_colour("autopilot"), alpha=0.2, lw=0)
    right.axhline(ADOPTION_FRACTION, color="k", ls="--", lw=0.9, label=f"{ADOPTION_FRACTION:.0%} of the channel")
    right.set_ylim(-0.02, 1.05)
    right.set_ylabel(f"fraction of the channel reached in {table.meta['eval_scenario']} (-)")
    right.legend(loc="lower right")
    _finish(fig, [left, right], table.meta["caption"], png_path)


def fig27_wall_time(ctx: FigureContext) -> FigureOutput:
    """Beyond the paper: training wall time and throughput of every run, per learner."""
    algos = ctx.available(ALL_LEARNERS)
    if not algos:
        raise MissingInputError("fig27: no learner run is loaded")
    import os
    import platform

    stem = "fig27_training_wall_time"
    columns: dict[str, list] = {"algo": [], "seed": [], "run_dir": [], "env_steps": [], "wall_s": [],
                                "experiences_per_s": []}
    for algo in algos:
        for run in ctx.runs_of(algo):
            columns["algo"].append(algo)
            columns["seed"].append(run.seed)
            columns["run_dir"].append(str(run.run_dir))
            columns["env_steps"].append(run.env_steps)
            columns["wall_s"].append(run.wall_s)
            columns["experiences_per_s"].append(run.env_steps / run.wall_s if run.wall_s > 0 else math.nan)
    machine = f"{platform.node()}, {os.cpu_count()} CPU cores, {platform.processor() or platform.machine()}"
    caption = (f"Training wall time per learner (beyond the paper), evaluations included; machine: {machine}. "
               f"{ctx.training_caption(algos)}")
    return ctx.table_figure("fig27", stem, columns, {"figure": stem, "caption": caption}, draw_fig27)


def draw_fig27(data_path, png_path) -> None:
    table = read_table(data_path)
    fig, axes = figure_grid(*SIZES["fig27"], ncols=2)
    algos = table.unique("algo")
    for ax, column, ylabel in ((axes[0], "wall_s", "training wall time (s)"),
                               (axes[1], "experiences_per_s", "throughput (experiences per s)")):
        for k, algo in enumerate(algos):
            values = table.where("algo", algo)[column]
            ax.bar(k, float(np.mean(values)), yerr=float(np.std(values)), color=algo_colour(algo), alpha=0.8,
                   capsize=4)
            ax.plot(np.full(len(values), k), values, "k.", ms=4)
            steps = table.where("algo", algo)["env_steps"]
            text = f"{np.mean(steps):,.0f} exp." if column == "wall_s" else f"{np.mean(values):,.0f}/s"
            ax.annotate(text, (k, float(np.mean(values))), textcoords="offset points", xytext=(0, 4), ha="center",
                        fontsize=7)
        ax.set_xticks(range(len(algos)), [algo_label(a) for a in algos], rotation=15, fontsize=7)
        ax.set_ylabel(ylabel)
        ax.set_xlabel("learner (bar: mean over seeds, +- 1 std; dots: runs)")
    axes[1].set_yscale("log")
    fig.suptitle(_wrap(table.meta["caption"]), fontsize=8)
    save_figure(fig, png_path)
