"""``navsim campaign``: a fast-time study campaign of a trained policy (navsim.campaign)."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import click

from channels.errors import NavsimError
from cli.errors import interrupts_as_keyboard_interrupt, reports_errors


@click.command("campaign")
@click.argument("run_dir", required=False, type=click.Path(file_okay=False))
@click.option("--pilot", default=None, help="a shipped pilot instead of RUN_DIR (see `navsim pilots list`)")
@click.option("--grid", "grid_file", required=True, type=click.Path(dir_okay=False),
              help="campaign TOML: condition grid, randomisation, acceptance criteria")
@click.option("--channel", default=None, help="built-in channel name or channel file [the run's channel]")
@click.option("--vessel", default=None,
              help="built-in vessel name or vessel TOML file [the campaign file's vessel, else the policy's ship]")
@click.option("--vessels-per-case", "vessels_per_case", type=int, default=None,
              help="randomised runs per condition [the campaign file's vessels_per_case]")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="output directory [RUN_DIR/campaign-NAME, or campaign-NAME with --pilot]")
@click.option("--checkpoint", type=click.Path(dir_okay=False), default=None, help="a checkpoint file [latest]")
@click.option("--force", is_flag=True, help="replace another campaign's results in the output directory")
@click.option("--no-report", is_flag=True, help="write the tables and tracks but not the report figures")
@click.option("--json", "as_json", is_flag=True, help="print the per-condition summary as JSON")
@click.option("--set", "sets", multiple=True,
              help="a physics setting, e.g. bank_effect=false [the run's]: depth_field, very_shallow_factors, "
                   "bank_effect, squat, shallow_resistance, grounding")
@reports_errors
def campaign(run_dir, pilot, grid_file, channel, vessel, vessels_per_case, out_dir, checkpoint, force, no_report,
             as_json, sets) -> None:
    """Sail every grid condition x N randomised runs of a policy (RUN_DIR or --pilot NAME) through the channel
    (batched, dt = 0.1 s) and report swept paths, margin distances, success rates, rudder use and drift against
    acceptance criteria.

    The ship: --vessel NAME|FILE, else the campaign file's [campaign] vessel when it names one, else the ship the
    policy was trained on; the manifest and report record it, and a directory holding another ship's results is
    refused.

    An interrupted campaign resumes: rerun the same command and finished chunks are skipped."""
    from channels.campaign import load_campaign
    from cli.pilots import policy_source
    from navsim.campaign import run_campaign, sailing_vessel
    from navsim.env.pool import GENERATED
    from navsim.vessels import load_vessel
    from paper_figures.campaign_report import write_report

    spec = load_campaign(grid_file)
    if vessels_per_case is not None:
        if vessels_per_case < 1:
            raise NavsimError(f"--vessels-per-case must be >= 1, got {vessels_per_case}")
        spec = spec.with_vessels_per_case(vessels_per_case)
    source = policy_source(run_dir, pilot, checkpoint)
    learner, resolved = source.learner, source.resolved
    physics = source.physics(sets)
    spec = dataclasses.replace(spec, vessel=sailing_vessel(spec, vessel, resolved.run.vessel))
    ship = load_vessel(spec.vessel)  # a named one-line error for an unknown name or a bad file
    if channel is None and resolved.run.channel == GENERATED:
        raise NavsimError("this policy was trained on generated channels: name the channel to study with --channel "
                          "NAME|FILE")
    default_out = Path(run_dir) / f"campaign-{spec.name}" if run_dir else Path(f"campaign-{spec.name}")
    out = Path(out_dir) if out_dir else default_out
    reset = getattr(learner, "reset_state", None)
    try:
        with interrupts_as_keyboard_interrupt():
            result = run_campaign(spec, lambda obs: learner.act(obs, explore=False),
                                  channel=channel or resolved.run.channel, out_dir=out, policy_id=source.policy_id,
                                  policy_label=source.label, reset_policy=reset, force=force,
                                  report=None if no_report else write_report, observation=source.observation,
                                  rudder_set=source.rudder_set, **physics)
    except KeyboardInterrupt:
        click.echo(f"interrupted: finished chunks are kept in {out}; rerun the same command to resume", err=True)
        sys.exit(130)
    if as_json:
        click.echo(json.dumps({"out_dir": str(result.out_dir), "vessel": ship.name, "runs": result.n_runs,
                               "chunks_run": result.chunks_run, "chunks_skipped": result.chunks_skipped,
                               "sim_wall_s": result.sim_wall_s, "wall_s": result.wall_s,
                               "conditions": result.conditions}, indent=2))
        return
    click.echo(f"vessel {ship.name}")
    click.echo(f"{'condition':<18} {'runs':>5} {'success %':>9} {'accept %':>9} {'P(d<acc)':>9} {'d p5 m':>7} "
               f"{'|rud| p50':>9} {'drift max':>9} {'UKC min m':>9}")
    for c in result.conditions:
        drift = max(c["max_drift_straight_max_deg"], c["max_drift_bend_max_deg"])
        click.echo(f"{c['condition']:<18} {c['runs']:>5} {100 * c['success_rate']:>9.1f} "
                   f"{100 * c['accepted_rate']:>9.1f} {c['p_below_acceptance']:>9.3f} {c['min_distance_p5_m']:>7.1f} "
                   f"{c['mean_abs_rudder_p50_deg']:>9.2f} {drift:>9.2f} {c['min_ukc_min_m']:>9.2f}")
    click.echo(f"{result.n_runs} runs; {result.chunks_run} chunk(s) simulated in {result.sim_wall_s:.1f} s, "
               f"{result.chunks_skipped} skipped (already done); total {result.wall_s:.1f} s; "
               f"results in {result.out_dir}")
