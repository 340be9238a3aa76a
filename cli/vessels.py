"""``navsim vessels list|show|check``: the ship library (parse, call, print; no logic here)."""

from __future__ import annotations

import click

from cli.errors import reports_errors
from navsim.errors import VesselFileError


@click.group("vessels")
def vessels() -> None:
    """The ship library: built-in vessels and vessel files (format: navsim/vessels/README.md)."""


@vessels.command("list")
@reports_errors
def list_command() -> None:
    """List the built-in vessels."""
    from navsim.vessels import list_vessels, load_vessel

    for name in list_vessels():
        v = load_vessel(name)
        click.echo(f"{name:<10} Lpp {v.lpp_m:6.1f} m  B {v.beam_m:5.1f} m  T {v.draft_m:5.2f} m  "
                   f"{v.displacement_m3:>9,.0f} m^3  {v.description}")


@vessels.command("show")
@click.argument("vessel")
@reports_errors
def show_command(vessel: str) -> None:
    """Every value of VESSEL (a built-in name or a vessel .toml), by section, and its findings."""
    from navsim.vessels import load_vessel, vessel_report

    click.echo(vessel_report(load_vessel(vessel), vessel))


@vessels.command("check")
@click.argument("file")
@reports_errors
def check_command(file: str) -> None:
    """Validate a vessel FILE (or built-in name): a named error for a bad field, then the consistency findings
    (exit 2 when there are any)."""
    from navsim.vessels import load_vessel, vessel_findings

    loaded = load_vessel(file)
    findings = vessel_findings(loaded)
    if findings:
        raise VesselFileError(f"{file}: " + "; ".join(findings))
    click.echo(f"{file}: ok ({loaded.name}: {loaded.description})")
