"""Generated channels: seeded random layouts for training a pilot on many channels and testing it on unseen ones.

2-6 straight legs of 0.8-5 km, circular bends of 10-90 deg and radius 3-15 ship lengths, one width of 3.5-6
beams, 19 m depth (paper IV-A), a synthetic flood/ebb pattern. Channel ``i`` of seed ``S`` depends only on
``(S, i)``. :func:`is_navigable` accepts a bend when ``R + W/2 - (B/2 + clearance) >= R_turn`` (a sufficient,
geometry-only condition): see docs/design_notes.md, "Generated channels".
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from channels.build_data import ARC_STEP_M, RouteSpec, render, route_centerline
from channels.errors import NavsimError
from channels.limits import MAX_GENERATED_CHANNELS, MAX_LINE_POINTS, MAX_SEED, check_count

__all__ = ["GeneratedChannel", "GeneratorSettings", "Trench", "generate_channels", "is_navigable", "tight_bends",
           "varied_trench", "with_bathymetry"]


class GeneratorError(NavsimError):
    """Bad generator settings (ranges, counts)."""


#: Current grid of a generated channel: 100 m spacing, 500 m beyond the channel's bounding box. Coarser than a
#: surveyed channel's 50 m / 1 km (the synthetic pattern varies over its 2.5 km decay length and 1 km fade), so
#: a training batch of hundreds of (channel, condition) grids stays small: a 30 km channel has ~0.1 M nodes.
GRID_RESOLUTION_M = 100.0
GRID_MARGIN_M = 500.0


@dataclass(frozen=True)
class GeneratorSettings:
    """Ranges of the random layouts (uniform draws) and the ship they are sized for."""

    n_legs: tuple[int, int] = (2, 6)  # straight legs, inclusive
    leg_length_m: tuple[float, float] = (800.0, 5000.0)
    deflection_deg: tuple[float, float] = (10.0, 90.0)  # bend angle, to either side
    radius_ship_lengths: tuple[float, float] = (3.0, 15.0)  # bend radius of the centerline, in ship lengths
    width_beams: tuple[float, float] = (3.5, 6.0)
    depth_m: float = 19.0  # the paper's dredged depth (IV-A)
    ship_length_m: float = 275.0  # Loa of the paper's Suezmax (navsim/vessels/suezmax.toml)
    ship_beam_m: float = 47.85  # beam of the paper's Suezmax
    #: steady turning radius of the ship with the pilot's largest rudder level, m (measured by the caller;
    #: 1,068 m for the Suezmax at 17.5 deg, 4 m/s, 19 m); 0 disables the feasibility check
    turning_radius_m: float = 1068.0
    #: clearance kept between the hull side and each margin in the feasibility check, in beams (0.5 beam:
    #: the paper's safe-distance criterion, IV-D)
    clearance_beams: float = 0.5
    #: straight length kept between two bends' tangent points on a leg, m
    min_straight_m: float = 200.0
    #: flood direction relative to the first leg's heading, deg (either sense), and the ebb's deviation from
    #: the reverse of the flood
    flood_offset_deg: tuple[float, float] = (0.0, 90.0)
    ebb_deviation_deg: tuple[float, float] = (0.0, 20.0)

    def check(self) -> None:
        pairs = {"n_legs": self.n_legs, "leg_length_m": self.leg_length_m, "deflection_deg": self.deflection_deg,
                 "radius_ship_lengths": self.radius_ship_lengths, "width_beams": self.width_beams,
                 "flood_offset_deg": self.flood_offset_deg, "ebb_deviation_deg": self.ebb_deviation_deg}
        for name, (lo, hi) in pairs.items():
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
                raise GeneratorError(f"generator setting {name}: need 0 <= low <= high, got ({lo}, {hi})")
        if self.n_legs[0] < 2:
            raise GeneratorError(f"generator setting n_legs: at least 2 legs, got {self.n_legs}")
        if not 0 < self.deflection_deg[1] < 180:
            raise GeneratorError(f"generator setting deflection_deg: bends must be below 180 deg, got "
                                 f"{self.deflection_deg}")
        for name in ("depth_m", "ship_length_m", "ship_beam_m"):
            if not getattr(self, name) > 0:
                raise GeneratorError(f"generator setting {name} must be > 0, got {getattr(self, name)}")
        if self.width_beams[0] * self.ship_beam_m <= self.ship_beam_m:
            raise GeneratorError("generator setting width_beams: channels must be wider than one beam")
        # the centerline's points, bounded before any is drawn: each bend's arc is sampled every ARC_STEP_M
        longest_arc_m = self.radius_ship_lengths[1] * self.ship_length_m * math.radians(self.deflection_deg[1])
        arc_points = longest_arc_m / ARC_STEP_M
        points = self.n_legs[1] * (arc_points + 2.0)
        if not (math.isfinite(points) and points <= MAX_LINE_POINTS):
            raise GeneratorError(f"generator settings n_legs {self.n_legs}, radius_ship_lengths "
                                 f"{self.radius_ship_lengths} x ship_length_m {self.ship_length_m:g}: up to "
                                 f"{points:,.0f} centerline points, above {MAX_LINE_POINTS:,} (MAX_LINE_POINTS)")


@dataclass(frozen=True)
class GeneratedChannel:
    """One generated layout: its file text and what it was drawn from."""

    name: str
    toml: str
    seed: int
    index: int
    pis: np.ndarray  # (n_legs + 1, 2) points of intersection, m
    radii_m: tuple[float, ...]
    deflections_deg: tuple[float, ...]  # signed, + = starboard
    width_m: float
    navigable: bool

    @property
    def sharpest_bend_deg(self) -> float:
        return max(abs(d) for d in self.deflections_deg)

    @property
    def min_radius_m(self) -> float:
        return min(self.radii_m)


def tight_bends(radii_m: Sequence[float], width_m: float, settings: GeneratorSettings) -> list[int]:
    """The indices of the bends (centerline radii, m) of a channel ``width_m`` wide that fail the feasibility rule of
    the module docstring (none when the rule is off)."""
    if settings.turning_radius_m <= 0:
        return []
    spare = _spare_m(width_m, settings)
    return [i for i, r in enumerate(radii_m) if r + spare < settings.turning_radius_m]


def is_navigable(radii_m: Sequence[float], width_m: float, settings: GeneratorSettings) -> bool:
    """The feasibility rule of the module docstring, for every bend."""
    if settings.turning_radius_m <= 0:
        return True
    return _spare_m(width_m, settings) >= 0 and not tight_bends(radii_m, width_m, settings)


def _spare_m(width_m: float, settings: GeneratorSettings) -> float:
    """How far (m) the hull's centre may stray outside the centerline radius and keep the clearance."""
    return width_m / 2.0 - settings.ship_beam_m * (0.5 + settings.clearance_beams)


def _draw(rng: np.random.Generator, settings: GeneratorSettings) -> tuple[np.ndarray, list[float], list[float],
                                                                          float, float]:
    """One random layout: PIs, radii, signed deflections (rad), width, first heading (rad)."""
    n_legs = int(rng.integers(settings.n_legs[0], settings.n_legs[1] + 1))
    deflections = [math.radians(rng.uniform(*settings.deflection_deg)) * (1 if rng.random() < 0.5 else -1)
                   for _ in range(n_legs - 1)]
    radii = [rng.uniform(*settings.radius_ship_lengths) * settings.ship_length_m for _ in deflections]
    tangents = [r * math.tan(abs(d) / 2.0) for r, d in zip(radii, deflections, strict=True)]
    lengths = []
    for j in range(n_legs):
        need = (tangents[j - 1] if j > 0 else 0.0) + (tangents[j] if j < n_legs - 1 else 0.0)
        lo = max(settings.leg_length_m[0], need + settings.min_straight_m)
        lengths.append(rng.uniform(lo, max(lo, settings.leg_length_m[1])))
    heading = rng.uniform(0.0, 2.0 * math.pi)
    width = rng.uniform(*settings.width_beams) * settings.ship_beam_m
    points = [np.zeros(2)]
    h = heading
    for j, length in enumerate(lengths):
        points.append(points[-1] + length * np.array([math.sin(h), math.cos(h)]))
        if j < len(deflections):
            h += deflections[j]
    return np.array(points), radii, deflections, width, heading


def _bend_station(vertices: np.ndarray, pis: np.ndarray, bend: int) -> float:
    """Station (m along the centerline) of the centerline point nearest to interior PI ``bend + 1``."""
    seg = np.hypot(*np.diff(vertices, axis=0).T)
    stations = np.concatenate([[0.0], np.cumsum(seg)])
    k = int(np.argmin(np.hypot(*(vertices - pis[bend + 1]).T)))
    return float(stations[k])


def _one(seed: int, index: int, settings: GeneratorSettings) -> GeneratedChannel:
    rng = np.random.default_rng([int(seed), int(index)])
    pis, radii, deflections, width, heading = _draw(rng, settings)
    bend = int(rng.integers(0, len(radii)))
    vertices, _ = route_centerline(pis, radii)
    flood = math.degrees(heading) + rng.uniform(*settings.flood_offset_deg) * (1 if rng.random() < 0.5 else -1)
    ebb = flood + 180.0 + rng.uniform(*settings.ebb_deviation_deg) * (1 if rng.random() < 0.5 else -1)
    name = f"gen-s{seed}-{index:04d}"
    degrees = [round(math.degrees(d), 1) for d in deflections]
    spec = RouteSpec(
        file_stem=name, name=name,
        title=f"Generated channel {index} of seed {seed}: {len(pis) - 1} legs, bends {degrees} deg",
        source="navsim channels generate (channels/generate.py)", provenance="synthetic",
        notes=(f"Seeded random layout (seed {seed}, index {index}): widths {width:.1f} m "
               f"({width / settings.ship_beam_m:.2f} beams), bend radii "
               f"{[round(r) for r in radii]} m, depth {settings.depth_m:g} m.\n"),
        pis=[tuple(p) for p in pis], radii_m=radii, width_m=width, min_depth_m=settings.depth_m,
        header=f"# Generated by `navsim channels generate --seed {seed}` (channel {index}); synthetic, not a real "
               "site.",
        tidal_current={"flood_towards_deg": round(flood % 360.0, 3), "ebb_towards_deg": round(ebb % 360.0, 3),
                       "reference_station_m": round(_bend_station(vertices, pis, bend), 3),
                       "decay_length_m": 2500.0, "min_speed_ratio": 0.4, "grid_resolution_m": GRID_RESOLUTION_M,
                       "grid_margin_m": GRID_MARGIN_M},
    )
    return GeneratedChannel(name, render(spec), int(seed), int(index), pis, tuple(radii),
                            tuple(math.degrees(d) for d in deflections), width,
                            is_navigable(radii, width, settings))


def check_request(seed: int, count: int) -> None:
    """A GeneratorError unless ``seed`` is in [0, MAX_SEED] and ``count`` in [1, MAX_GENERATED_CHANNELS]."""
    if not (isinstance(count, int) and count >= 1):
        raise GeneratorError(f"count must be a positive integer, got {count!r}")
    check_count(count, "count (channels to generate)", MAX_GENERATED_CHANNELS, GeneratorError)
    if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed <= MAX_SEED):
        raise GeneratorError(f"seed must be an integer in [0, {MAX_SEED}] (MAX_SEED), got {seed!r}")


def generate_channels(seed: int, count: int, settings: GeneratorSettings | None = None, *,
                      navigable_only: bool = True, max_candidates: int | None = None
                      ) -> tuple[list[GeneratedChannel], int]:
    """``count`` channels of ``seed`` and the number of candidates rejected as not navigable.

    With ``navigable_only`` candidates ``0, 1, 2, ...`` are drawn until ``count`` pass :func:`is_navigable`;
    without it the first ``count`` candidates are returned, navigable or not (training may use them all).
    """
    settings = settings or GeneratorSettings()
    settings.check()
    check_request(seed, count)
    if max_candidates is not None:
        check_count(max_candidates, "max_candidates", 100 * MAX_GENERATED_CHANNELS, GeneratorError)
    limit = max_candidates if max_candidates is not None else 100 * count
    out: list[GeneratedChannel] = []
    rejected = 0
    index = 0
    while len(out) < count:
        if index >= limit:
            raise GeneratorError(f"only {len(out)} of {count} navigable channels in {limit} candidates: the "
                                 f"ranges allow few bends wider than the turning radius "
                                 f"{settings.turning_radius_m:.0f} m")
        candidate = _one(seed, index, settings)
        index += 1
        if navigable_only and not candidate.navigable:
            rejected += 1
            continue
        out.append(candidate)
    return out, rejected


# ---- varied bathymetry (issue 30): a dredged trench of its own per channel
#: the dredged depths (h/T of the ship) channels cycle through, the bank slopes (1:n) and the overbank depth below
#: the dredged one (m) drawn uniformly
TRENCH_DEPTH_TO_DRAFT = (1.1, 1.2, 1.3, 1.4, 1.5)
TRENCH_BANK_SLOPE = (3.0, 7.0)
TRENCH_OVERBANK_STEP_M = (4.0, 10.0)


@dataclass(frozen=True)
class Trench:
    """A channel's dredged trench: depth (m), overbank depth (m), bank slope (1:n) and h/T."""

    dredged_m: float
    outside_m: float
    bank_slope: float
    depth_to_draft: float


def varied_trench(seed: int, index: int, position: int, draft_m: float) -> Trench:
    """The trench of generated channel ``index`` of ``seed`` placed ``position``-th in its set: h/T cycles through
    TRENCH_DEPTH_TO_DRAFT by position, the slope and overbank step are drawn from (seed, index)."""
    rng = np.random.default_rng([int(seed), int(index), 30])
    ratio = TRENCH_DEPTH_TO_DRAFT[position % len(TRENCH_DEPTH_TO_DRAFT)]
    dredged = round(ratio * draft_m, 1)
    slope = round(float(rng.uniform(*TRENCH_BANK_SLOPE)), 1)
    outside = round(max(dredged - float(rng.uniform(*TRENCH_OVERBANK_STEP_M)), 2.0), 1)
    return Trench(dredged, outside, slope, ratio)


def bathymetry_table(trench: Trench, notes: str, extra: dict[str, float | str] | None = None) -> str:
    """The ``[bathymetry]`` table (TOML text) of ``trench``, with ``extra`` keys after the slope."""
    lines = ["[bathymetry]", f"dredged_depth_m = {trench.dredged_m:.1f}", f"outside_depth_m = {trench.outside_m:.1f}",
             f"bank_slope = {trench.bank_slope:.1f}"]
    lines += [f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v:g}" for k, v in (extra or {}).items()]
    return "\n".join(lines + [f'notes = "{notes}"', "", ""])


def with_bathymetry(toml: str, table: str, dredged_m: float, stamp: str, depth_note: str = "its [bathymetry]") -> str:
    """A generated channel's text with ``table`` before ``[geometry]``, its minimum depth set to ``dredged_m`` (the
    notes' depth too, followed by ``depth_note``) and the comment line ``stamp`` first."""
    head, sep, geometry = toml.partition("[geometry]\n")
    if not sep or not geometry.startswith("min_depth_m = "):
        raise GeneratorError("generated channel text without '[geometry]' / 'min_depth_m' where expected")
    rest = geometry.split("\n", 1)[1]
    head = re.sub(r", depth [0-9.]+ m\.\n", f", depth {dredged_m:.1f} m ({depth_note}).\n", head, count=1)
    return f"# {stamp}\n{head}{table}[geometry]\nmin_depth_m = {dredged_m:.1f}\n{rest}"
