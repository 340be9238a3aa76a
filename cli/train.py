"""``navsim train``, ``navsim evaluate`` and ``navsim algos``: parse, call algorithms.runner, print."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import click

from channels.errors import NavsimError
from cli.errors import INTERRUPTED_EXIT_CODE, interrupts_as_keyboard_interrupt, reports_errors


def _parse_sets(values: tuple[str, ...]) -> dict[str, str]:
    out = {}
    for item in values:
        if "=" not in item:
            raise NavsimError(f"--set expects key=value, got {item!r}")
        key, value = item.split("=", 1)
        out[key.strip()] = value.strip()
    return out


def _command_line(ctx: click.Context) -> str:
    """The `navsim train` command as given (options in a fixed order; --out as given), for meta.json."""
    import shlex

    words = ["navsim", "train"]
    flags = {"algo": "--algo", "scenarios": "--scenarios", "channel": "--channel", "vessel": "--vessel",
             "steps": "--steps",
             "seed": "--seed", "config_file": "--config", "backend": "--backend", "ray_address": "--ray-address",
             "actors": "--actors", "out": "--out"}
    for key, flag in flags.items():
        value = ctx.params.get(key)
        if value is not None:
            words += [flag, str(value)]
    for item in ctx.params.get("sets") or ():
        words += ["--set", item]
    if ctx.params.get("force"):
        words.append("--force")
    return shlex.join(words)


@click.command("algos")
def algos() -> None:
    """List the registered learners."""
    from algorithms.registry import available

    for name, description in sorted(available().items()):
        click.echo(f"{name:<12} {description}")


@click.command("train")
@click.option("--algo", default=None, help="learner name (see `navsim algos`); with --resume, the run's own")
@click.option("--scenarios", default=None, help="comma-separated training scenarios [E04,E08,F04,F08]")
@click.option("--channel", default=None, help="built-in channel name or channel file [porto-sudeste]")
@click.option("--vessel", default=None,
              help="built-in vessel name or vessel TOML file [suezmax]; a file is copied into the run (vessel.toml)")
@click.option("--steps", type=int, default=None, help="budget in environment steps (experiences) [6e6]")
@click.option("--seed", type=int, default=None, help="seed of environments and learner [0]")
@click.option("--set", "sets", multiple=True, help="key=value for the learner's or the run's settings")
@click.option("--config", "config_file", type=click.Path(dir_okay=False), help="TOML with [run] and [algo_config]")
@click.option("--out", type=click.Path(file_okay=False), default=None, help="run directory [runs/ALGO-sSEED-TIME]")
@click.option("--resume", "resume_dir", type=click.Path(file_okay=False), default=None, help="continue this run")
@click.option("--force", is_flag=True, help="overwrite an existing run directory")
@click.option("--backend", type=click.Choice(["local", "ray"]), default=None, help="Ape-X actors: local or ray")
@click.option("--ray-address", default=None, help="Ray cluster address (auto or HOST:PORT)")
@click.option("--actors", type=int, default=None, help="Ape-X actor processes (Ray actors with --backend ray)")
@reports_errors
def train(algo, scenarios, channel, vessel, steps, seed, sets, config_file, out, resume_dir, force, backend,
          ray_address, actors) -> None:
    """Train a learner on the segmented-episode environment (defaults: the paper's IV-D training).

    The ship: --vessel NAME|FILE (or --set vessel=..., [run] vessel = ... in --config; default the paper's
    suezmax). A vessel FILE is copied into the run directory (RUN/vessel.toml) and the run sails that copy, so
    resume and evaluate work after the original is moved or edited."""
    try:
        _train(algo, scenarios, channel, vessel, steps, seed, sets, config_file, out, resume_dir, force, backend,
               ray_address, actors)
    except KeyboardInterrupt:  # before the trainer took the signals over: imports, settings, the lock, the learner
        if resume_dir:
            click.echo(f"interrupted before the run continued: {resume_dir} is as it was; resume with: navsim train "
                       f"--resume {resume_dir}", err=True)
        else:
            click.echo("interrupted before the run started: give the same command again", err=True)
        sys.exit(INTERRUPTED_EXIT_CODE)


def _train(algo, scenarios, channel, vessel, steps, seed, sets, config_file, out, resume_dir, force, backend,
           ray_address, actors) -> None:
    from algorithms.runner import load_run_config, resolve_config
    from algorithms.runner import train as run_training

    settings = _parse_sets(sets)
    for key, value in (("backend", backend), ("ray_address", ray_address), ("actor_processes", actors)):
        if value is not None:
            settings[key] = str(value)
    if actors is not None and "n_actors" not in settings:
        from algorithms.shared_settings import SHARED_N_ACTORS

        settings["n_actors"] = str(max(SHARED_N_ACTORS, actors))  # at least one logical actor per process
    if resume_dir:
        ignored = [name for name, value in (("--scenarios", scenarios), ("--channel", channel), ("--seed", seed),
                                            ("--set", settings or None), ("--config", config_file), ("--out", out))
                   if value]
        if ignored:
            raise NavsimError(f"--resume continues a run with its saved settings; {', '.join(ignored)} cannot "
                              f"change them (only --steps can extend the budget)")
        resolved = load_run_config(Path(resume_dir))
        if algo is not None and resolved.algo != algo:
            raise NavsimError(f"--algo {algo} does not match the run: {resume_dir} is a {resolved.algo!r} run "
                              f"(leave --algo out to resume it)")
        if vessel is not None:
            _check_same_vessel(vessel, resolved.run.vessel, resume_dir)
        if steps is not None:
            from algorithms.settings import apply_settings

            resolved.run = apply_settings(resolved.run, {"steps": steps})
        target = Path(resume_dir)
    else:
        if algo is None:
            raise NavsimError("--algo is required for a new run (see `navsim algos`), or --resume DIR to continue one")
        overrides = {"scenarios": scenarios, "channel": channel, "vessel": vessel, "steps": steps, "seed": seed}
        resolved = resolve_config(algo, config_file=config_file, settings=settings, overrides=overrides)
        target = Path(out) if out else Path("runs") / f"{algo}-s{resolved.run.seed}-{time.strftime('%Y%m%d-%H%M%S')}"
    with interrupts_as_keyboard_interrupt():
        result = run_training(resolved, target, force=force, resume=bool(resume_dir),
                              command=None if resume_dir else _command_line(click.get_current_context()))
    if result.interrupted:
        click.echo(_interrupted_line(result), err=True)
        sys.exit(INTERRUPTED_EXIT_CODE)
    click.echo(f"finished: {result.iterations} iterations, {result.env_steps:,} env steps in {result.wall_s:.1f} s; "
               f"last eval fraction {result.last_eval_fraction:.3f}; run directory {result.run_dir}")


def _interrupted_line(result) -> str:
    """What an interrupted ``train`` says: what was kept and the command that continues it."""
    where = result.run_dir
    if not result.resumable:
        return (f"interrupted while {where} was being prepared: nothing to resume; give the same command again "
                f"(with --force if it refuses the directory)")
    resume = f"resume with: navsim train --resume {where}"
    if result.resume_iteration is None:
        return (f"interrupted after {result.iterations} iterations, before the first checkpoint: nothing to keep; "
                f"{resume} (it starts the run again from its first iteration)")
    if result.resume_iteration != result.iterations:
        return (f"interrupted after {result.iterations} iterations: the last checkpoint in {where} is at iteration "
                f"{result.resume_iteration} (the resume repeats the iterations after it); {resume}")
    return (f"interrupted after {result.iterations} iterations, {result.env_steps:,} env steps: checkpoint saved in "
            f"{where}; {resume}")


def _check_same_vessel(given: str, run_vessel: str, run_dir: str) -> None:
    """``--vessel`` with ``--resume``: accepted only when it is the run's own ship (the same particulars)."""
    from navsim.vessels import load_vessel

    ours = load_vessel(run_vessel)
    if load_vessel(given) != ours:
        raise NavsimError(f"--vessel {given} does not match the run: {run_dir} sails {ours.name!r} "
                          f"({_vessel_label(run_vessel)}); a resumed run keeps its ship (leave --vessel out)")


def _vessel_label(vessel: str) -> str:
    """A vessel setting as a user reads it: a built-in name, or the vessel file's path."""
    from algorithms.run_config import is_vessel_file

    return f"file {vessel}" if is_vessel_file(vessel) else f"built-in {vessel}"


def _navsim_version() -> str | None:
    """The installed navsim's version (what a run's meta.json records), None when it is not installed."""
    import importlib.metadata as md

    try:
        return md.version("navsim")
    except md.PackageNotFoundError:
        return None


@click.command("evaluate")
@click.argument("run_dir", required=False, type=click.Path(file_okay=False))
@click.option("--pilot", default=None, help="a shipped pilot instead of RUN_DIR (see `navsim pilots list`)")
@click.option("--scenarios", default=None, help="comma-separated scenarios [the run's eval scenario]")
@click.option("--dt", type=float, default=0.1, show_default=True, help="integration step (s)")
@click.option("--checkpoint", type=click.Path(dir_okay=False), default=None, help="a checkpoint file [latest]")
@click.option("--json", "as_json", is_flag=True)
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None, help="draw the tracks")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="series dir [RUN/eval, or eval-PILOT with --pilot]")
@click.option("--continuous", is_flag=True, help="continuous rudder (the autopilot only) instead of the 5 levels")
@click.option("--channel", default=None, help="built-in channel name or channel file [the run's channel]")
@click.option("--vessel", default=None,
              help="built-in vessel name or vessel TOML file to sail the policy on [the ship it was trained on]")
@click.option("--set", "sets", multiple=True,
              help="the physics: physics=paper|restricted [restricted, whatever the policy was trained in], or one "
                   "term, e.g. bank_effect=false: depth_field, very_shallow_factors, bank_effect, squat, "
                   "shallow_resistance, grounding")
@reports_errors
def evaluate(run_dir, pilot, scenarios, dt, checkpoint, as_json, plot_path, out_dir, continuous, channel, vessel,
             sets) -> None:
    """Run a trained policy (RUN_DIR or --pilot NAME) through the full channel and report per-scenario results.

    The ship is the one the policy was trained on, or --vessel NAME|FILE (a pilot trained on one ship sailing
    another); the JSON report (each scenario's ``vessel``) and OUT/evaluation.json record which ship sailed.

    The physics is the default (every restricted-water term and grounding on) unless --set says otherwise, whatever
    the policy was trained in; the first line names it, and warns when it is not the default or not the training's;
    OUT/evaluation.json records every term (``physics``)."""
    from channels.loader import load_channel
    from cli.pilots import policy_source, pool_warning
    from navsim.env.pool import GENERATED
    from navsim.evaluation import evaluate_policy
    from navsim.files import atomic_write_text
    from navsim.provenance import code_commit
    from navsim.vessels import load_vessel
    from paper_figures.style import image_output

    if plot_path:
        image_output(plot_path)  # a named error for a plot matplotlib cannot write, before any transit
    source = policy_source(run_dir, pilot, checkpoint)
    learner, resolved = source.learner, source.resolved
    physics = source.physics(sets)
    vessel = vessel or resolved.run.vessel
    ship = load_vessel(vessel)  # a named one-line error for an unknown name or a bad file
    trained = load_vessel(resolved.run.vessel)
    if channel:
        channel = load_channel(channel)  # any channel file: a named error if bad
    elif resolved.run.channel == GENERATED:
        raise NavsimError("this policy was trained on generated channels: name the channel to sail with --channel "
                          "NAME|FILE")
    else:
        channel = resolved.run.channel
    names = [s.strip() for s in scenarios.split(",")] if scenarios else [resolved.run.eval_scenario]
    if continuous:
        policy = learner.continuous_policy()  # NoContinuousPolicyError for the learners with levels only
        result = evaluate_policy(policy.act, channel, names, dt=dt, seed=resolved.run.seed, vessel=ship,
                                 action_mode="continuous", action_interval_s=policy.interval_s,
                                 rudder_change_deg=policy.rudder_change_deg, observation=source.observation,
                                 rudder_set=source.rudder_set, **physics.env_kwargs())
    else:
        result = evaluate_policy(lambda obs: learner.act(obs, explore=False), channel, names, dt=dt,
                                 seed=resolved.run.seed, vessel=ship, observation=source.observation,
                                 rudder_set=source.rudder_set, **physics.env_kwargs())
    default_out = Path(run_dir) / "eval" if run_dir else Path(f"eval-{pilot}")
    target = Path(out_dir) if out_dir else default_out
    result.save(target)
    keys = ("fraction_reached", "collided", "min_margin_distance_m", "max_drift_deg", "rudder_changes", "min_ukc_m",
            "limited_steps")
    report = {s.scenario: {k: getattr(s, k) for k in keys} | {"reason": s.reason, "success": s.success,
                                                               "rudder_changes_per_min": s.rudder_changes_per_min,
                                                               "mean_abs_rudder_deg": s.mean_abs_rudder_deg}
              for s in result.summaries}
    for r in report.values():
        r["vessel"] = ship.name
        r["physics"] = physics.name
    notice = "\n".join(line for line in (physics.notice(source.label), pool_warning(source, channel)) if line)
    atomic_write_text(target / "evaluation.json", json.dumps(
        {"policy": source.label, "vessel": ship.name, "vessel_setting": vessel, "trained_vessel": trained.name,
         "channel": getattr(channel, "name", channel), "dt": dt, "physics": physics.record(), "notice": notice,
         "navsim_version": _navsim_version(), "code_commit": code_commit(), "scenarios": report}, indent=2))
    if plot_path:
        from paper_figures.tracks import plot_tracks

        plot_tracks(result, channel, plot_path)
    if as_json:
        if "WARNING" in notice:
            click.echo(notice, err=True)  # stdout stays one JSON document; each scenario names its physics
        click.echo(json.dumps(report, indent=2))
        return
    click.echo(notice)
    click.echo(f"vessel {ship.name}" + ("" if ship == trained else f" (the policy was trained on {trained.name})"))
    click.echo(f"{'scenario':<10} {'fraction':>8} {'collided':>8} {'min margin m':>12} {'max drift':>9} "
               f"{'rudder chg':>10} {'min UKC m':>9} {'reason':>14}")
    for name, r in report.items():
        ukc = "n/a" if r["min_ukc_m"] is None else f"{r['min_ukc_m']:.2f}"
        click.echo(f"{name:<10} {r['fraction_reached']:>8.3f} {str(r['collided']):>8} "
                   f"{r['min_margin_distance_m']:>12.1f} {r['max_drift_deg']:>9.2f} {r['rudder_changes']:>10d} "
                   f"{ukc:>9} {r['reason']:>14}")
    if any(r["min_ukc_m"] is None for r in report.values()):
        click.echo(f"min UKC n/a: the {physics.name} physics computes no under-keel clearance (every restricted-water "
                   f"term off); --set physics=restricted computes it")
    limited = {name: r["limited_steps"] for name, r in report.items() if r["limited_steps"]}
    if limited:
        counts = ", ".join(f"{name}: {n}" for name, n in limited.items())
        click.echo(f"note: integration steps with a restricted-water input limited to its range of validity: {counts}")
