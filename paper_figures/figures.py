"""``navsim figures``: train what is missing, evaluate, and draw every figure of the paper's experiments.

:func:`make_figures` is the whole command: pick the figures (``only``), plan the runs they need under the
runs folder (``<runs>/<algo>-s<seed>``; finished runs are reused untouched, see
:mod:`paper_figures.figure_runs`), print the time estimate, train the missing runs, evaluate the first
Ape-X seed's policy in E08 and the eight unseen scenarios (cached, :mod:`paper_figures.transits`), draw
each figure from the data file it writes beside it, and write ``README.md`` with the paper's claims next
to ours (:mod:`paper_figures.results`, written by :mod:`paper_figures.results_readme`).

Files are named by the paper's numbering, ``figNN_<subject>.png`` with ``figNN_<subject>.csv`` or
``.npz``; figures 24-27 are beyond the paper (every learner side by side, the autopilot's search,
training wall time).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from channels.errors import NavsimError
from navsim.files import DirectoryLock
from navsim.output_dirs import Layout, directory_state, refuse_unless_accepted, write_marker
from paper_figures import fig_channel, fig_training, fig_transit
from paper_figures.context import FigureContext, FigureOutput
from paper_figures.figure_runs import Log, RunPlan, estimates, load_run, plan_runs, train_missing
from paper_figures.profiles import PROFILES, Profile, default_out_dir, default_runs_dir, estimate_lines
from paper_figures.transits import SEED_STEM, ensure_transits

README_KEY = "readme"
ALL = ("apex-dqn", "ppo", "sb3-dqn", "sb3-ppo", "fqi", "q-learning", "autopilot")
COMPARISON = ("apex-dqn", "ppo", "sb3-dqn", "sb3-ppo")


class FiguresError(NavsimError):
    """Bad figure selection or profile."""


@dataclass(frozen=True)
class FigureSpec:
    """One figure: its key, file stem, what it needs and the function that computes, saves and draws it.

    ``runs``: learners whose every seed it needs; ``transits``: whether it needs the evaluated transits.
    ``stem`` may hold ``{scenario}`` (the profile's transit scenario, E08).
    """

    key: str
    stem: str
    subject: str
    paper: bool
    make: Callable[[FigureContext], FigureOutput]
    size_in: tuple[float, float]
    runs: tuple[str, ...] = ()
    transits: bool = False

    def file_stem(self, profile: Profile) -> str:
        return self.stem.format(scenario=profile.transit_scenario)


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("fig05", "fig05_partitions", "channel partitions", True, fig_channel.fig05_partitions,
               fig_channel.SIZES["fig05"]),
    FigureSpec("fig06", "fig06_reward_rot", "reward term for rate_of_turn, K = 1 and 10", True,
               fig_channel.fig06_reward_rot, fig_channel.SIZES["fig06"]),
    FigureSpec("fig09", "fig09_channel", "the channel", True, fig_channel.fig09_channel, fig_channel.SIZES["fig09"]),
    FigureSpec("fig11", "fig11_currents", "flood and ebb currents with the wind", True, fig_channel.fig11_currents,
               fig_channel.SIZES["fig11"]),
    FigureSpec("fig12", "fig12_epsilon", "exploration epsilon", True, fig_training.fig12_epsilon,
               fig_training.SIZES["fig12"], runs=ALL),
    FigureSpec("fig13", "fig13_reward", "average accumulated reward, Ape-X vs PPO", True, fig_training.fig13_reward,
               fig_training.SIZES["fig13"], runs=COMPARISON),
    FigureSpec("fig14", "fig14_episode_length", "average episode length, Ape-X vs PPO", True,
               fig_training.fig14_episode_length, fig_training.SIZES["fig14"], runs=COMPARISON),
    FigureSpec("fig15", "fig15_eval_fraction", "fraction of the channel reached in E10", True,
               fig_training.fig15_eval_fraction, fig_training.SIZES["fig15"], runs=COMPARISON),
    FigureSpec("fig16", "fig16_trajectory_{scenario}", "trajectory in E08", True, fig_transit.fig16_trajectory,
               fig_transit.SIZES["fig16"], transits=True),
    FigureSpec("fig17", "fig17_margin_distance_{scenario}", "minimum distance to the margins in E08", True,
               fig_transit.fig17_margin_distance, fig_transit.SIZES["fig17"], transits=True),
    FigureSpec("fig18", "fig18_heading_cog_{scenario}", "heading, course over ground, channel orientation in E08",
               True, fig_transit.fig18_heading_cog, fig_transit.SIZES["fig18"], transits=True),
    FigureSpec("fig19", "fig19_rudder_{scenario}", "rudder commanded vs effective in E08", True,
               fig_transit.fig19_rudder, fig_transit.SIZES["fig19"], transits=True),
    FigureSpec("fig20", "fig20_sog_{scenario}", "speed over ground in E08", True, fig_transit.fig20_sog,
               fig_transit.SIZES["fig20"], transits=True),
    FigureSpec("fig21", "fig21_wind_variants", "E08 with the Table 4 wind changes", True,
               fig_transit.fig21_wind_variants, fig_transit.SIZES["fig21"], transits=True),
    FigureSpec("fig22", "fig22_other_scenarios", "F05, E10, E05, E06", True, fig_transit.fig22_other_scenarios,
               fig_transit.SIZES["fig22"], transits=True),
    FigureSpec("fig23", "fig23_margin_distance_unseen", "distance to the margins, eight unseen scenarios", True,
               fig_transit.fig23_margin_distance_unseen, fig_transit.SIZES["fig23"], transits=True),
    FigureSpec("fig24", "fig24_learning_all", "learning curves of every learner", False,
               fig_training.fig24_learning_all, fig_training.SIZES["fig24"], runs=ALL),
    FigureSpec("fig25", "fig25_eval_fraction_all", "E10 evaluation of every learner", False,
               fig_training.fig25_eval_fraction_all, fig_training.SIZES["fig25"], runs=ALL),
    FigureSpec("fig26", "fig26_autopilot_search", "the autopilot's gains search", False,
               fig_training.fig26_autopilot_search, fig_training.SIZES["fig26"], runs=("autopilot",)),
    FigureSpec("fig27", "fig27_training_wall_time", "training wall time per learner", False,
               fig_training.fig27_wall_time, fig_training.SIZES["fig27"], runs=ALL),
)
FIGURE_KEYS = tuple(s.key for s in FIGURES)


def _recognise_figures(directory: Path) -> bool:
    """A figures directory made before the marker: it holds a figure of this module (``figNN_<subject>.png``)."""
    return any(p.is_file() for p in Path(directory).glob("fig[0-9][0-9]_*.png"))


#: What a figures directory holds: the figures and their data files, the README and the cached transits
#: (:mod:`paper_figures.transits`). Nothing is ever cleared in it; a file of another name is never written.
FIGURES_LAYOUT = Layout("figures directory", ("fig[0-9][0-9]_*", "README.md", "evaluation.csv", "evaluation.json",
                                              "evaluation.npz", "evaluation_seed[0-9]*.csv",
                                              "evaluation_seed[0-9]*.json", "evaluation_seed[0-9]*.npz"),
                        recognise=_recognise_figures)


def check_figures_dir(out_dir: Path) -> None:
    """Refuse a figures directory that navsim did not make (not empty, no marker, not the figures' names only):
    its README.md and files of the figures' names would be replaced."""
    state = directory_state(out_dir, FIGURES_LAYOUT)
    refuse_unless_accepted(out_dir, FIGURES_LAYOUT, state, FiguresError,
                           "a new or empty directory, or one navsim made")


@dataclass
class FiguresReport:
    """What a call did: runs planned and trained, figures drawn, the README, timings."""

    profile: str
    runs_dir: Path
    out_dir: Path
    plans: list[RunPlan] = field(default_factory=list)
    trained: list[RunPlan] = field(default_factory=list)
    outputs: list[FigureOutput] = field(default_factory=list)
    readme: Path | None = None
    seconds: dict[str, float] = field(default_factory=dict)


def caption_of(data_path: Path) -> str:
    """The caption saved in a figure's data file (empty when it has none)."""
    from paper_figures.data_io import read_npz, read_table

    if data_path.suffix == ".csv":
        return read_table(data_path).meta.get("caption", "")
    if data_path.suffix == ".npz":
        return str(read_npz(data_path)[1].get("caption", ""))
    return ""


def get_profile(profile: Profile | str) -> Profile:
    if isinstance(profile, Profile):
        return profile
    if profile not in PROFILES:
        raise FiguresError(f"unknown profile {profile!r}; known: {', '.join(PROFILES)}")
    return PROFILES[profile]


def select(only: str | Iterable[str] | None) -> tuple[list[FigureSpec], bool]:
    """The figures named in ``only`` (``fig13``, ``fig13_reward`` or ``13``; ``readme``) and whether the README
    is wanted; None or empty: everything."""
    if only is None:
        return list(FIGURES), True
    names = [n.strip() for n in (only.split(",") if isinstance(only, str) else only) if n.strip()]
    if not names:
        return list(FIGURES), True
    chosen, readme = set(), False
    for name in names:
        low = name.lower()
        if low == README_KEY:
            readme = True
            continue
        key = f"fig{int(low):02d}" if low.isdigit() else low.split("_")[0]
        if key not in FIGURE_KEYS:
            raise FiguresError(f"unknown figure {name!r}; known: {', '.join(FIGURE_KEYS)}, {README_KEY}")
        chosen.add(key)
    return [s for s in FIGURES if s.key in chosen], readme


def needed_runs(profile: Profile, specs: Iterable[FigureSpec], readme: bool) -> list[tuple[str, int]]:
    """(algo, seed) pairs the selection needs, restricted to the profile's learners."""
    algos: set[str] = set()
    pairs: set[tuple[str, int]] = set()
    transits = False
    for spec in specs:
        algos.update(spec.runs)
        transits |= spec.transits
    if readme:
        algos.update(profile.algo_names)
        transits = True
    for plan in profile.algos:
        if plan.algo in algos:
            pairs.update((plan.algo, s) for s in plan.seeds)
    if transits:
        first = profile.plan_for(profile.evaluation_algo)
        pairs.add((first.algo, first.seeds[0]))
    return sorted(pairs)


def make_figures(profile: Profile | str = "quick", *, runs_dir: str | Path | None = None,
                 out_dir: str | Path | None = None, only: str | Iterable[str] | None = None,
                 log: Log = print, plan_only: bool = False) -> FiguresReport:
    """Train what is missing, evaluate, draw the selected figures and write the README (see module doc)."""
    profile = get_profile(profile)
    runs_dir = Path(runs_dir) if runs_dir else default_runs_dir(profile)
    out_dir = Path(out_dir) if out_dir else default_out_dir(profile)
    specs, readme = select(only)
    report = FiguresReport(profile.name, runs_dir, out_dir)
    t0 = time.perf_counter()
    wanted = needed_runs(profile, specs, readme)
    report.plans = plan_runs(profile, runs_dir, wanted)
    todo = [p for p in report.plans if p.status != "finished"]
    log(f"profile {profile.name}: {profile.description}")
    log(f"runs in {runs_dir}: {len(report.plans) - len(todo)} finished, {len(todo)} to train; figures to {out_dir}")
    if todo:
        search = [runs_dir, runs_dir / "tuning", Path("runs")]  # the tuning runs share the chosen settings
        for line in estimate_lines(profile, estimates(profile, report.plans, search)):
            log(line)
    if plan_only:
        return report
    check_figures_dir(out_dir)  # before hours of training: a directory navsim did not make is refused
    report.trained = train_missing(profile, report.plans, log)
    report.seconds["train"] = time.perf_counter() - t0

    # one writer; checked again under the lock, then a killed writer's leftovers (of the figures' names) removed
    with DirectoryLock(out_dir, what="figures directory", layout=FIGURES_LAYOUT,
                       check=lambda: check_figures_dir(out_dir)):
        write_marker(out_dir, FIGURES_LAYOUT)
        _evaluate_and_draw(profile, report, specs, readme, wanted, runs_dir, out_dir, log)
    report.seconds["total"] = time.perf_counter() - t0
    return report


def _evaluate_and_draw(profile: Profile, report: FiguresReport, specs: list[FigureSpec], readme: bool,
                       wanted: list[tuple[str, int]], runs_dir: Path, out_dir: Path, log: Log) -> None:
    """Load the runs, evaluate the transits and draw ``specs`` (and the README) into ``out_dir``."""
    t1 = time.perf_counter()
    ctx = FigureContext(profile=profile, out_dir=out_dir)
    for algo, seed in wanted:
        ctx.runs.setdefault(algo, []).append(load_run(profile, algo, seed, runs_dir))
    for runs in ctx.runs.values():
        runs.sort(key=lambda r: r.seed)
        for r in runs:
            if r.config_drift:
                log(f"note: {r.run_dir} was trained with settings that differ from the profile now: "
                    f"{'; '.join(r.config_drift)}")
    if ctx.runs:
        ctx.channel_name = next(iter(ctx.runs.values()))[0].channel
    if readme or any(s.transits for s in specs):
        first = profile.plan_for(profile.evaluation_algo)
        run = next(r for r in ctx.runs[first.algo] if r.seed == first.seeds[0])
        ctx.transits = ensure_transits(run.run_dir, run.label, profile.evaluation_scenarios, out_dir,
                                       dt=profile.eval_dt, log=log)
        ctx.channel_name = ctx.transits.channel
        if readme:  # the transit claims judge every seed's final policy
            ctx.seed_transits = [ctx.transits] + [
                ensure_transits(r.run_dir, r.label, profile.evaluation_scenarios, out_dir, dt=profile.eval_dt,
                                log=log, stem=SEED_STEM.format(seed=r.seed))
                for r in ctx.runs[first.algo] if r.seed != first.seeds[0]]
    report.seconds["evaluate"] = time.perf_counter() - t1

    t2 = time.perf_counter()
    for spec in specs:
        output = spec.make(ctx)
        expected = spec.file_stem(profile)
        if output.png.stem != expected:  # pragma: no cover - a registry/function naming mismatch
            raise FiguresError(f"{spec.key} wrote {output.png.name}, expected {expected}.png")
        report.outputs.append(output)
        log(f"  {output.png}  ({output.data.name})")
    if readme:
        from paper_figures.results_readme import write_readme

        drawn = {o.key for o in report.outputs}
        for spec in FIGURES:  # embed the figures of earlier calls that are present in out_dir
            png = out_dir / f"{spec.file_stem(profile)}.png"
            if spec.key not in drawn and png.is_file():
                data = next((p for p in (png.with_suffix(".csv"), png.with_suffix(".npz")) if p.is_file()), png)
                report.outputs.append(FigureOutput(spec.key, png, data, caption_of(data)))
        report.readme = write_readme(ctx, report.outputs, FIGURES, out_dir / "README.md")
        log(f"  {report.readme}")
    report.seconds["draw"] = time.perf_counter() - t2

