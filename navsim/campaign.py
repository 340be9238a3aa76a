"""Fast-time study campaigns: many randomised full-channel transits per condition, in batched simulations.

What port engineers run a fast-time simulator for (channel.md section 6): the statistics of many transits
under varied conditions, to judge a channel layout or an operating limit. A campaign
(:class:`channels.campaign.CampaignSpec`) is a grid of conditions (tide, current speed and scale, wind
speed and direction) times N randomised runs each (start lateral offset, heading and speed, wind
direction spread, pilot reaction delay; channel.md section 5.B). The runs are sailed in chunks of whole
conditions; each chunk is ONE batched simulation (:class:`~navsim.env.batch.BatchChannelEnv`, full
channel, dt = 0.1 s by default, records every second), stepped by :func:`navsim.evaluation.sail_full_channel`,
the loop of the one-vessel-per-scenario evaluation runner.

Fields: every condition has one current grid (shared by its runs) and every distinct (wind speed, wind
direction) in a chunk one uniform wind field; per-run wind directions are rounded to
``wind_direction_resolution_deg`` so runs share wind fields. (A FieldSet pads every field to the largest
grid, so a wind field costs as much memory as a current grid.)

Reaction delay (:class:`DelayedPolicy`): the policy sees every observation, but vessel i's action takes
effect ``delay_i`` control steps (10 s each) late; until then the rudder stays amidships.

Randomisation: run r of condition c draws from ``numpy.random.default_rng((seed, crc32(label_c), r))``,
so a run's draws depend on its condition and index only (not on the grid order, N or the chunking).

Resume: each chunk's results are written to ``OUT/chunks/`` when it finishes and recorded in
``OUT/manifest.json``, keyed by a hash of the campaign (its canonical form), the channel, the policy
identity (run directory and checkpoint hash) and the chunking; a rerun skips the chunks recorded there.
A recorded chunk whose files do not read back whole is computed again; a damaged manifest is an error that
asks for ``--force`` (which chunks it recorded, and for which campaign, is unknown).

Outputs (``OUT/``): ``runs.csv`` (and ``runs.parquet`` when pyarrow is installed), one row per run
(:data:`RUN_COLUMNS`); ``conditions.csv``, one row per condition; ``tracks.npz`` (the runs' tracks,
float32, every ``output.track_every_s``); ``envelope.npz`` (the swept-path extents per run and station
bin and their percentiles per condition); ``report.md`` and its PNG figures
(:mod:`paper_figures.campaign_report`).

Conventions: stations (m) along the channel centreline from the entrance; lateral offsets (m) from the
centreline, + to starboard (right, looking towards the channel end), as the cross-track error.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import shutil
import sys
import time
import warnings
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from channels.campaign import CampaignFileError, CampaignSpec, Condition
from channels.files import read_npz, read_text
from channels.loader import load_channel
from channels.model import Channel
from channels.scenarios import Scenario
from navsim.env.batch import BatchChannelEnv
from navsim.env.spec import APPROACH_SPEED_MPS, N_ACTIONS, T_TRANSITION_S
from navsim.evaluation import Policy, TransitSummary, sail_full_channel, summarize_transit
from navsim.fields.grid import KNOT_MPS, FieldGrid, FieldSet
from navsim.fields.scenario import ScenarioFields
from navsim.fields.tidal import uniform_wind
from navsim.files import LOCK_NAME, DirectoryLock, atomic_path, atomic_write_text
from navsim.physics.simulator import BatchSimulator
from navsim.vessels import Vessel, load_vessel

AMIDSHIPS = N_ACTIONS // 2
MANIFEST_VERSION = 1
#: Records per control step: every second (the evaluation runner's rate).
CHECKS_PER_ACTION = 10
#: Spacing of the densified centreline used to project points to (station, offset), m.
PROJECTION_SPACING_M = 2.0

#: Columns of ``runs.csv``, in order (units in the names; booleans as true/false). Offsets are signed
#: (+ starboard): ``extreme_port_offset_m`` is the most-to-port hull corner offset of the run (negative
#: when to port of the centreline). ``min_margin_*``: where the hull came closest to a margin.
RUN_COLUMNS = (
    "condition", "condition_index", "tide", "current_speed_kn", "current_scale", "wind_speed_kn",
    "wind_from_deg", "run", "seed", "lateral_offset_m", "heading_offset_deg", "speed_offset_kn",
    "run_wind_from_deg", "reaction_delay_s", "reached_end", "collided", "reason", "fraction_reached",
    "duration_s", "min_margin_distance_m", "min_margin_side", "min_margin_at_t_s", "min_margin_at_x_m",
    "min_margin_at_y_m", "min_margin_at_station_m", "min_margin_at_fraction", "max_drift_deg",
    "max_drift_straight_deg", "max_drift_bend_deg", "mean_abs_rudder_deg", "peak_abs_rudder_deg",
    "peak_abs_rudder_cmd_deg", "rudder_changes", "commands_per_min", "min_order_interval_s",
    "extreme_starboard_offset_m", "extreme_port_offset_m", "below_acceptance_distance", "rudder_within_criteria",
    "drift_within_criteria", "success", "accepted",
)
#: Columns of the stored tracks (``tracks.npz``: ``data`` rows, run r in ``data[offsets[r]:offsets[r+1]]``).
TRACK_COLUMNS = ("t_s", "x_m", "y_m", "heading_deg", "drift_deg", "rudder_cmd_deg", "rudder_deg", "dist_left_m",
                 "dist_right_m", "station_m", "offset_m")
#: Columns of ``conditions.csv``.
CONDITION_COLUMNS = (
    "condition", "condition_index", "group", "tide", "current_speed_kn", "current_scale", "wind_speed_kn",
    "wind_from_deg", "runs", "success_rate", "accepted_rate", "p_below_acceptance", "p_below_ci_low",
    "p_below_ci_high", "min_distance_p5_m", "min_distance_p50_m", "min_distance_min_m",
    "mean_abs_rudder_p50_deg", "peak_abs_rudder_max_deg", "commands_per_min_p50", "max_drift_straight_max_deg",
    "max_drift_bend_max_deg",
)


# ------------------------------------------------------------------ plans and the delay queue
@dataclass(frozen=True)
class RunPlan:
    """One randomised run: its condition, index and draws (offsets in m, deg, kn; wind from deg; delay in
    control steps)."""

    condition_index: int
    run: int
    lateral_offset_m: float
    heading_offset_deg: float
    speed_offset_kn: float
    wind_from_deg: float
    delay_steps: int


def reaction_delay_steps(spec: CampaignSpec) -> int:
    """The largest reaction delay in control steps; the delay must be a whole number of 10 s steps."""
    steps = spec.randomisation.max_reaction_delay_s / T_TRANSITION_S
    if abs(steps - round(steps)) > 1e-9:
        raise CampaignFileError(f"{spec.source or 'campaign'}: randomisation.max_reaction_delay_s: must be a "
                                f"multiple of the {T_TRANSITION_S:g} s control interval, got "
                                f"{spec.randomisation.max_reaction_delay_s!r}")
    return int(round(steps))


def check_runnable(spec: CampaignSpec, channel: Channel) -> None:
    """The checks that need the simulator's constants: delay steps, start speed, current pattern."""
    where = spec.source or "campaign"
    reaction_delay_steps(spec)
    if spec.randomisation.speed_kn * KNOT_MPS >= APPROACH_SPEED_MPS:
        raise CampaignFileError(f"{where}: randomisation.speed_kn: must be below the approach speed "
                                f"({APPROACH_SPEED_MPS / KNOT_MPS:.2f} kn), got {spec.randomisation.speed_kn!r}")
    if channel.tidal_current is None:
        needs = [c.label for c in spec.conditions if c.tide != "none" and c.current_speed_kn * c.current_scale > 0]
        if needs:
            raise CampaignFileError(f"{where}: grid: condition {needs[0]} has a current, but channel "
                                    f"{channel.name!r} has no [tidal_current] pattern")


def plan_runs(spec: CampaignSpec, condition_index: int) -> list[RunPlan]:
    """The ``vessels_per_case`` randomised runs of one condition (reproducible, see the module notes)."""
    condition = spec.conditions[condition_index]
    r = spec.randomisation
    max_delay = reaction_delay_steps(spec)
    plans = []
    for run in range(spec.vessels_per_case):
        rng = np.random.default_rng((spec.seed, zlib.crc32(condition.label.encode()), run))
        u = rng.uniform(-1.0, 1.0, size=4)
        delay = int(rng.integers(0, max_delay + 1))
        wind = condition.wind_from_deg
        if condition.wind_speed_kn > 0.0:
            wind = condition.wind_from_deg + u[3] * r.wind_direction_deg
            if r.wind_direction_resolution_deg > 0.0:
                wind = round(wind / r.wind_direction_resolution_deg) * r.wind_direction_resolution_deg
            wind = float(wind % 360.0)
        plans.append(RunPlan(condition_index, run, float(u[0] * r.lateral_offset_m), float(u[1] * r.heading_deg),
                             float(u[2] * r.speed_kn), wind, delay))
    return plans


class DelayedPolicy:
    """A batch policy whose action for vessel i takes effect ``delays[i]`` control steps late.

    Every call passes the observations to ``policy`` (so a stateful policy sees each step) and queues its
    actions; vessel i gets the action computed ``delays[i]`` calls earlier, amidships before that.
    """

    def __init__(self, policy: Policy, delays_steps: Sequence[int] | np.ndarray):
        self.policy = policy
        self.delays = np.asarray(delays_steps, dtype=np.int64).reshape(-1)
        if self.delays.size and self.delays.min() < 0:
            raise CampaignFileError("reaction delays must be >= 0 control steps")
        self.depth = int(self.delays.max(initial=0)) + 1
        self.history = np.full((self.depth, len(self.delays)), AMIDSHIPS, dtype=np.int64)
        self.calls = 0

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        n = len(self.delays)
        actions = np.asarray(self.policy(observations)).astype(np.int64).reshape(n)
        self.history[self.calls % self.depth] = actions
        source = self.calls - self.delays
        rows = np.arange(n)
        applied = np.where(source >= 0, self.history[source % self.depth, rows], AMIDSHIPS)
        self.calls += 1
        return applied


# ------------------------------------------------------------------ station frame
class StationFrame:
    """Projection of points onto the channel centreline: (station m, offset m, + to starboard).

    The centreline is densified every :data:`PROJECTION_SPACING_M` and searched with a k-d tree; the offset
    is measured along the normal at the nearest sample (exact on straights; in a bend of radius R the
    error is below spacing^2 / (8 R)).
    """

    def __init__(self, channel: Channel, spacing_m: float = PROJECTION_SPACING_M):
        from scipy.spatial import cKDTree

        self.channel = channel
        self.length_m = float(channel.length_m)
        self.points, self.stations, self.tangents = _densify(np.asarray(channel.centerline, dtype=np.float64),
                                                             spacing_m)
        self._tree = cKDTree(self.points)
        self.bends = [(b.start_station_m, b.end_station_m) for b in channel.bends]

    def project(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(station_m, offset_m) of points (any shape); offset + to starboard of the centreline."""
        station, offset, _ = self.project_with_heading(x, y)
        return station, offset

    def project_with_heading(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(station_m, offset_m, centreline heading in rad) at the nearest centreline point; NaN for NaN input."""
        xs = np.asarray(x, dtype=np.float64)
        ys = np.asarray(y, dtype=np.float64)
        flat = np.column_stack([xs.ravel(), ys.ravel()])
        out = np.full((3, len(flat)), np.nan)
        ok = np.isfinite(flat).all(axis=1)
        if ok.any():
            q = flat[ok]
            _, j = self._tree.query(q, workers=-1)
            tx, ty = self.tangents[j, 0], self.tangents[j, 1]
            rx, ry = q[:, 0] - self.points[j, 0], q[:, 1] - self.points[j, 1]
            out[0, ok] = self.stations[j] + rx * tx + ry * ty
            out[1, ok] = rx * ty - ry * tx
            out[2, ok] = np.arctan2(tx, ty)
        return out[0].reshape(xs.shape), out[1].reshape(xs.shape), out[2].reshape(xs.shape)

    def in_bend(self, station_m: np.ndarray) -> np.ndarray:
        """True where a station lies in one of the channel's bends."""
        s = np.asarray(station_m)
        mask = np.zeros(s.shape, dtype=bool)
        for lo, hi in self.bends:
            mask |= (s >= lo) & (s <= hi)
        return mask

    def margin_offsets(self, stations_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Offsets (m, + starboard) of the left and right margins at the given centreline stations."""
        out = []
        for margin in (self.channel.left_margin, self.channel.right_margin):
            pts, _, _ = _densify(np.asarray(margin, dtype=np.float64), PROJECTION_SPACING_M)
            s, o = self.project(pts[:, 0], pts[:, 1])
            order = np.argsort(s, kind="stable")
            out.append(np.interp(stations_m, s[order], o[order]))
        return out[0], out[1]


def _densify(line: np.ndarray, spacing_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points every ``spacing_m`` along a polyline (vertices kept), their stations and unit tangents."""
    seg = np.diff(line, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    keep = length > 0
    seg, length, starts = seg[keep], length[keep], line[:-1][keep]
    s0 = np.concatenate([[0.0], np.cumsum(length)])
    pts, stations, tangents = [], [], []
    for k in range(len(seg)):
        m = max(1, int(math.ceil(length[k] / spacing_m)))
        f = np.arange(m) / m
        pts.append(starts[k] + f[:, None] * seg[k])
        stations.append(s0[k] + f * length[k])
        tangents.append(np.repeat((seg[k] / length[k])[None], m, axis=0))
    pts.append(line[-1:])
    stations.append(s0[-1:])
    tangents.append((seg[-1] / length[-1])[None])
    return np.concatenate(pts), np.concatenate(stations), np.concatenate(tangents)


def hull_corner_offsets(frame: StationFrame, x: np.ndarray, y: np.ndarray, heading_deg: np.ndarray,
                        loa_m: float, beam_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(station_m, offset_m) of the four corners of the Loa x Beam hull rectangle, shape (..., 4).

    The bow and stern midpoints are projected onto the centreline; each corner is half a beam to port or
    starboard of them, measured in the centreline frame at that projection (order: bow starboard, bow port,
    stern port, stern starboard). In a bend of radius R this differs from projecting the corner itself by
    about beam^2 / (8 R) (0.2 m for a 48 m beam at R = 1600 m).
    """
    psi = np.radians(np.asarray(heading_deg, dtype=np.float64))
    sn, cs = np.sin(psi), np.cos(psi)
    half_l = 0.5 * loa_m
    ends_x = np.stack([x + half_l * sn, x - half_l * sn], axis=-1)
    ends_y = np.stack([y + half_l * cs, y - half_l * cs], axis=-1)
    station, offset, heading = frame.project_with_heading(ends_x, ends_y)
    rel = psi[..., None] - heading
    lateral = 0.5 * beam_m * np.cos(rel)
    along = 0.5 * beam_m * np.sin(rel)
    side = np.array([1.0, -1.0])
    c_station = np.concatenate([station[..., :1] - side * along[..., :1],
                                station[..., 1:] - side[::-1] * along[..., 1:]], axis=-1)
    c_offset = np.concatenate([offset[..., :1] + side * lateral[..., :1],
                               offset[..., 1:] + side[::-1] * lateral[..., 1:]], axis=-1)
    return c_station, c_offset


# ------------------------------------------------------------------ results
#: Draws the report of a finished campaign: ``(out_dir, *, spec, channel, vessel, rows, conditions, envelope,
#: acceptance_m, policy_label, timing) -> (report.md path, PNG paths)``; navsim returns data, paper_figures draws.
ReportWriter = Callable[..., tuple[Path, list[Path]]]


@dataclass
class CampaignResult:
    """What :func:`run_campaign` wrote and how long it took (s)."""

    out_dir: Path
    rows: list[dict[str, Any]]
    conditions: list[dict[str, Any]]
    files: dict[str, Path]
    chunks_run: int
    chunks_skipped: int
    chunk_sizes: list[int]
    sim_wall_s: float
    wall_s: float
    report_wall_s: float = 0.0
    key: str = ""
    figures: list[Path] = field(default_factory=list)

    @property
    def n_runs(self) -> int:
        return len(self.rows)


@dataclass
class _ChunkOutput:
    rows: list[dict[str, Any]]
    extents: np.ndarray  # (runs, bins, 2) float32: port (min) and starboard (max) corner offsets, m
    tracks: list[np.ndarray]
    sim_wall_s: float


# ------------------------------------------------------------------ the campaign
def campaign_key(spec: CampaignSpec, channel: Channel, policy_id: str) -> str:
    """sha256 over the campaign's canonical form, the channel, the policy identity and the chunking."""
    h = hashlib.sha256()
    h.update(spec.digest().encode())
    h.update(f"|chunk={spec.conditions_per_chunk()}|channel={channel.name}|".encode())
    if channel.path is not None and Path(channel.path).is_file():
        h.update(Path(channel.path).read_bytes())
    h.update(f"|policy={policy_id}|manifest={MANIFEST_VERSION}".encode())
    return h.hexdigest()


def chunk_conditions(spec: CampaignSpec) -> list[list[int]]:
    """Condition indices of each chunk (one batched simulation each), in grid order."""
    k = spec.conditions_per_chunk()
    return [list(range(i, min(i + k, len(spec.conditions)))) for i in range(0, len(spec.conditions), k)]


def run_campaign(
    spec: CampaignSpec,
    policy: Policy,
    *,
    channel: Channel | str,
    out_dir: str | os.PathLike[str],
    policy_id: str = "",
    policy_label: str = "",
    reset_policy: Callable[[], None] | None = None,
    force: bool = False,
    show_progress: bool | None = None,
    max_chunks: int | None = None,
    report: ReportWriter | None = None,
) -> CampaignResult:
    """Sail every condition x ``spec.vessels_per_case`` randomised runs and write the outputs to ``out_dir``.

    ``policy``: (N, 7) observations -> N actions (greedy). ``policy_id`` identifies it for the resume key
    (e.g. run directory and checkpoint hash); ``policy_label`` names it in the report, which ``report``
    (e.g. :func:`paper_figures.campaign_report.write_report`, passed in by the caller) draws when given.
    ``reset_policy`` is called before each chunk (forget per-vessel state). Chunks already recorded in
    ``out_dir``'s manifest under the same key are skipped; a manifest with another key is an error unless
    ``force`` (which removes the previous campaign's outputs). ``max_chunks`` stops after that many chunks
    in this call (the rest resume later; no report then). ``show_progress``: tqdm bar over runs; None =
    only on a TTY outside CI.
    """
    t_start = time.perf_counter()
    channel = channel if isinstance(channel, Channel) else load_channel(channel)
    vessel = load_vessel(spec.vessel)
    check_runnable(spec, channel)
    out = Path(out_dir)
    with DirectoryLock(out, what="campaign directory"):  # one writer per campaign directory
        return _run_campaign_locked(spec, policy, channel, vessel, out, policy_id, policy_label, reset_policy,
                                    force, show_progress, max_chunks, report, t_start)


def _run_campaign_locked(spec: CampaignSpec, policy: Policy, channel: Channel, vessel: Vessel, out: Path,
                         policy_id: str, policy_label: str, reset_policy: Callable[[], None] | None, force: bool,
                         show_progress: bool | None, max_chunks: int | None, report: ReportWriter | None,
                         t_start: float) -> CampaignResult:
    key = campaign_key(spec, channel, policy_id)
    manifest = _open_manifest(out, key, spec, channel, policy_id, force)
    chunks = chunk_conditions(spec)
    frame = StationFrame(channel)
    bins = _bin_edges(frame.length_m, spec.output.envelope_bin_m)
    acceptance_m = spec.acceptance.min_distance_for(vessel.beam_m)
    done_runs = sum(manifest["chunks"][str(c)]["runs"] for c in range(len(chunks)) if _chunk_done(out, manifest, c))
    total_runs = len(spec.conditions) * spec.vessels_per_case
    bar = _progress_bar(total_runs, done_runs, show_progress)
    chunks_run = chunks_skipped = 0
    sim_wall = 0.0
    try:
        for c, indices in enumerate(chunks):
            if _chunk_done(out, manifest, c):
                chunks_skipped += 1
                continue
            if max_chunks is not None and chunks_run >= max_chunks:
                break
            if bar is not None:
                bar.set_description(f"chunk {c + 1}/{len(chunks)}")
            if reset_policy is not None:
                reset_policy()
            result = _run_chunk(spec, channel, vessel, frame, bins, acceptance_m, policy, indices,
                                None if bar is None else bar.update)
            _write_chunk(out, c, result)
            manifest["chunks"][str(c)] = {"conditions": [spec.conditions[i].label for i in indices],
                                          "runs": len(result.rows), "sim_wall_s": result.sim_wall_s,
                                          "rows": f"chunks/chunk-{c:04d}.json",
                                          "arrays": f"chunks/chunk-{c:04d}.npz"}
            _write_json(out / "manifest.json", manifest)
            chunks_run += 1
            sim_wall += result.sim_wall_s
    finally:
        if bar is not None:
            bar.close()
    complete = all(_chunk_done(out, manifest, c) for c in range(len(chunks)))
    files: dict[str, Path] = {"manifest": out / "manifest.json"}
    rows: list[dict[str, Any]] = []
    condition_rows: list[dict[str, Any]] = []
    figures: list[Path] = []
    report_wall = 0.0
    if complete:
        rows, extents, tracks = _load_chunks(out, len(chunks))
        condition_rows = condition_summaries(spec, rows)
        files.update(_write_outputs(out, spec, frame, bins, rows, extents, tracks, condition_rows))
        if report is not None:
            t_report = time.perf_counter()
            envelope = dict(np.load(files["envelope"]))
            md, figures = report(out, spec=spec, channel=channel, vessel=vessel, rows=rows,
                                       conditions=condition_rows, envelope=envelope, acceptance_m=acceptance_m,
                                       policy_label=policy_label or policy_id,
                                       timing={"sim_wall_s_total": sum(m["sim_wall_s"]
                                                                       for m in manifest["chunks"].values()),
                                               "chunks": len(chunks)})
            files["report"] = md
            report_wall = time.perf_counter() - t_report
    return CampaignResult(out, rows, condition_rows, files, chunks_run, chunks_skipped,
                          [len(ix) * spec.vessels_per_case for ix in chunks], sim_wall,
                          time.perf_counter() - t_start, report_wall, key, figures)


def _run_chunk(spec: CampaignSpec, channel: Channel, vessel: Vessel, frame: StationFrame, bins: np.ndarray,
               acceptance_m: float, policy: Policy, indices: list[int],
               on_finished: Callable[[int], None] | None) -> _ChunkOutput:
    """One batched simulation of the runs of the conditions ``indices``, and their statistics."""
    t0 = time.perf_counter()
    plans = [p for i in indices for p in plan_runs(spec, i)]
    env = build_campaign_env(spec, channel, vessel, plans)
    env.set_start_offsets(np.array([p.lateral_offset_m for p in plans]),
                          np.radians([p.heading_offset_deg for p in plans]),
                          np.array([p.speed_offset_kn for p in plans]) * KNOT_MPS)
    delayed = DelayedPolicy(policy, [p.delay_steps for p in plans])
    final, series = sail_full_channel(env, delayed, record=True, on_finished=on_finished)
    sim_wall = time.perf_counter() - t0
    summaries = [summarize_transit(str(env.vessel_scenarios[v]), final[v], series[v]) for v in range(len(plans))]
    rows, extents, tracks = _statistics(spec, frame, bins, vessel, acceptance_m, plans, summaries, series)
    return _ChunkOutput(rows, extents, tracks, sim_wall)


def condition_scenario(condition: Condition, wind_from_deg: float | None = None) -> Scenario:
    """The :class:`Scenario` of a condition (optionally with a run's own wind direction, deg)."""
    wind = condition.wind_from_deg if wind_from_deg is None else float(wind_from_deg)
    name = condition.label if wind_from_deg is None else f"{condition.label} @{wind:05.1f}"
    return Scenario(name=name, tide=condition.tide, current_speed_kn=condition.current_speed_kn,
                    wind_speed_kn=condition.wind_speed_kn, wind_from_deg=wind,
                    current_scale=condition.current_scale, description="campaign condition", source="campaign")


def build_campaign_env(spec: CampaignSpec, channel: Channel, vessel: Vessel,
                       plans: Sequence[RunPlan]) -> BatchChannelEnv:
    """The batched full-channel environment of a chunk, one vessel per run.

    The environment is built on the chunk's condition scenarios (one current grid each); its simulator is
    then rebuilt on a field set holding those current grids once and one wind field per distinct (wind
    speed, direction), so runs of a condition share its current grid.
    """
    conditions = sorted({p.condition_index for p in plans})
    base = {i: condition_scenario(spec.conditions[i]) for i in conditions}
    env = BatchChannelEnv(channel, list(base.values()), n_vessels=len(plans), vessel=vessel, mode="full",
                          dt=spec.dt_s, checks_per_action=CHECKS_PER_ACTION, autoreset=False, record=True,
                          vessel_scenarios=[base[p.condition_index].name for p in plans])
    built = env.scenario_fields
    grids: list[FieldGrid] = []
    current_id: dict[int, int] = {}
    for i, scenario in base.items():
        current_id[i] = len(grids)
        grids.append(built.fields.grids[built.ids[scenario.name][0]])
    wind_id: dict[tuple[float, float], int] = {}
    ids: dict[str, tuple[int, int]] = {}
    run_scenarios: dict[str, Scenario] = {}
    names = []
    for p in plans:
        scenario = condition_scenario(spec.conditions[p.condition_index], p.wind_from_deg)
        wind_key = (scenario.wind_speed_kn, scenario.wind_from_deg if scenario.wind_speed_kn > 0 else 0.0)
        if wind_key not in wind_id:
            wind_id[wind_key] = len(grids)
            grids.append(uniform_wind(*wind_key, name=f"wind {wind_key[0]:g} kn from {wind_key[1]:05.1f}"))
        ids[scenario.name] = (current_id[p.condition_index], wind_id[wind_key])
        run_scenarios.setdefault(scenario.name, scenario)
        names.append(scenario.name)
    fields = ScenarioFields(FieldSet(grids), tuple(run_scenarios.values()), ids)
    old = env.sim
    env.sim = BatchSimulator(env.n, env.vessel, depth_m=env.channel.min_depth_m, fields=fields.fields,
                             dt=spec.dt_s, control_interval_s=T_TRANSITION_S, precision=old.precision)
    del old
    env.scenario_fields = fields
    env.vessel_scenarios = np.array(names)
    env.sim.set_field_ids(*fields.ids_for(names))
    return env


# ------------------------------------------------------------------ statistics
def _bin_edges(length_m: float, bin_m: float) -> np.ndarray:
    n = max(1, int(math.ceil(length_m / bin_m)))
    return np.linspace(0.0, n * bin_m, n + 1)


def _statistics(spec: CampaignSpec, frame: StationFrame, bins: np.ndarray, vessel: Vessel, acceptance_m: float,
                plans: Sequence[RunPlan], summaries: Sequence[TransitSummary],
                series: Sequence[np.ndarray]) -> tuple[list[dict[str, Any]], np.ndarray, list[np.ndarray]]:
    """Per-run rows, swept-path extents per station bin and stored tracks of one chunk."""
    lengths = np.array([len(s) for s in series])
    allrows = np.concatenate(series)
    owner = np.repeat(np.arange(len(series)), lengths)
    c_station, c_offset = hull_corner_offsets(frame, allrows[:, 1], allrows[:, 2], allrows[:, 3], vessel.loa_m,
                                              vessel.beam_m)
    n_bins = len(bins) - 1
    extents = np.full((len(series), n_bins, 2), np.nan)
    k = np.floor(c_station / (bins[1] - bins[0]))
    ok = np.isfinite(k) & (k >= 0) & (k < n_bins) & np.isfinite(c_offset)
    flat = (np.repeat(owner, 4).reshape(-1, 4) * n_bins + np.where(ok, k, 0).astype(np.int64))[ok]
    low = np.full(len(series) * n_bins, np.inf)
    high = np.full(len(series) * n_bins, -np.inf)
    np.minimum.at(low, flat, c_offset[ok])
    np.maximum.at(high, flat, c_offset[ok])
    extents[..., 0] = np.where(np.isfinite(low), low, np.nan).reshape(len(series), n_bins)
    extents[..., 1] = np.where(np.isfinite(high), high, np.nan).reshape(len(series), n_bins)
    bend = frame.in_bend(allrows[:, 13] * frame.channel.waypoint_stations_m[-1])  # progress -> station
    a = spec.acceptance
    every = int(round(spec.output.track_every_s))
    rows, tracks = [], []
    start = np.concatenate([[0], np.cumsum(lengths)])
    closest = np.array([_closest_row(ser) for ser in series], dtype=np.int64)
    closest_station = frame.project(allrows[start[:-1] + closest, 1], allrows[start[:-1] + closest, 2])[0]
    keep = (np.abs(np.mod(allrows[:, 0], every)) < 1e-6) | np.isin(np.arange(len(allrows)), start[1:] - 1)
    keep_station, keep_offset = frame.project(allrows[keep, 1], allrows[keep, 2])
    kept_start = np.concatenate([[0], np.cumsum(np.add.reduceat(keep.astype(np.int64), start[:-1]))])
    for v, (plan, s, ser) in enumerate(zip(plans, summaries, series, strict=True)):
        in_bend = bend[start[v]:start[v + 1]]
        cond = spec.conditions[plan.condition_index]
        drift = np.abs(ser[:, 6])
        m = int(closest[v])
        side = "port" if ser[m, 10] <= ser[m, 11] else "starboard"
        rudder = np.abs(ser[:, 8])
        commanded = np.abs(ser[:, 7])
        control = ser[:, 15] > 0.5
        actions = np.concatenate([[AMIDSHIPS], ser[control & ~np.isnan(ser[:, 9]), 9]])
        order_t = ser[control & ~np.isnan(ser[:, 9]), 0][np.diff(actions) != 0]
        reached = s.reason == "channel_end"
        straight_drift = _nanmax(drift[~in_bend])
        bend_drift = _nanmax(drift[in_bend])
        peak = _nanmax(rudder)
        rudder_ok = bool(s.mean_abs_rudder_deg <= a.max_mean_abs_rudder_deg and peak <= a.max_peak_rudder_deg
                         and s.rudder_changes_per_min <= a.max_commands_per_min)
        drift_ok = not (straight_drift > a.max_drift_straight_deg or bend_drift > a.max_drift_bend_deg)
        below = s.min_margin_distance_m < acceptance_m
        success = reached and not s.collided
        corners_port = _nanmin(extents[v, :, 0])
        corners_stbd = _nanmax(extents[v, :, 1])
        rows.append({
            "condition": cond.label, "condition_index": plan.condition_index, "tide": cond.tide,
            "current_speed_kn": cond.current_speed_kn, "current_scale": cond.current_scale,
            "wind_speed_kn": cond.wind_speed_kn, "wind_from_deg": cond.wind_from_deg, "run": plan.run,
            "seed": spec.seed, "lateral_offset_m": plan.lateral_offset_m,
            "heading_offset_deg": plan.heading_offset_deg, "speed_offset_kn": plan.speed_offset_kn,
            "run_wind_from_deg": plan.wind_from_deg, "reaction_delay_s": plan.delay_steps * T_TRANSITION_S,
            "reached_end": reached, "collided": s.collided, "reason": s.reason,
            "fraction_reached": s.fraction_reached, "duration_s": s.duration_s,
            "min_margin_distance_m": s.min_margin_distance_m, "min_margin_side": side,
            "min_margin_at_t_s": s.min_margin_at_t_s, "min_margin_at_x_m": s.min_margin_at_x_m,
            "min_margin_at_y_m": s.min_margin_at_y_m, "min_margin_at_station_m": float(closest_station[v]),
            "min_margin_at_fraction": float(ser[m, 13]), "max_drift_deg": s.max_drift_deg,
            "max_drift_straight_deg": straight_drift, "max_drift_bend_deg": bend_drift,
            "mean_abs_rudder_deg": s.mean_abs_rudder_deg, "peak_abs_rudder_deg": peak,
            "peak_abs_rudder_cmd_deg": _nanmax(commanded), "rudder_changes": s.rudder_changes,
            "commands_per_min": s.rudder_changes_per_min,
            "min_order_interval_s": float(np.diff(order_t).min()) if len(order_t) > 1 else math.nan,
            "extreme_starboard_offset_m": corners_stbd, "extreme_port_offset_m": corners_port,
            "below_acceptance_distance": bool(below), "rudder_within_criteria": rudder_ok,
            "drift_within_criteria": bool(drift_ok), "success": bool(success),
            "accepted": bool(success and not below and rudder_ok and drift_ok),
        })
        ks = slice(kept_start[v], kept_start[v + 1])
        kept = ser[keep[start[v]:start[v + 1]]]
        tracks.append(np.column_stack([kept[:, [0, 1, 2, 3, 6, 7, 8, 10, 11]], keep_station[ks], keep_offset[ks]])
                      .astype(np.float32))
    return rows, extents.astype(np.float32), tracks


def _closest_row(series: np.ndarray) -> int:
    """Index of the row with the smallest hull-to-margin distance (the evaluation runner's rule)."""
    d = np.minimum(series[:, 10], series[:, 11])
    return int(np.argmin(np.where(np.isnan(d), np.inf, d)))


def _nanmax(values: np.ndarray) -> float:
    values = np.asarray(values, dtype=np.float64)
    values = values[~np.isnan(values)]
    return float(values.max()) if values.size else math.nan


def _nanmin(values: np.ndarray) -> float:
    values = np.asarray(values, dtype=np.float64)
    values = values[~np.isnan(values)]
    return float(values.min()) if values.size else math.nan


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval (95 % by default) of a proportion k / n; (nan, nan) for n = 0."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def condition_summaries(spec: CampaignSpec, rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per condition (grid order): rates, exceedance probability with its Wilson 95 % interval,
    minimum-distance percentiles (m), rudder (deg, per min) and drift (deg) statistics."""
    out = []
    for i, cond in enumerate(spec.conditions):
        mine = [r for r in rows if r["condition_index"] == i]
        n = len(mine)

        def col(key: str, runs: list[dict[str, Any]] = mine) -> np.ndarray:
            return np.array([r[key] for r in runs], dtype=np.float64)

        below = int(sum(r["below_acceptance_distance"] for r in mine))
        lo, hi = wilson_interval(below, n)
        dist = col("min_margin_distance_m")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            out.append({
                "condition": cond.label, "condition_index": i, "group": cond.group, "tide": cond.tide,
                "current_speed_kn": cond.current_speed_kn, "current_scale": cond.current_scale,
                "wind_speed_kn": cond.wind_speed_kn, "wind_from_deg": cond.wind_from_deg, "runs": n,
                "success_rate": float(np.mean(col("success"))) if n else math.nan,
                "accepted_rate": float(np.mean(col("accepted"))) if n else math.nan,
                "p_below_acceptance": below / n if n else math.nan, "p_below_ci_low": lo, "p_below_ci_high": hi,
                "min_distance_p5_m": float(np.percentile(dist, 5)) if n else math.nan,
                "min_distance_p50_m": float(np.percentile(dist, 50)) if n else math.nan,
                "min_distance_min_m": float(dist.min()) if n else math.nan,
                "mean_abs_rudder_p50_deg": float(np.nanmedian(col("mean_abs_rudder_deg"))) if n else math.nan,
                "peak_abs_rudder_max_deg": float(np.nanmax(col("peak_abs_rudder_deg"))) if n else math.nan,
                "commands_per_min_p50": float(np.nanmedian(col("commands_per_min"))) if n else math.nan,
                "max_drift_straight_max_deg": float(np.nanmax(col("max_drift_straight_deg"))) if n else math.nan,
                "max_drift_bend_max_deg": float(np.nanmax(col("max_drift_bend_deg"))) if n else math.nan,
            })
    return out


def envelope_percentiles(extents: np.ndarray, condition_index: np.ndarray, n_conditions: int,
                         levels: Sequence[float]) -> np.ndarray:
    """Swept-path envelope per condition: (conditions, levels, bins, 2) m.

    Level L: the starboard extent not exceeded in L % of the runs (its L-th percentile) and the port extent
    not exceeded (more to port) in L % of the runs (the (100 - L)-th percentile of the signed offsets).
    """
    out = np.full((n_conditions, len(levels), extents.shape[1], 2), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for i in range(n_conditions):
            mine = extents[condition_index == i].astype(np.float64)
            if not len(mine):
                continue
            for j, level in enumerate(levels):
                out[i, j, :, 0] = np.nanpercentile(mine[:, :, 0], 100.0 - level, axis=0)
                out[i, j, :, 1] = np.nanpercentile(mine[:, :, 1], level, axis=0)
    return out


# ------------------------------------------------------------------ files
def _open_manifest(out: Path, key: str, spec: CampaignSpec, channel: Channel, policy_id: str,
                   force: bool) -> dict[str, Any]:
    """The manifest of ``out`` for campaign ``key``: the one there, or a new one (``force`` removes another
    campaign's outputs first). A damaged manifest (not UTF-8, not JSON, or not the manifest layout) is an error
    without ``force``: which chunks it recorded, and for which campaign, is unknown, so they are neither reused
    nor deleted; with ``force`` the outputs are removed and the campaign starts over."""
    path = out / "manifest.json"
    if path.is_file():
        manifest, problem = _read_manifest(path)
        if manifest is not None and manifest.get("key") == key and not force:
            return manifest
        if problem and not force:
            raise CampaignFileError(f"{path}: damaged ({problem}); which chunks it records is unknown: use --force "
                                    f"to discard {out}'s results and compute the campaign again, or another --out")
        if not force:
            raise CampaignFileError(f"{out}: holds the results of another campaign (different campaign file, runs "
                                    f"per condition, channel, policy or chunking); use --force to replace them or "
                                    f"another --out")
        _remove_outputs(out)
    elif out.exists() and any(not p.name.startswith(LOCK_NAME) for p in out.iterdir()) and not force:
        raise CampaignFileError(f"{out}: exists, is not empty and is not a campaign directory (no manifest.json); "
                                f"choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    manifest = {"version": MANIFEST_VERSION, "key": key, "campaign": spec.to_dict(), "source": spec.source,
                "channel": channel.name, "policy": policy_id, "chunks": {}}
    _write_json(path, manifest)
    return manifest


_OUTPUT_FILES = ("manifest.json", "runs.csv", "runs.parquet", "conditions.csv", "tracks.npz", "envelope.npz",
                 "report.md")


def _remove_outputs(out: Path) -> None:
    """Delete a previous campaign's files (only the ones a campaign writes)."""
    shutil.rmtree(out / "chunks", ignore_errors=True)
    for name in _OUTPUT_FILES:
        (out / name).unlink(missing_ok=True)
    for png in out.glob("campaign_*.png"):
        png.unlink()


def _read_manifest(path: Path) -> tuple[dict[str, Any] | None, str]:
    """(manifest, "") or (None, what is wrong with the file)."""
    try:
        manifest = json.loads(read_text(path, CampaignFileError, "campaign manifest", "JSON"))
    except CampaignFileError as exc:
        return None, str(exc).removeprefix(f"{path}: ")
    except (json.JSONDecodeError, RecursionError) as exc:
        return None, f"not valid JSON: {exc}" if isinstance(exc, json.JSONDecodeError) else "nested too deeply"
    if not (isinstance(manifest, dict) and isinstance(manifest.get("key"), str)
            and isinstance(manifest.get("chunks"), dict)):
        return None, "not a campaign manifest: expected a JSON object with 'key' and 'chunks'"
    return manifest, ""


def _chunk_done(out: Path, manifest: dict[str, Any], c: int) -> bool:
    """Chunk ``c`` is recorded in the manifest and its files read back whole; a damaged or missing chunk file
    (a disk problem, a copy cut short) is not done, so a rerun computes the chunk again."""
    entry = manifest["chunks"].get(str(c))
    if not (isinstance(entry, dict) and type(entry.get("runs")) is int
            and isinstance(entry.get("sim_wall_s"), (int, float)) and not isinstance(entry["sim_wall_s"], bool)):
        return False
    try:
        rows, _, _ = _read_chunk(out, c)
    except CampaignFileError:
        return False
    return len(rows) == entry["runs"]


def _read_chunk(out: Path, c: int) -> tuple[list[dict[str, Any]], np.ndarray, list[np.ndarray]]:
    """Rows, extents and tracks of chunk ``c``; CampaignFileError naming the chunk file when it is damaged."""
    rows_path = out / "chunks" / f"chunk-{c:04d}.json"
    arrays_path = out / "chunks" / f"chunk-{c:04d}.npz"
    try:
        rows = json.loads(read_text(rows_path, CampaignFileError, f"campaign chunk file (chunk {c})", "JSON"))
    except (json.JSONDecodeError, RecursionError):
        raise CampaignFileError(f"{rows_path}: chunk {c}: damaged, not valid JSON") from None
    if not (isinstance(rows, list) and all(isinstance(r, dict) and set(RUN_COLUMNS) <= set(r) for r in rows)):
        raise CampaignFileError(f"{rows_path}: chunk {c}: damaged, expected a list of per-run rows")
    arrays = read_npz(arrays_path, lambda problem: CampaignFileError(f"{arrays_path}: chunk {c}: {problem}"))
    damaged = f"{arrays_path}: chunk {c}: damaged"
    if not {"extents", "track_offsets", "track_data"} <= set(arrays):
        raise CampaignFileError(f"{damaged}, it lacks extents, track_offsets or track_data")
    extents, offsets, track_data = arrays["extents"], arrays["track_offsets"], arrays["track_data"]
    n = len(rows)
    if not (extents.ndim == 3 and extents.shape[0] == n and track_data.ndim == 2
            and offsets.ndim == 1 and offsets.dtype.kind in "iu" and offsets.shape == (n + 1,)
            and offsets[0] == 0 and offsets[-1] == len(track_data) and np.all(np.diff(offsets) >= 0)):
        raise CampaignFileError(f"{damaged} (arrays do not match its {n} runs)")
    return rows, extents, np.split(track_data, offsets[1:-1])


def _write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=1, allow_nan=True))


def _write_chunk(out: Path, c: int, result: _ChunkOutput) -> None:
    directory = out / "chunks"
    directory.mkdir(parents=True, exist_ok=True)
    lengths = [len(t) for t in result.tracks]
    with atomic_path(directory / f"chunk-{c:04d}.npz") as tmp:
        np.savez_compressed(tmp, extents=result.extents, track_data=np.concatenate(result.tracks),
                            track_offsets=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64))
    _write_json(directory / f"chunk-{c:04d}.json", result.rows)


def _load_chunks(out: Path, n_chunks: int) -> tuple[list[dict[str, Any]], np.ndarray, list[np.ndarray]]:
    rows: list[dict[str, Any]] = []
    extents, tracks = [], []
    for c in range(n_chunks):
        chunk_rows, chunk_extents, chunk_tracks = _read_chunk(out, c)
        if extents and chunk_extents.shape[1:] != extents[0].shape[1:]:
            raise CampaignFileError(f"{out / 'chunks' / f'chunk-{c:04d}.npz'}: chunk {c}: damaged, its extents have "
                                    f"shape {chunk_extents.shape[1:]} per run, chunk 0's {extents[0].shape[1:]}")
        rows.extend(chunk_rows)
        extents.append(chunk_extents)
        tracks.extend(chunk_tracks)
    return rows, np.concatenate(extents), tracks


def _write_outputs(out: Path, spec: CampaignSpec, frame: StationFrame, bins: np.ndarray,
                   rows: list[dict[str, Any]], extents: np.ndarray, tracks: list[np.ndarray],
                   condition_rows: list[dict[str, Any]]) -> dict[str, Path]:
    files = {"runs_csv": out / "runs.csv", "conditions_csv": out / "conditions.csv",
             "tracks": out / "tracks.npz", "envelope": out / "envelope.npz"}
    write_csv(files["runs_csv"], rows, RUN_COLUMNS)
    write_csv(files["conditions_csv"], condition_rows, CONDITION_COLUMNS)
    parquet = write_parquet(out / "runs.parquet", rows, RUN_COLUMNS)
    if parquet is not None:
        files["runs_parquet"] = parquet
    lengths = [len(t) for t in tracks]
    with atomic_path(files["tracks"]) as tmp:
        np.savez_compressed(tmp, columns=np.array(TRACK_COLUMNS),
                            data=np.concatenate(tracks) if tracks else np.zeros((0, len(TRACK_COLUMNS)), np.float32),
                            offsets=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
                            condition=np.array([r["condition"] for r in rows]),
                            condition_index=np.array([r["condition_index"] for r in rows], dtype=np.int64),
                            run=np.array([r["run"] for r in rows], dtype=np.int64),
                            every_s=spec.output.track_every_s)
    centres = 0.5 * (bins[:-1] + bins[1:])
    left, right = frame.margin_offsets(centres)
    index = np.array([r["condition_index"] for r in rows], dtype=np.int64)
    levels = np.array(spec.output.percentiles, dtype=np.float64)
    with atomic_path(files["envelope"]) as tmp:
        np.savez_compressed(tmp, station_m=centres, bin_edges_m=bins, left_margin_m=left,
                            right_margin_m=right, levels_pct=levels, conditions=np.array([c.label for c in
                                                                                           spec.conditions]),
                            envelope_m=envelope_percentiles(extents, index, len(spec.conditions), levels),
                            run_extents_m=extents, run_condition_index=index,
                            bends_m=np.array(frame.bends, dtype=np.float64).reshape(-1, 2))
    return files


def write_csv(path: Path, rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> Path:
    """Rows as CSV with the given columns (floats in full precision, booleans as true/false)."""
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_cell(row[c]) for c in columns])
    return path


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def write_parquet(path: Path, rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> Path | None:
    """Rows as Parquet when pyarrow is installed; None otherwise."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    table = pa.table({c: [row[c] for row in rows] for c in columns})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return path


def _progress_bar(total: int, initial: int, show: bool | None):
    if show is None:
        show = sys.stderr.isatty() and not os.environ.get("CI")
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", dynamic_ncols=True)
