"""``navsim figures``: regenerate the paper's figures and the results table (parse, call, print)."""

from __future__ import annotations

import sys

import click

from cli.errors import interrupts_as_keyboard_interrupt, reports_errors


@click.command("figures")
@click.option("--profile", type=click.Choice(["quick", "session", "paper-core", "paper"]), default="quick",
              show_default=True,
              help="quick: tiny smoke-test budgets (minutes); session: Ape-X DQN, PPO, SB3 DQN and SB3 PPO 3 seeds "
                   "x 1e6 experiences, one seed of each baseline (about 1 h on 2 cores; the committed outputs); "
                   "paper-core: Ape-X DQN and PPO 3 trials x 6e6 experiences as the paper, one seed of each "
                   "baseline (hours); paper: the same with 3 seeds of each baseline")
@click.option("--runs", "runs_dir", type=click.Path(file_okay=False), default=None,
              help="run directories, one per learner and seed [runs/figures-PROFILE]")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="figures, data files and README.md [session, paper-core, paper: paper_figures/output/; "
                   "quick: runs/figures-quick/figures]")
@click.option("--only", default=None, help="comma-separated figures to draw, e.g. fig13,fig16 (and/or readme)")
@click.option("--plan", "plan_only", is_flag=True, help="print the runs to train and the time estimate, then exit")
@click.option("--tune", is_flag=True,
              help="run the tuning sweep (paper_figures/tuning.py: candidates scored on the training scenarios "
                   "only, held-out seeds) into RUNS/tuning and write the profile's record, "
                   "paper_figures/tuning_record_PROFILE.json (session: tuning_record.json), then exit")
@reports_errors
def figures(profile: str, runs_dir: str | None, out_dir: str | None, only: str | None, plan_only: bool,
            tune: bool) -> None:
    """Train the missing runs, evaluate, and draw the paper's figures (figNN_<subject>.png + data)."""
    from paper_figures.figures import make_figures

    try:
        with interrupts_as_keyboard_interrupt():
            if tune:
                from paper_figures.figures import get_profile
                from paper_figures.profiles import default_runs_dir
                from paper_figures.tuning import run_sweep

                chosen = get_profile(profile)
                run_sweep(chosen, runs_dir or default_runs_dir(chosen), log=click.echo)
                return
            report = make_figures(profile, runs_dir=runs_dir, out_dir=out_dir, only=only, log=click.echo,
                                  plan_only=plan_only)
    except KeyboardInterrupt:
        click.echo("interrupted: finished runs, checkpoints and figures are kept; rerun the same command to "
                   "resume", err=True)
        sys.exit(130)
    if plan_only:
        return
    timing = ", ".join(f"{k} {v:.1f} s" for k, v in report.seconds.items())
    click.echo(f"{len(report.outputs)} figure(s) in {report.out_dir}; {len(report.trained)} run(s) trained; {timing}")
