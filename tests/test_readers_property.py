"""Every file reader either loads an input or rejects it with a one-line NavsimError naming the file.

Property tests (Hypothesis, derandomized so CI is reproducible) over every reader of user or read-back files:
channels, scenarios, campaigns, vessels, run configurations, metrics.csv, field grids (NPZ, CSV), the campaign
manifest and chunks, and the figure data files. Inputs: arbitrary bytes; a shipped (or freshly written) valid
file mutated byte-wise (truncated, flipped, inserted, deleted bytes) and structurally (a leaf or table replaced
by a value of another type, a key deleted or added, then re-serialised); and the special cases: an empty file,
a directory, a missing path, UTF-16 text and another reader's valid file. Any exception other than a
NavsimError subclass fails the test.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
import tomllib
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from channels.errors import NavsimError

ROOT = Path(__file__).resolve().parents[1]
CHANNELS = ROOT / "channels" / "data"
CAMPAIGN_EXAMPLE = CHANNELS / "campaigns" / "campaign_example.toml"
SUEZMAX = ROOT / "navsim" / "vessels" / "suezmax.toml"

#: Generated inputs per reader: arbitrary bytes, byte-level mutations, structured mutations.
N_RANDOM, N_BYTES, N_STRUCTURED = 100, 200, 200


def fuzz(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                           HealthCheck.data_too_large, HealthCheck.filter_too_much])


# ------------------------------------------------------------------ the readers
@dataclass
class Reader:
    """One file reader: where its file lives in the work directory, how to call it, a valid input."""

    name: str
    relpath: str  # the file, relative to the reader's work directory
    read: Callable[[Path], Any]  # called with the file's path
    valid: bytes
    fmt: str  # "toml", "json", "csv" or "npz": which structured mutations apply
    label: Callable[[Path], str] = lambda path: path.name  # what every error message must name
    #: special inputs (see SPECIAL) this reader may accept: nothing to resume, all defaults, a cache miss, ...
    may_load: frozenset[str] = frozenset()
    setup: Callable[[Path], None] | None = None  # writes the reader's other (valid) files


#: The special inputs of test_special_inputs.
SPECIAL = frozenset({"directory", "missing", "empty", "utf16", "nul"})


def _scenario_file() -> bytes:
    return tomli_w.dumps({"scenario": [
        {"name": "gusty", "tide": "flood", "current_speed_kn": 0.6, "wind_speed_kn": 30.0, "wind_from_deg": 250.0},
        {"name": "slack", "tide": "none", "current_speed_kn": 0.0, "wind_speed_kn": 5.0, "wind_from_deg": 10.0,
         "current_scale": 1.0, "description": "slack water"},
    ]}).encode()


def _run_config() -> bytes:
    from algorithms.runner import resolve_config

    return tomli_w.dumps(resolve_config("q-learning").to_toml_dict()).encode()


def _metrics() -> bytes:
    from algorithms.run_dir import BASE_COLUMNS

    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow([*BASE_COLUMNS, "eval_fraction_E10"])
    for i in range(1, 6):
        writer.writerow([i, 1000 * i, 1.5 * i, 3 * i, -0.5, 120.0, 0.9, 800.0, "" if i % 2 else 0.25])
    return out.getvalue().encode()


def _grid():
    from navsim.fields.grid import FieldGrid

    values = np.stack(np.meshgrid(np.linspace(-1, 1, 4), np.linspace(0, 0.5, 3)), axis=-1)
    return FieldGrid(100.0, -50.0, 25.0, 40.0, values, name="model")


def _grid_npz() -> bytes:
    from navsim.fields.external import save_field_grid_npz

    grid = _grid()
    buffer = io.BytesIO()
    x = grid.x0 + grid.dx * np.arange(grid.nx)
    y = grid.y0 + grid.dy * np.arange(grid.ny)
    np.savez(buffer, x=x, y=y, u=grid.values[..., 0], v=grid.values[..., 1], name=np.array(grid.name))
    assert save_field_grid_npz  # the layout save_field_grid_npz writes
    return buffer.getvalue()


def _grid_csv() -> bytes:
    grid = _grid()
    lines = ["# a current grid", "x,y,u,v"]
    for j in range(grid.ny):
        for i in range(grid.nx):
            lines.append(f"{grid.x0 + i * grid.dx},{grid.y0 + j * grid.dy},{grid.values[j, i, 0]},"
                         f"{grid.values[j, i, 1]}")
    return ("\n".join(lines) + "\n").encode()


class _Campaign:
    """A campaign output directory with a manifest and one chunk, written by navsim.campaign's own writers."""

    def __init__(self) -> None:
        from channels.campaign import load_campaign
        from channels.loader import load_channel
        from navsim.campaign import storage as nc  # the chunk and manifest writers and readers

        self.nc = nc
        self.spec = load_campaign(CAMPAIGN_EXAMPLE).with_vessels_per_case(1)
        self.channel = load_channel("straight")
        self.key = nc.campaign_key(self.spec, self.channel, "policy")
        self.runs = 2
        rows = [{c: 0.0 for c in nc.RUN_COLUMNS} | {"condition": "E04 w20/000", "run": r} for r in range(self.runs)]
        tracks = [np.full((3 + r, len(nc.TRACK_COLUMNS)), float(r), np.float32) for r in range(self.runs)]
        self.chunk = nc._ChunkOutput(rows, np.zeros((self.runs, 4, 2), np.float32), tracks, 1.5)
        self.manifest = {"version": nc.MANIFEST_VERSION, "key": self.key, "campaign": self.spec.to_dict(),
                         "source": "", "channel": self.channel.name, "policy": "policy",
                         "chunks": {"0": {"conditions": ["E04 w20/000"], "runs": self.runs, "sim_wall_s": 1.5,
                                          "rows": "chunks/chunk-0000.json", "arrays": "chunks/chunk-0000.npz"}}}

    def write(self, out: Path) -> None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "manifest.json").write_text(json.dumps(self.manifest))
        self.nc._write_chunk(out, 0, self.chunk)

    def valid(self, relpath: str) -> bytes:
        scratch = _scratch_dir() / "campaign-valid"
        self.write(scratch)
        return (scratch / relpath).read_bytes()

    def open(self, path: Path) -> dict:
        return self.nc._open_manifest(path.parent, self.key, self.spec, self.channel, "policy", False)

    def chunk_back(self, path: Path) -> None:
        out = path.parents[1]
        done = self.nc._chunk_done(out, self.manifest, 0)
        assert isinstance(done, bool)
        if done:  # what passes the check must load
            rows, extents, tracks = self.nc._load_chunks(out, 1)
            assert len(rows) == len(tracks) == len(extents) == self.runs


def _scratch_dir() -> Path:
    import atexit
    import shutil
    import tempfile

    global _SCRATCH
    if _SCRATCH is None:
        _SCRATCH = Path(tempfile.mkdtemp(prefix="navsim-readers-"))
        atexit.register(shutil.rmtree, _SCRATCH, ignore_errors=True)
    return _SCRATCH


_SCRATCH: Path | None = None


def _transit_files() -> tuple[bytes, bytes, dict]:
    key = {"run_dir": "/runs/apex-dqn-s0", "checkpoint": "best.pt", "size": 10, "mtime_ns": 5,
           "scenarios": ["E08", "E10"], "dt": 0.1}
    meta = {"key": key, "run_label": "apex-dqn-s0", "run_dir": "runs/apex-dqn-s0", "checkpoint": "best.pt",
            "checkpoint_env_steps": 1000, "channel": "porto-sudeste", "dt": 0.1,
            "summaries": [{"scenario": "E08", "fraction_reached": 1.0}, {"scenario": "E10", "fraction_reached": 0.5}]}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, columns=np.array(["t_s", "x_m", "y_m"]), scenarios=np.array(["E08", "E10"]),
                        dt=0.1, series_0=np.zeros((4, 3), np.float32), series_1=np.ones((2, 3), np.float32))
    return json.dumps(meta).encode(), buffer.getvalue(), key


def _figure_table() -> bytes:
    from paper_figures.data_io import write_table

    path = _scratch_dir() / "fig.csv"
    write_table(path, {"algo": ["apex-dqn", "ppo"], "env_steps": [0, 1000], "mean": [0.5, math.nan]},
                {"figure": "fig13_reward", "caption": "reward"})
    return path.read_bytes()


def _figure_npz() -> bytes:
    from paper_figures.data_io import write_npz

    path = _scratch_dir() / "fig.npz"
    write_npz(path, {"x": np.arange(5.0), "names": np.array(["a", "b"])}, {"figure": "fig09", "caption": "c"})
    return path.read_bytes()


def _build_readers() -> dict[str, Reader]:
    from algorithms.run_dir import metrics_progress, read_metrics, truncate_metrics
    from algorithms.runner import load_run_config, resolve_config
    from channels.campaign import load_campaign
    from channels.loader import load_channel
    from channels.scenarios import load_scenario_file
    from navsim.fields.geographic import load_field_grid
    from navsim.vessels import load_vessel
    from paper_figures import transits
    from paper_figures.data_io import read_npz, read_table

    campaign = _Campaign()
    meta, npz, key = _transit_files()

    def figure_metrics(path: Path) -> None:
        read_metrics(path)
        metrics_progress(path.parent)

    def transit_files(directory: Path) -> None:
        (directory / "evaluation.json").write_bytes(meta)
        (directory / "evaluation.npz").write_bytes(npz)

    def campaign_setup(directory: Path) -> None:
        campaign.write(directory / "out")

    readers = [
        Reader("channel-porto", "porto.toml", load_channel, (CHANNELS / "porto_sudeste.toml").read_bytes(), "toml"),
        Reader("channel-straight", "straight.toml", load_channel, (CHANNELS / "straight.toml").read_bytes(), "toml"),
        Reader("scenario", "scenarios.toml", load_scenario_file, _scenario_file(), "toml"),
        Reader("campaign", "campaign.toml", load_campaign, CAMPAIGN_EXAMPLE.read_bytes(), "toml"),
        Reader("vessel", "ship.toml", load_vessel, SUEZMAX.read_bytes(), "toml"),
        Reader("train-config", "train.toml", lambda p: resolve_config("q-learning", config_file=str(p)),
               _run_config(), "toml", may_load=frozenset({"empty"})),
        Reader("run-config", "run/config.toml", lambda p: load_run_config(p.parent), _run_config(), "toml"),
        Reader("metrics-resume", "run/metrics.csv", lambda p: truncate_metrics(p, 3), _metrics(), "csv",
               may_load=frozenset({"missing", "empty"})),
        Reader("metrics-figures", "run/metrics.csv", figure_metrics, _metrics(), "csv",
               may_load=frozenset({"empty", "nul"})),
        Reader("grid-npz", "grid.npz", load_field_grid, _grid_npz(), "npz"),
        Reader("grid-csv", "grid.csv", load_field_grid, _grid_csv(), "csv"),
        Reader("campaign-manifest", "out/manifest.json", campaign.open, campaign.valid("manifest.json"), "json",
               label=lambda p: p.parent.name, may_load=frozenset({"missing"}), setup=campaign_setup),
        # a chunk that does not read back is not done (computed again): these never raise
        Reader("campaign-chunk-rows", "out/chunks/chunk-0000.json", campaign.chunk_back,
               campaign.valid("chunks/chunk-0000.json"), "json", may_load=SPECIAL, setup=campaign_setup),
        Reader("campaign-chunk-arrays", "out/chunks/chunk-0000.npz", campaign.chunk_back,
               campaign.valid("chunks/chunk-0000.npz"), "npz", may_load=SPECIAL, setup=campaign_setup),
        Reader("figure-table", "fig.csv", read_table, _figure_table(), "csv", may_load=frozenset({"nul"})),
        Reader("figure-npz", "fig.npz", read_npz, _figure_npz(), "npz"),
        # an unreadable evaluation.json is a cache miss; a damaged evaluation.npz under a matching key an error
        Reader("transit-meta", "evaluation.json", lambda p: transits.load_cached(p.parent, key), meta, "json",
               may_load=SPECIAL, setup=transit_files),
        Reader("transit-npz", "evaluation.npz", lambda p: transits.load_cached(p.parent, key), npz, "npz",
               may_load=frozenset({"missing", "directory"}), setup=transit_files),
    ]
    return {r.name: r for r in readers}


READERS = _build_readers()
TOML_READERS = [name for name, r in READERS.items() if r.fmt == "toml"]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("readers")


def _place(reader: Reader, base: Path, data: bytes | None) -> Path:
    """Write ``reader``'s valid companion files and ``data`` (None: leave the file missing) under ``base``."""
    if reader.setup is not None:
        reader.setup(base)
    path = base / reader.relpath
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.is_dir():
        path.rmdir()
    if data is None:
        path.unlink(missing_ok=True)
    else:
        path.write_bytes(data)
    return path


def check(reader: Reader, path: Path) -> BaseException | None:
    """Run the reader: it must return, or raise a NavsimError with one line naming the file; returns the error."""
    try:
        reader.read(path)
    except NavsimError as exc:
        message = str(exc)
        assert reader.label(path) in message, f"{reader.name}: the message does not name the file: {message}"
        assert "\n" not in message, f"{reader.name}: the message is not one line: {message!r}"
        return exc
    return None


def _base(workdir: Path, reader: Reader) -> Path:
    base = workdir / reader.name
    base.mkdir(exist_ok=True)
    return base


# ------------------------------------------------------------------ mutations
@st.composite
def byte_mutations(draw, data: bytes) -> bytes:
    """``data`` truncated, or with a few bytes flipped, inserted, deleted or overwritten."""
    out = bytearray(data)
    if draw(st.integers(0, 3)) == 0:
        return bytes(out[: draw(st.integers(0, max(len(out) - 1, 0)))])
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "insert", "delete", "overwrite"]))
        pos = draw(st.integers(0, max(len(out) - 1, 0)))
        if op == "flip" and out:
            out[pos] ^= 1 << draw(st.integers(0, 7))
        elif op == "insert":
            out[pos:pos] = draw(st.binary(min_size=1, max_size=8))
        elif op == "delete":
            del out[pos: pos + draw(st.integers(1, 16))]
        else:
            chunk = draw(st.binary(min_size=1, max_size=8))
            out[pos: pos + len(chunk)] = chunk
    return bytes(out)


_SPECIAL_FLOATS = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 1e-300])
_SPECIAL_INTS = st.sampled_from([0, -1, 2**63 - 1, -(2**63), 10**30, 10**400, 360, 1])
_WORDS = st.sampled_from(["", "ebb", "none", "E08", "q-learning", "porto-sudeste", "x.toml"])
_SCALARS = st.one_of(st.text(max_size=12), st.integers(-10**6, 10**6), _SPECIAL_INTS, st.floats(), _SPECIAL_FLOATS,
                     st.booleans(), _WORDS)
_VALUES = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=4)
                       | st.dictionaries(st.text(min_size=1, max_size=8), inner, max_size=3), max_leaves=8)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(node, dict):
        for key, value in node.items():
            out += _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            out += _paths(value, (*prefix, index))
    return out


@st.composite
def tree_mutations(draw, document: Any) -> Any:
    """``document`` (parsed TOML or JSON) with 1-3 leaves or tables replaced by another type, deleted, or added."""
    doc = copy.deepcopy(document)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)[1:]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for step in path[:-1]:
            parent = parent[step]
        op = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if op == "replace":
            parent[path[-1]] = draw(_VALUES)
        elif op == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=8))] = draw(_VALUES)
        else:
            parent.insert(path[-1], draw(_VALUES))
    return doc


@st.composite
def structured_mutations(draw, reader: Reader) -> bytes:
    if reader.fmt == "toml":
        text = tomli_w.dumps(draw(tree_mutations(tomllib.loads(reader.valid.decode()))))
        return text.encode()
    if reader.fmt == "json":
        return json.dumps(draw(tree_mutations(json.loads(reader.valid)))).encode()
    if reader.fmt == "csv":
        lines = reader.valid.decode().splitlines()
        rows = list(csv.reader(lines))
        for _ in range(draw(st.integers(1, 3))):
            r = draw(st.integers(0, len(rows) - 1))
            if rows[r] and draw(st.booleans()):
                c = draw(st.integers(0, len(rows[r]) - 1))
                rows[r][c] = draw(st.sampled_from(["", "nan", "inf", "-inf", "1e400", "-1e308", "abc", "1,2", '"',
                                                   "9" * 40, "\x00", "#", "1.5"]) | st.text(max_size=8))
            elif draw(st.booleans()):
                del rows[r]
            else:
                rows.insert(r, draw(st.lists(st.text(max_size=5), max_size=10)))
        out = io.StringIO()
        csv.writer(out).writerows(rows)
        return out.getvalue().encode()
    # npz: one array replaced by one of another dtype or shape, removed, or a new one added
    with np.load(io.BytesIO(reader.valid)) as data:
        arrays = {k: data[k] for k in data.files}
    for _ in range(draw(st.integers(1, 2))):
        name = draw(st.sampled_from(sorted(arrays) + ["extra"]))
        op = draw(st.sampled_from(["replace", "replace", "delete"]))
        if op == "delete":
            arrays.pop(name, None)
            continue
        arrays[name] = draw(st.sampled_from([
            np.array("abc"), np.array(["1", "2", "3"]), np.zeros((2, 2)), np.zeros((0,)), np.array([True, False]),
            np.array([1 + 2j, 3j]), np.array([np.nan, 1.0]), np.array([np.inf]), np.arange(4, dtype=np.int8),
            np.array(3.5), np.zeros((2, 3, 4)), np.array([[1, 2], [3, 4]], dtype=np.int64),
            np.array([0, 5, 2, 9]), np.array([-1e308, 1e308]), np.zeros((2, 3), dtype=[("a", "f8")]),
            np.array([1, 2, 3], dtype=np.uint64), np.array(7, dtype=np.int64),
        ]))
    buffer = io.BytesIO()
    if draw(st.integers(0, 9)) == 0:
        np.save(buffer, next(iter(arrays.values()), np.zeros(1)))  # a .npy file where an archive is expected
    else:
        np.savez(buffer, **arrays)
    return buffer.getvalue()


# ------------------------------------------------------------------ the properties
@pytest.mark.parametrize("name", sorted(READERS))
def test_valid_file_loads(workdir: Path, name: str) -> None:
    reader = READERS[name]
    assert check(reader, _place(reader, _base(workdir, reader), reader.valid)) is None


@pytest.mark.parametrize("name", sorted(READERS))
@fuzz(N_RANDOM)
@given(data=st.binary(max_size=600) | st.binary(max_size=8).map(lambda b: b"PK\x03\x04" + b * 20)
       | st.binary(max_size=64).map(lambda b: b"\x93NUMPY\x01\x00" + b))
def test_arbitrary_bytes(workdir: Path, name: str, data: bytes) -> None:
    reader = READERS[name]
    check(reader, _place(reader, _base(workdir, reader), data))


@pytest.mark.parametrize("name", sorted(READERS))
@fuzz(N_BYTES)
@given(st.data())
def test_byte_mutations(workdir: Path, name: str, data) -> None:
    reader = READERS[name]
    check(reader, _place(reader, _base(workdir, reader), data.draw(byte_mutations(reader.valid))))


@pytest.mark.parametrize("name", sorted(READERS))
@fuzz(N_STRUCTURED)
@given(st.data())
def test_structured_mutations(workdir: Path, name: str, data) -> None:
    reader = READERS[name]
    try:
        mutated = data.draw(structured_mutations(reader))
    except (TypeError, ValueError):  # a value the serialiser cannot write (tomli_w, numpy)
        assume(False)
    check(reader, _place(reader, _base(workdir, reader), mutated))


@pytest.mark.parametrize("name", sorted(READERS))
def test_special_inputs(workdir: Path, name: str) -> None:
    reader = READERS[name]
    base = _base(workdir, reader)
    outcomes = {}
    path = _place(reader, base, None)
    path.mkdir()  # a directory where the file should be
    try:
        outcomes["directory"] = check(reader, path)
    finally:
        path.rmdir()
    outcomes["missing"] = check(reader, _place(reader, base, None))
    for what, data in (("empty", b""), ("utf16", reader.valid.decode("latin-1").encode("utf-16")),
                       ("nul", b"\x00" * 64)):
        outcomes[what] = check(reader, _place(reader, base, data))
    accepted = {what for what, error in outcomes.items() if error is None}
    assert accepted <= reader.may_load, f"{name} accepted: {sorted(accepted - reader.may_load)}"


@pytest.mark.parametrize("name", TOML_READERS)
@pytest.mark.parametrize("other", TOML_READERS)
def test_another_readers_file(workdir: Path, name: str, other: str) -> None:
    reader, given_file = READERS[name], READERS[other]
    if given_file.valid == reader.valid or {name, other} <= {"channel-porto", "channel-straight"} \
            or {name, other} == {"train-config", "run-config"}:
        return  # the same kind of file
    error = check(reader, _place(reader, _base(workdir, reader), given_file.valid))
    assert error is not None, f"{name} accepted a {other} file"


@pytest.mark.parametrize("name, other, kind", [
    ("channel-porto", "campaign", "campaign file"),
    ("campaign", "channel-porto", "channel file"),
    ("scenario", "vessel", "vessel file"),
    ("vessel", "campaign", "campaign file"),
    ("train-config", "channel-straight", "channel file"),
])
def test_wrong_kind_says_which_kind(workdir: Path, name: str, other: str, kind: str) -> None:
    reader = READERS[name]
    error = check(reader, _place(reader, _base(workdir, reader), READERS[other].valid))
    assert error is not None and f"looks like a {kind}" in str(error), error


def test_other_format_files(workdir: Path) -> None:
    """CSV and NPZ readers given each other's files."""
    pairs = [("metrics-resume", "grid-csv"), ("grid-csv", "metrics-resume"), ("grid-npz", "figure-npz"),
             ("grid-npz", "campaign-chunk-arrays"), ("campaign-chunk-arrays", "grid-npz"),
             ("campaign-chunk-rows", "campaign-manifest"), ("figure-table", "grid-npz"), ("grid-csv", "grid-npz")]
    for name, other in pairs:
        reader = READERS[name]
        path = _place(reader, _base(workdir, reader), READERS[other].valid)
        error = check(reader, path)  # a chunk reader checks that a chunk it calls done loads
        assert error is not None or name.startswith("campaign-chunk"), f"{name} accepted a {other} file"


def test_failed_vessel_load_is_not_cached(tmp_path: Path) -> None:
    from navsim.vessels import load_vessel

    path = tmp_path / "ship.toml"
    path.write_bytes(b"\xff\xfe garbage")
    with pytest.raises(NavsimError, match="ship.toml"):
        load_vessel(path)
    path.write_bytes(SUEZMAX.read_bytes())
    assert load_vessel(path).beam_m == 47.85
    path.write_bytes(SUEZMAX.read_bytes().replace(b"beam_m = 47.85", b"beam_m = 40.0"))
    assert load_vessel(path).beam_m == 40.0  # an edited file is read again
    path.write_bytes(SUEZMAX.read_bytes().replace(b"beam_m = 47.85", b"beam_m = 0.0"))
    with pytest.raises(NavsimError, match=r"beam_m must be > 0"):
        load_vessel(path)


def test_damaged_chunk_is_computed_again(workdir: Path) -> None:
    """A chunk whose files do not read back is not done (the rerun recomputes it); a manifest that is not
    JSON is a named error that points to --force."""
    reader = READERS["campaign-chunk-arrays"]
    path = _place(reader, _base(workdir, reader), reader.valid[:100])
    campaign = _Campaign()
    assert campaign.nc._chunk_done(path.parents[1], campaign.manifest, 0) is False
    path.write_bytes(reader.valid)
    assert campaign.nc._chunk_done(path.parents[1], campaign.manifest, 0) is True
    manifest = path.parents[1] / "manifest.json"
    manifest.write_bytes(b'{"key": "')
    with pytest.raises(NavsimError, match="damaged.*--force"):
        campaign.open(manifest)


# ------------------------------------------------------------------ regressions found by the properties above
def _toml_with(source: Path, change: Callable[[dict], None]) -> bytes:
    document = tomllib.loads(source.read_text())
    change(document)
    return tomli_w.dumps(document).encode()


def _set(*path_and_value: Any) -> Callable[[dict], None]:
    *path, value = path_and_value

    def change(document: dict) -> None:
        node = document
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return change


STRAIGHT = CHANNELS / "straight.toml"


@pytest.mark.parametrize("name, data, fragment", [
    # OverflowError from float() of a TOML integer beyond the float range
    ("channel-straight", _toml_with(STRAIGHT, _set("geometry", "min_depth_m", 10**400)), "too large"),
    ("channel-straight", _toml_with(STRAIGHT, _set("geometry", "centerline", 0, [10**400, 0])), "too large"),
    # OverflowError (floor of inf) deep in the geometry for coordinates near the float limit
    ("channel-straight", _toml_with(STRAIGHT, _set("geometry", "left_margin", 0, [-1e308, 0.0])), "beyond"),
    # a tiny way-point spacing made millions of way-points (minutes, then memory)
    ("channel-straight", _toml_with(STRAIGHT, _set("geometry", "waypoint_spacing_m", 1e-3)), "way-points"),
    ("scenario", tomli_w.dumps({"scenario": [{"name": "a", "tide": "ebb", "current_speed_kn": 10**400,
                                              "wind_speed_kn": 1, "wind_from_deg": 1}]}).encode(), "finite"),
    ("campaign", _toml_with(CAMPAIGN_EXAMPLE, _set("randomisation", "speed_kn", 10**400)), "finite number"),
    ("vessel", _toml_with(SUEZMAX, _set("particulars", "beam_m", True)), "beam_m"),  # a bool was a number
    ("vessel", _toml_with(SUEZMAX, _set("particulars", "beam_m", 10**400)), "beam_m"),
    ("vessel", _toml_with(SUEZMAX, _set("name", [1, 2])), "name"),
    ("vessel", _toml_with(SUEZMAX, _set("particulars", "rudder_span_m", 0.0)), "> 0"),  # a divisor
    ("run-config", _run_config().replace(b'algo = "q-learning"', b"algo = [1]"), "algo"),  # unhashable in registry
    ("run-config", _run_config().replace(b'algo = "q-learning"\n', b""), "algo: missing"),
    ("run-config", _run_config().replace(b"[run]", b"run = 5\n[other]"), "unknown table"),
    ("train-config", _run_config().replace(b"gamma = 0.99", b"gamma = 1e999999"), "gamma"),
    ("train-config", _run_config().replace(b"n_vessels = 64", b"n_vessels = 1e400"), "n_vessels"),
    ("train-config", _run_config().replace(b'channel = "porto-sudeste"', b"channel = [1]"), "channel"),
    ("metrics-resume", _metrics().replace(b"\n3,", b"\nthree,"), "line 4"),
    ("grid-csv", _grid_csv().replace(b"100.0,-50.0", b"-1e308,-50.0", 1).replace(b"175.0,-50.0", b"1e308,-50.0", 1),
     "float range"),
])
def test_regressions(workdir: Path, name: str, data: bytes, fragment: str) -> None:
    reader = READERS[name]
    error = check(reader, _place(reader, _base(workdir, reader), data))
    assert error is not None and fragment in str(error), error


def test_campaign_label_of_a_huge_speed() -> None:
    from channels.campaign import parse_campaign

    spec = parse_campaign({"grid": {"tide": "ebb", "current_speed_kn": 1e308, "wind_speed_kn": 1,
                                    "wind_from_deg": 1}})
    assert spec.conditions[0].label.startswith("E1e+308kn")  # was OverflowError (round of inf)
