"""The frozen generalisation benchmark (issue 30): channel files written once, read back unchanged.

:func:`write_suite` draws the channels (generated layouts of the reserved seed, each given a dredged trench of
its own depth and bank slope, two of them a quay or a pier from a depth grid, plus copies of the built-in
channels) and the conditions, and writes them with a manifest (``suite.toml``: seed, feasibility radius, the
code commit, every file's SHA-256). :func:`load_suite` reads that directory and refuses any file whose digest
differs from the manifest's, so no later change of the generator, the physics or a built-in channel moves the
suite. The committed suite is ``channels/data/benchmark`` (docs/general_pilot.md, "The frozen suite").
"""

from __future__ import annotations

import hashlib
import math
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import channels
from channels.errors import NavsimError
from channels.generate import (
    GeneratedChannel,
    Trench,
    bathymetry_table,
    generate_channels,
    varied_trench,
    with_bathymetry,
)
from channels.loader import channel_from_document, load_channel
from channels.model import Channel
from channels.scenarios import Scenario
from navsim.env.pool import RESERVED_SEED, generator_settings
from navsim.vessels import load_vessel

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: where the committed suite lives
SUITE_DIR = Path(channels.__file__).resolve().parent / "data" / "benchmark"
MANIFEST = "suite.toml"
#: the generator seed of the suite's layouts; no training pool may draw from it (navsim.env.pool refuses it)
SUITE_SEED = RESERVED_SEED
#: generated trench channels (their depths and slopes: channels.generate.varied_trench), and the h/T of the quay
#: and pier channels
TRENCH_COUNT = 20
STRUCTURE_DEPTH_TO_DRAFT = 1.2
#: the quay and pier stretches: on the first leg's straight, from this far after the entrance, this long (m);
#: the quay face and the pier this far outside the margin (m); the pier this wide (m); land 3 m above datum
STRETCH_START_M = 300.0
QUAY_LENGTH_M, PIER_LENGTH_M = 900.0, 600.0
FACE_GAP_M = 25.0
QUAY_DEPTH_M, PIER_WIDTH_M = 300.0, 40.0
LAND_ELEVATION_M = 3.0
GRID_STEP_M, GRID_MARGIN_M = 20.0, 300.0
BUILT_IN_CHANNELS = ("porto-sudeste", "s-curve")
#: paper Tables 3/4 (ebb with a north wind, flood with a west wind, 20 kn), and beyond the training pool's
#: ranges (navsim.env.pool.PoolSettings: currents to 1.5 kn, winds to 30 kn)
IN_RANGE = (Scenario("in-E04", "ebb", 0.4, 20.0, 0.0), Scenario("in-E10", "ebb", 1.0, 20.0, 0.0),
            Scenario("in-F07", "flood", 0.7, 20.0, 270.0), Scenario("in-F10", "flood", 1.0, 20.0, 270.0))
BEYOND_RANGE = (Scenario("out-E18", "ebb", 1.8, 35.0, 0.0), Scenario("out-E20", "ebb", 2.0, 35.0, 0.0),
                Scenario("out-F18", "flood", 1.8, 35.0, 270.0), Scenario("out-F20", "flood", 2.0, 35.0, 270.0))

#: the general pilot's validation set (channels/data/validation): the pool's validation seed
#: (navsim.env.pool.PoolSettings.validation_seed), 30 trenches + a quay + a pier, in-range conditions only
VALIDATION_DIR = SUITE_DIR.parent / "validation"
VALIDATION_SEED = 2
VALIDATION_TRENCHES = 30
#: written before any pilot it chooses was trained (issue 30, item 3)
SELECTION_RULE = """
Of the training seeds of one recipe, ship the one with the highest safe-success rate (navsim.evaluation.
transit_success and a minimum margin of at least half a beam) over the validation set's 32 channels x 4 in-range
conditions = 128 transits, in the restricted-water physics, dt 0.1 s, the latest checkpoint. Ties: the larger
median minimum margin; then the fewer rudder commands per minute; then the lower seed. The frozen benchmark
(channels/data/benchmark) is never used to choose.
"""
#: how the rudder set (or a rudder-use reward term) of the general pilot's recipe is chosen (issue 30, item 4);
#: written before the paper-set candidate was trained
RECIPE_RULE = """
Of candidate recipes that differ only in the rudder set or a rudder-use reward term, each trained with the same
seeds, choose the one with the highest median over those seeds of the share of the validation set's 128
transits that are both safe (as in the seed rule) and within the campaign's default rudder acceptance
(channels.campaign.Acceptance: peak |rudder| <= 20 deg, mean |rudder| <= 15 deg, <= 4 commands per minute).
Ties: the higher median safe-success rate; then the fewer rudder levels. The chosen recipe's seed is then shipped
by the seed rule. Candidates: the hard-over set (pilot v2) and the paper set, extended observation, the rest of
the recipe unchanged.
"""


class SuiteFileError(NavsimError):
    """The frozen suite's directory does not match its manifest."""


@dataclass(frozen=True)
class SuiteChannel:
    """A channel of the suite and what makes it hard."""

    channel: Channel
    kind: str  # trench | quay | pier | built-in
    sharpest_bend_deg: float
    min_radius_m: float
    width_m: float
    depth_to_draft: float


@dataclass(frozen=True)
class FrozenSuite:
    channels: tuple[SuiteChannel, ...]
    conditions: dict[str, tuple[Scenario, ...]]
    #: the manifest's [suite] table (vessel, seed, radius, commit, ...)
    meta: dict
    #: SHA-256 of the manifest (hex): names the suite in every output
    digest: str


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# ---- writing (once) ------------------------------------------------------------------------------------------
_STAMP = "Frozen into the generalisation benchmark by navsim.benchmark_suite (issue 30), with a [bathymetry] table."
_DEPTH_NOTE = "the benchmark's [bathymetry]"


def _with_trench(toml: str, trench: Trench, notes: str, extra: dict | None = None) -> str:
    return with_bathymetry(toml, bathymetry_table(trench, notes, extra), trench.dredged_m, _STAMP, _DEPTH_NOTE)


def _first_straight_m(g: GeneratedChannel) -> float:
    """Length (m) of the first leg's straight, from the entrance to the first bend's tangent point."""
    leg = float(np.hypot(*(g.pis[1] - g.pis[0])))
    return leg - g.radii_m[0] * math.tan(math.radians(abs(g.deflections_deg[0])) / 2.0)


def _grid_with_structure(channel: Channel, g: GeneratedChannel, kind: str) -> tuple[np.ndarray, ...]:
    """The channel's parametric trench on a GRID_STEP_M grid with land added: a quay (land from FACE_GAP_M
    outside the starboard margin, QUAY_DEPTH_M deep, then the overbank again) or a pier (PIER_WIDTH_M wide,
    FACE_GAP_M outside the port margin, water behind), along the first leg."""
    from navsim.fields.bathymetry import channel_depth_field

    field = channel_depth_field(channel)
    xs = field.x0 + field.dx * np.arange(field.nx)
    ys = field.y0 + field.dy * np.arange(field.ny)
    gx, gy = np.meshgrid(xs, ys)
    e = (g.pis[1] - g.pis[0]) / np.hypot(*(g.pis[1] - g.pis[0]))
    along = (gx - g.pis[0][0]) * e[0] + (gy - g.pis[0][1]) * e[1]
    across = (gx - g.pis[0][0]) * e[1] - (gy - g.pis[0][1]) * e[0]  # + starboard
    half = 0.5 * g.width_m
    depth = field.values[..., 0].copy()
    if kind == "quay":
        stretch = (along >= STRETCH_START_M) & (along <= STRETCH_START_M + QUAY_LENGTH_M)
        band = (across >= half + FACE_GAP_M) & (across <= half + FACE_GAP_M + QUAY_DEPTH_M)
    else:
        stretch = (along >= STRETCH_START_M) & (along <= STRETCH_START_M + PIER_LENGTH_M)
        band = (across <= -(half + FACE_GAP_M)) & (across >= -(half + FACE_GAP_M + PIER_WIDTH_M))
    depth[stretch & band] = -LAND_ELEVATION_M
    return xs, ys, depth


def write_suite(out_dir: Path, *, vessel: str = "suezmax", turning_radius_m: float | None = None,
                commit: str = "unknown", seed: int = SUITE_SEED, trench_count: int = TRENCH_COUNT,
                built_ins: bool = True, conditions: dict[str, tuple[Scenario, ...]] | None = None,
                selection_rule: str | None = None) -> Path:
    """Write the suite (``trench_count`` trenches, a quay and a pier of generator ``seed``; the built-in channels
    when ``built_ins``; ``conditions``: default in and beyond range) into the empty or new directory ``out_dir``;
    returns the manifest's path. A validation set records the ``selection_rule`` it will judge by."""
    from navsim.maneuvers import steady_turning_radius_m

    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()):
        raise SuiteFileError(f"{out_dir}: not empty; the suite is written once, into a new directory")
    out_dir.mkdir(parents=True, exist_ok=True)
    ship = load_vessel(vessel)
    radius = steady_turning_radius_m(vessel) if turning_radius_m is None else float(turning_radius_m)
    made, rejected = generate_channels(seed, trench_count + 12, generator_settings(vessel, radius))
    trenches, spare = made[:trench_count], made[trench_count:]
    structured = [g for g in spare if _first_straight_m(g) >= STRETCH_START_M + QUAY_LENGTH_M + 300.0][:2]
    if len(structured) < 2:
        raise SuiteFileError("fewer than two spare layouts with a first straight long enough for a quay")
    entries = []
    for i, g in enumerate(trenches):
        t = varied_trench(seed, g.index, i, ship.draft_m)
        note = (f"benchmark trench: h/T {t.depth_to_draft:g} for {ship.name}, 1:{t.bank_slope:g} banks to a "
                f"{t.outside_m:g} m overbank")
        (out_dir / f"{g.name}.toml").write_text(_with_trench(g.toml, t, note), encoding="utf-8")
        entries.append({"file": f"{g.name}.toml", "kind": "trench", "depth_to_draft": t.depth_to_draft,
                        "sharpest_bend_deg": g.sharpest_bend_deg, "min_radius_m": g.min_radius_m,
                        "width_m": g.width_m})
    for g, kind in zip(structured, ("quay", "pier"), strict=True):
        dredged = round(STRUCTURE_DEPTH_TO_DRAFT * ship.draft_m, 1)
        t = Trench(dredged, dredged - 8.0, 5.0, STRUCTURE_DEPTH_TO_DRAFT)
        name = f"gen-s{seed}-{kind}"
        note = (f"benchmark {kind}: h/T {t.depth_to_draft:g}, 1:5 banks to an 8 m shallower overbank, and "
                + ("a quay face 25 m outside the starboard margin, 900 m long, backed by 300 m of land" if kind ==
                   "quay" else "a 40 m pier 25 m outside the port margin, 600 m long, water behind it"))
        renamed = g.toml.replace(f'name = "{g.name}"', f'name = "{name}"', 1)
        trench = _with_trench(renamed, t, note, {"grid_resolution_m": GRID_STEP_M, "grid_margin_m": GRID_MARGIN_M})
        xs, ys, depth = _grid_with_structure(channel_from_document(tomllib.loads(trench)), g, kind)
        np.savez_compressed(out_dir / f"{name}.npz", x=xs, y=ys, depth=depth.astype(np.float32))
        text = _with_trench(renamed, t, note, {"grid": f"{name}.npz", "variable": "depth"})
        (out_dir / f"{name}.toml").write_text(text, encoding="utf-8")
        entries.append({"file": f"{name}.toml", "grid": f"{name}.npz", "kind": kind,
                        "depth_to_draft": t.depth_to_draft, "sharpest_bend_deg": g.sharpest_bend_deg,
                        "min_radius_m": g.min_radius_m, "width_m": g.width_m, "layout": g.name})
    for name in BUILT_IN_CHANNELS if built_ins else ():
        built = load_channel(name)
        shutil.copyfile(built.path, out_dir / Path(built.path).name)
        bends = built.bends
        entries.append({"file": Path(built.path).name, "kind": "built-in",
                        "depth_to_draft": round(built.depth_spec.dredged_depth_m / ship.draft_m, 3),
                        "sharpest_bend_deg": max((abs(b.deflection_deg) for b in bends), default=0.0),
                        "min_radius_m": min((b.radius_m for b in bends if b.radius_m > 0), default=0.0),
                        "width_m": built.min_width_m})
    conditions = conditions or {"in_range": IN_RANGE, "beyond_range": BEYOND_RANGE}
    return _write_manifest(out_dir, entries, vessel=ship.name, radius=radius, rejected=rejected, commit=commit,
                           seed=seed, conditions=conditions, selection_rule=selection_rule)


def _scenario_line(s: Scenario) -> str:
    return (f'  {{ name = "{s.name}", tide = "{s.tide}", current_kn = {s.current_speed_kn:g}, '
            f"wind_kn = {s.wind_speed_kn:g}, wind_from_deg = {s.wind_from_deg:g} }},")


def _write_manifest(out_dir: Path, entries: list[dict], *, vessel: str, radius: float, rejected: int,
                    commit: str, seed: int, conditions: dict[str, tuple[Scenario, ...]],
                    selection_rule: str | None) -> Path:
    lines = ["# A frozen channel suite (issue 30): written once by navsim.benchmark_suite.write_suite; never",
             "# regenerated. The files below are the suite; navsim refuses one whose SHA-256 differs.", "",
             "[suite]", f'vessel = "{vessel}"', f"generator_seed = {seed}",
             f"turning_radius_m = {radius:.1f}", f"rejected_candidates = {rejected}",
             f'written_at_commit = "{commit}"']
    if selection_rule:
        lines.append(f'selection_rule = """\n{selection_rule.strip()}\n"""')
    lines += ["", "[conditions]"]
    for key, scenarios in conditions.items():
        lines += [f"{key} = ["] + [_scenario_line(s) for s in scenarios] + ["]"]
    for entry in entries:
        lines += ["", "[[channel]]"]
        for key, value in entry.items():
            lines.append(f'{key} = "{value}"' if isinstance(value, str) else f"{key} = {round(float(value), 3)!r}")
        lines.append(f'sha256 = "{sha256(out_dir / entry["file"])}"')
        if "grid" in entry:
            lines.append(f'grid_sha256 = "{sha256(out_dir / entry["grid"])}"')
    path = out_dir / MANIFEST
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


# ---- reading --------------------------------------------------------------------------------------------------
def _checked(directory: Path, name: str, expected: str) -> Path:
    path = directory / name
    if not path.is_file():
        raise SuiteFileError(f"{path}: missing from the frozen suite")
    if sha256(path) != expected:
        raise SuiteFileError(f"{path}: changed since the suite was frozen (SHA-256 {sha256(path)[:12]}..., the "
                             f"manifest records {expected[:12]}...); the suite is never edited")
    return path


def load_suite(directory: Path = SUITE_DIR) -> FrozenSuite:
    """The suite of ``directory`` (default: the committed one), every file checked against the manifest."""
    directory = Path(directory)
    manifest = directory / MANIFEST
    if not manifest.is_file():
        raise SuiteFileError(f"{manifest}: no suite manifest")
    doc = tomllib.loads(manifest.read_text(encoding="utf-8"))
    out = []
    for entry in doc["channel"]:
        path = _checked(directory, entry["file"], entry["sha256"])
        if "grid" in entry:
            _checked(directory, entry["grid"], entry["grid_sha256"])
        out.append(SuiteChannel(load_channel(path), entry["kind"], float(entry["sharpest_bend_deg"]),
                                float(entry["min_radius_m"]), float(entry["width_m"]),
                                float(entry["depth_to_draft"])))
    conditions = {key: tuple(Scenario(c["name"], c["tide"], float(c["current_kn"]), float(c["wind_kn"]),
                                      float(c["wind_from_deg"])) for c in rows)
                  for key, rows in doc["conditions"].items()}
    return FrozenSuite(tuple(out), conditions, dict(doc["suite"]), sha256(manifest))


def main() -> None:  # pragma: no cover - run once, by hand
    import argparse

    from navsim.provenance import code_commit

    parser = argparse.ArgumentParser(description="write a frozen channel suite (once)")
    parser.add_argument("--write", required=True, type=Path, help="a new directory")
    parser.add_argument("--validation", action="store_true",
                        help="the general pilot's validation set: seed VALIDATION_SEED, no built-ins, in range")
    args = parser.parse_args()
    if args.validation:
        print(write_suite(args.write, commit=code_commit(), seed=VALIDATION_SEED, trench_count=VALIDATION_TRENCHES,
                          built_ins=False, conditions={"in_range": IN_RANGE}, selection_rule=SELECTION_RULE))
    else:
        print(write_suite(args.write, commit=code_commit()))


if __name__ == "__main__":  # pragma: no cover
    main()
