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


@vessels.command("new")
@click.option("--out", "out_path", required=True, type=click.Path(dir_okay=False), help="the vessel .toml to write")
@click.option("--name", required=True, help="the ship's name (letters, digits, - or _)")
@click.option("--like", default=None, help="take the main particulars (only) of a library ship or vessel file")
@click.option("--length-m", type=float, default=None, help="length between perpendiculars L_pp (m)")
@click.option("--beam-m", type=float, default=None, help="beam B (m)")
@click.option("--draft-m", type=float, default=None, help="mean draft T, even keel (m)")
@click.option("--block-coeff", type=float, default=None, help="block coefficient C_b")
@click.option("--propeller-diameter-m", type=float, default=None, help="propeller diameter D_P (m)")
@click.option("--displacement-m3", type=float, default=None, help="displaced volume (m^3) [C_b L B T]")
@click.option("--loa-m", type=float, default=None, help="length overall (m) [L_pp x the parent's L_oa/L_pp]")
@click.option("--xg-m", type=float, default=None, help="centre of gravity, + forward of midship (m) [0]")
@click.option("--rudder-area-m2", type=float, default=None, help="movable rudder area (m^2) [DNV rule]")
@click.option("--rudder-span-m", type=float, default=None, help="rudder span H_R (m) [the parent's aspect ratio]")
@click.option("--design-speed-kn", type=float, default=None, help="service speed (kn) [14]")
@click.option("--method", type=click.Choice(["scaled", "kijima"]), default="scaled", show_default=True,
              help="linear hull terms: the parent's scaled by Kijima 1990 ratios, or Kijima 1990's own")
@click.option("--parent", default=None, help="ship the other coefficients come from [kvlcc2 if C_b >= 0.75, else kcs]")
@click.option("--channel-depth-m", type=float, default=None,
              help="depth the fixed shaft speed is set for [19, or deep water when h/T < 1.1 there]")
@click.option("--channel-speed-mps", type=float, default=None,
              help="speed the fixed shaft speed gives there [4.0, or the design speed in deep water]")
@click.option("--force", is_flag=True, help="replace an existing file")
@reports_errors
def new_command(out_path, name, like, length_m, beam_m, draft_m, block_coeff, propeller_diameter_m, displacement_m3,
                loa_m, xg_m, rudder_area_m2, rudder_span_m, design_speed_kn, method, parent, channel_depth_m,
                channel_speed_mps, force) -> None:
    """Estimate a vessel file from main particulars (Kijima et al. 1990 and a parent ship; see
    navsim/vessels/regression.py). Every estimated value names its formula in a comment."""
    import dataclasses
    from pathlib import Path

    from navsim.fields.grid import KNOT_MPS
    from navsim.vessels import load_vessel
    from navsim.vessels.regression import Particulars, estimate_vessel_toml, particulars_of, write_vessel

    given = {"lpp_m": length_m, "beam_m": beam_m, "draft_m": draft_m, "block_coefficient": block_coeff,
             "propeller_diameter_m": propeller_diameter_m, "displacement_m3": displacement_m3, "loa_m": loa_m,
             "xg_m": xg_m, "rudder_area_m2": rudder_area_m2, "rudder_span_m": rudder_span_m,
             "design_speed_mps": None if design_speed_kn is None else design_speed_kn * KNOT_MPS}
    given = {k: v for k, v in given.items() if v is not None}
    if like is not None:
        particulars = dataclasses.replace(particulars_of(load_vessel(like)), **given)
    else:
        required = {"lpp_m": "--length-m", "beam_m": "--beam-m", "draft_m": "--draft-m",
                    "block_coefficient": "--block-coeff", "propeller_diameter_m": "--propeller-diameter-m"}
        missing = [flag for key, flag in required.items() if key not in given]
        if missing:
            raise VesselFileError(f"missing {', '.join(missing)} (or --like NAME to start from a ship's particulars)")
        particulars = Particulars(**given)
    from navsim.files import check_not_input

    check_not_input(out_path, [v for v in (like, parent) if v and v.endswith(".toml")], "vessel file")
    text = estimate_vessel_toml(particulars, name=name, method=method, parent=parent,
                                channel_depth_m=channel_depth_m, channel_speed_mps=channel_speed_mps)
    write_vessel(Path(out_path), text, force=force)
    click.echo(f"wrote {out_path} ({method}; check it with `navsim vessels check {out_path}`)")


@vessels.command("validate")
@click.argument("vessel")
@click.option("--against", default=None, help="another model (name or file) to sail the same maneuvers")
@click.option("--published", default=None, help="published record to compare with [the ship's or --against's]")
@click.option("--speed-kn", type=float, default=None, help="approach speed (kn) [the published tests']")
@click.option("--json", "as_json", is_flag=True)
@reports_errors
def validate_command(vessel, against, published, speed_kn, as_json) -> None:
    """The 35 deg turn and 10/10, 20/20 zig-zags (deep water) next to published model tests and another model."""
    import json

    from navsim.ship_validation import validate_ship, validation_table

    speed, rows, source = validate_ship(vessel, speed_kn=speed_kn, against=against, published=published)
    if as_json:
        click.echo(json.dumps({"vessel": vessel, "against": against, "speed_kn": speed, "source": source,
                               "rows": [{"quantity": r.quantity, "simulated": r.simulated, "published": r.published,
                                         "reference": r.reference, "off_published": r.off_published,
                                         "off_reference": r.off_reference} for r in rows]}, indent=2))
        return
    click.echo(f"{vessel} at {speed:g} kn, deep water")
    click.echo(validation_table(vessel, rows, against=against, source=source))
