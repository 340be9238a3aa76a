"""``navsim pilots``: the shipped pretrained pilots (list, show, export); and the one rule every command that
sails a policy uses to pick it: a training run directory or ``--pilot NAME``, not both."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click

from channels.errors import NavsimError
from cli.errors import reports_errors


@dataclass
class PolicySource:
    """The learner a command sails, its run settings, a label and an identity for resume keys."""

    learner: Any
    resolved: Any
    label: str
    policy_id: str
    run_dir: Path | None  # None for a shipped pilot

    @property
    def observation(self) -> str:
        return self.resolved.run.observation

    @property
    def rudder_set(self) -> str:
        return self.resolved.run.rudder_set

    def physics(self, sets: tuple[str, ...] = ()):
        """The :class:`algorithms.run_config.StudyPhysics` a study sails: the default physics (every restricted-water
        term and grounding on) whatever the policy was trained in, changed with ``--set physics=paper|restricted``
        or ``--set NAME=true|false``; it notes the training run's physics."""
        return physics_from_sets(sets, self.resolved.run)


def physics_from_sets(sets: tuple[str, ...], trained=None):
    """:func:`algorithms.run_config.study_physics` of ``--set key=value`` strings (``trained``: the policy's run
    settings, or None)."""
    from algorithms.run_config import study_physics

    values = {}
    for item in sets:
        key, sep, value = item.partition("=")
        if not sep:
            raise NavsimError(f"--set expects key=value, got {item!r}")
        values[key.strip()] = value.strip()
    return study_physics(trained, values)


def policy_source(run_dir: str | None, pilot: str | None, checkpoint: str | None = None) -> PolicySource:
    """``RUN_DIR`` (its latest or the given checkpoint) or the shipped pilot ``--pilot NAME``: exactly one."""
    from algorithms.pilots import WEIGHTS_FILE, load_pilot
    from algorithms.runner import load_policy

    if bool(run_dir) == bool(pilot):
        raise NavsimError("give a training run directory (RUN_DIR) or --pilot NAME (see `navsim pilots list`), "
                          "not both" if run_dir else "give a training run directory (RUN_DIR) or --pilot NAME "
                          "(see `navsim pilots list`)")
    if pilot:
        if checkpoint:
            raise NavsimError("--checkpoint picks a checkpoint of a training run; a pilot has one set of weights")
        learner, resolved, info = load_pilot(pilot)
        digest = hashlib.sha256((info.directory / WEIGHTS_FILE).read_bytes()).hexdigest()[:16]
        return PolicySource(learner, resolved, f"pilot {pilot} ({resolved.algo})", f"pilot:{pilot}#{digest}", None)
    learner, resolved = load_policy(run_dir, checkpoint)
    ckpt = Path(checkpoint) if checkpoint else Path(run_dir) / "checkpoints" / "latest.pt"
    policy_id = f"{Path(run_dir).resolve()}#{hashlib.sha256(ckpt.read_bytes()).hexdigest()[:16]}"
    return PolicySource(learner, resolved, f"{run_dir} ({resolved.algo})", policy_id, Path(run_dir))


def pool_warning(source: PolicySource, channel) -> str:
    """A warning when ``channel`` (a Channel, name or file) has bends tighter than any in the generated pool the
    policy was trained on; '' otherwise (or for a policy trained on a named channel)."""
    from channels.loader import load_channel
    from navsim.env.pool import bends_tighter_than_the_pool

    pool = source.resolved.run.pool_settings()
    if pool is None:
        return ""
    channel = load_channel(channel) if isinstance(channel, (str, Path)) else channel
    tight = bends_tighter_than_the_pool(channel, pool)
    if not tight:
        return ""
    bends = ", ".join(f"{i + 1} (radius {channel.bends[i].radius_m:.0f} m)" for i in tight)
    hint = ("; a pilot with hard-over levels turns tighter (navsim pilots list)" if source.rudder_set == "paper"
            else "")
    return (f"WARNING: {source.label} was trained on channels whose bends a ship turning on {pool.turning_radius_m:.0f}"
            f" m can follow (channels.generate.is_navigable); {channel.min_width_m:.0f} m wide, bend(s) {bends} of "
            f"{channel.name} are tighter than any it trained on{hint}")


@click.group("pilots")
def pilots() -> None:
    """Shipped pretrained pilots: use one with --pilot NAME in evaluate, campaign and bench generalization."""


@pilots.command("list")
@click.option("--json", "as_json", is_flag=True)
@reports_errors
def list_pilots(as_json) -> None:
    """The shipped pilots: name, learner, observation set, weights size, description."""
    from algorithms.pilots import available

    found = available()
    if as_json:
        click.echo(json.dumps([{"name": p.name, "algo": p.algo, "observation": p.observation,
                                "weights_bytes": p.weights_bytes, "description": p.description,
                                "command": p.command, **p.details} for p in found.values()], indent=2))
        return
    if not found:
        click.echo("no pilots shipped")
        return
    click.echo(f"{'name':<12} {'algo':<10} {'observation':<11} {'rudder set':<10} {'weights':>8}  description")
    for p in found.values():
        click.echo(f"{p.name:<12} {p.algo:<10} {p.observation:<11} {p.details.get('rudder_set', 'paper'):<10} "
                   f"{p.weights_bytes / 1024:>6.1f} kB  {p.description}")


@pilots.command("show")
@click.argument("name")
@reports_errors
def show_pilot(name) -> None:
    """A pilot's description, training command and recorded figures."""
    from algorithms.pilots import get_pilot

    p = get_pilot(name)
    click.echo(f"{p.name}: {p.description}")
    click.echo(f"learner {p.algo}, observation set {p.observation}, weights {p.weights_bytes:,} bytes in {p.directory}")
    click.echo(f"trained with: {p.command}")
    for key, value in p.details.items():
        click.echo(f"  {key}: {value}")


@pilots.command("export")
@click.argument("run_dir", type=click.Path(file_okay=False, exists=True))
@click.option("--name", required=True, help="the pilot's name")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False), help="the pilot folder to write")
@click.option("--checkpoint", default="best", show_default=True, help="latest, best, adopted or a checkpoint file")
@click.option("--description", default="", help="one line on what the pilot is for")
@click.option("--command", "command", default=None, help="the training command [the run's meta.json]")
@click.option("--force", is_flag=True, help="replace a pilot folder that exists")
@reports_errors
def export(run_dir, name, out_dir, checkpoint, description, command, force) -> None:
    """Make a pilot folder (weights only, config, training command) from a training run."""
    from algorithms.pilots import export_pilot

    out = export_pilot(run_dir, out_dir, name=name, description=description or f"exported from {run_dir}",
                       checkpoint=checkpoint, command=command, force=force)
    click.echo(f"pilot {name!r} written to {out}")
