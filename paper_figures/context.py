"""What every figure function receives: the profile, the loaded runs, the transits and the output folder."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from channels.errors import NavsimError
from paper_figures.data_io import write_npz, write_table
from paper_figures.figure_runs import RunData
from paper_figures.profiles import Profile
from paper_figures.style import algo_label
from paper_figures.transits import TransitData


class MissingInputError(NavsimError):
    """A figure needs runs or transits that the context does not hold."""


@dataclass(frozen=True)
class FigureOutput:
    """One drawn figure: its key (``fig13``), the PNG and the data file it was drawn from."""

    key: str
    png: Path
    data: Path
    caption: str


@dataclass
class FigureContext:
    """Inputs of the figure functions. ``runs``: learner -> its runs in seed order."""

    profile: Profile
    out_dir: Path
    runs: dict[str, list[RunData]] = field(default_factory=dict)
    transits: TransitData | None = None
    #: the final policy of every seed of the evaluation learner, in seed order (the first is ``transits``)
    seed_transits: list[TransitData] = field(default_factory=list)
    channel_name: str = "porto-sudeste"
    vessel_name: str = "suezmax"

    def runs_of(self, algo: str) -> list[RunData]:
        runs = self.runs.get(algo, [])
        if not runs:
            raise MissingInputError(f"no finished {algo} run is loaded")
        return runs

    def available(self, algos: tuple[str, ...]) -> list[str]:
        """Those of ``algos`` with at least one loaded run, in the given order."""
        return [a for a in algos if self.runs.get(a)]

    def all_transits(self) -> list[TransitData]:
        """Every seed's transits (the transit claims); only ``transits`` where the other seeds were not evaluated."""
        if self.seed_transits:
            return list(self.seed_transits)
        return [] if self.transits is None else [self.transits]

    def require_transits(self) -> TransitData:
        if self.transits is None:
            raise MissingInputError("the transits (E08 and the unseen scenarios) were not evaluated")
        return self.transits

    @functools.cached_property
    def channel(self):
        from channels.loader import load_channel

        return load_channel(self.channel_name)

    @functools.cached_property
    def vessel(self):
        from navsim.vessels import load_vessel

        return load_vessel(self.vessel_name)

    def path(self, stem: str, suffix: str) -> Path:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        return self.out_dir / f"{stem}{suffix}"

    def table_figure(self, key: str, stem: str, columns: Mapping, meta: dict, draw: Callable,
                     *draw_args) -> FigureOutput:
        """The end of a figure function: write ``columns`` to ``<stem>.csv``, draw ``<stem>.png`` from that file with
        ``draw(data, png, *draw_args)``; the caption is ``meta["caption"]``."""
        return self._drawn(key, stem, write_table(self.path(stem, ".csv"), columns, meta), meta, draw, draw_args)

    def npz_figure(self, key: str, stem: str, arrays: Mapping, meta: dict, draw: Callable,
                   *draw_args) -> FigureOutput:
        """As :meth:`table_figure`, with the arrays written to ``<stem>.npz``."""
        return self._drawn(key, stem, write_npz(self.path(stem, ".npz"), arrays, meta), meta, draw, draw_args)

    def _drawn(self, key: str, stem: str, data: Path, meta: dict, draw: Callable, draw_args: tuple) -> FigureOutput:
        png = self.path(stem, ".png")
        draw(data, png, *draw_args)
        return FigureOutput(key, png, data, meta["caption"])

    def training_caption(self, algos: list[str]) -> str:
        """What was trained: seeds and experiences per learner, scenarios and channel, the profile."""
        parts, scenarios, channels = [], set(), set()
        for algo in algos:
            runs = self.runs.get(algo, [])
            if not runs:
                continue
            steps = sorted({r.env_steps for r in runs})
            steps_text = f"{steps[0]:,}" if len(steps) == 1 else f"{steps[0]:,}-{steps[-1]:,}"
            seeds = ",".join(str(r.seed) for r in runs)
            parts.append(f"{algo_label(algo)}: {len(runs)} seed(s) ({seeds}) x {steps_text} exp.")
            for r in runs:
                scenarios.add(", ".join(r.scenarios))
                channels.add(r.channel)
        where = f"trained on {' / '.join(sorted(scenarios))} ({', '.join(sorted(channels))})" if scenarios else ""
        return "; ".join(parts) + (f"; {where}" if where else "") + f"; profile {self.profile.name}"

    def transit_caption(self) -> str:
        t = self.require_transits()
        return (f"policy {t.policy_label}, full channel at dt = {t.dt:g} s, greedy; profile {self.profile.name}")
