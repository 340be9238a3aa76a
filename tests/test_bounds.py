"""Bounds before work (issue 27, reproducers 8-10): every count, size and step a user gives is checked against
its stated limit (channels/limits.py) with a one-line named error before anything is allocated or simulated,
and every reader refuses special files at once.

The memory bombs run under :func:`tests.memory_cap.memory_cap` (1 GiB above the memory in use), so a missing
bound fails the test with MemoryError instead of eating the machine. The bomb files are made cheaply: an NPZ
member of zeros is a deflate stream built from one compressed block (a 1.6 GB grid is a 1.5 MB file), or a zip
directory entry that declares a size its data does not have; nothing here writes more than a few MB.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import socket
import struct
import zlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import shapely
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from channels import distances, geometry
from channels.campaign import CampaignFileError, load_campaign, parse_campaign
from channels.errors import ChannelFileError, NavsimError
from channels.files import read_npz
from channels.generate import GeneratorError, GeneratorSettings, generate_channels
from channels.limits import (
    MAX_BATCH_VESSELS,
    MAX_CAMPAIGN_TRANSITS,
    MAX_GENERATED_CHANNELS,
    MAX_GRID_CELLS,
    MAX_INPUT_FILE_BYTES,
    MAX_LINE_POINTS,
    MAX_NPZ_MEMBER_BYTES,
    MAX_NPZ_MEMBERS,
    MAX_SEED,
    MAX_VESSELS_PER_CASE,
    MIN_DT_S,
)
from channels.loader import load_channel
from cli.main import cli
from navsim.errors import SimulationInputError
from navsim.fields.external import save_field_grid_npz
from navsim.fields.geographic import load_field_grid
from navsim.fields.grid import FieldGrid
from navsim.fields.readers import _check_netcdf_size
from tests.cli_helpers import assert_one_line_error
from tests.memory_cap import GIB, current_data_bytes, memory_cap

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN_EXAMPLE = ROOT / "channels" / "data" / "campaigns" / "campaign_example.toml"


def few(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def tree(root: Path) -> dict[str, int]:
    """Every file under ``root`` (relative path -> size; special files -> -1)."""
    out = {}
    for path in sorted(root.rglob("*")):
        if path.is_symlink() or not (path.is_file() or path.is_dir()):
            out[str(path.relative_to(root))] = -1
        elif path.is_file():
            out[str(path.relative_to(root))] = path.stat().st_size
    return out


@contextlib.contextmanager
def no_hang(seconds: int = 30) -> Iterator[None]:
    """Fail (TimeoutError) instead of hanging when a reader waits on a FIFO or reads /dev/zero for ever."""
    def alarm(signum, frame):
        raise TimeoutError(f"still reading after {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


# ------------------------------------------------------------------ the memory cap itself
def test_memory_cap_stops_a_bomb_and_is_lifted_afterwards() -> None:
    if current_data_bytes() is None:
        pytest.skip("no /proc/self/status here")
    with memory_cap(256 * 1024 ** 2) as cap:
        assert cap is not None
        with pytest.raises(MemoryError):
            bytearray(GIB)
    bytearray(300 * 1024 ** 2)  # lifted again


# ------------------------------------------------------------------ NPZ bombs, made cheaply
_BLOCK = 1 << 20


def npy_header(shape: tuple[int, ...], dtype: str = "<f4") -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(buffer, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buffer.getvalue()


def deflated_zeros(prefix: bytes, zeros: int) -> tuple[bytes, int, int]:
    """(raw deflate stream, CRC-32, size) of ``prefix`` + ``zeros`` NUL bytes: after a full flush deflate
    restarts, so one compressed 1 MiB block of zeros, repeated, is the stream of any number of them."""
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    head = c.compress(prefix) + c.flush(zlib.Z_FULL_FLUSH)
    block = c.compress(bytes(_BLOCK)) + c.flush(zlib.Z_FULL_FLUSH)
    count, rest = divmod(zeros, _BLOCK)
    tail = c.compress(bytes(rest)) + c.flush(zlib.Z_FINISH)
    crc, zero_block = zlib.crc32(prefix), bytes(_BLOCK)
    for _ in range(count):
        crc = zlib.crc32(zero_block, crc)
    return head + block * count + tail, zlib.crc32(bytes(rest), crc), len(prefix) + zeros


def write_zip(path: Path, members: list[tuple[str, bytes, int]]) -> Path:
    """A zip (NPZ) of deflated members ``(name, prefix, zero count)`` (each below 4 GiB: no zip64)."""
    out, central = bytearray(), bytearray()
    for name, prefix, zeros in members:
        data, crc, size = deflated_zeros(prefix, zeros)
        encoded, offset = name.encode(), len(out)
        out += struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, 8, 0, 0x21, crc, len(data), size, len(encoded), 0)
        out += encoded + data
        central += struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, 8, 0, 0x21, crc, len(data), size,
                               len(encoded), 0, 0, 0, 0, 0, offset) + encoded
    directory_offset = len(out)
    out += central + struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(members), len(members), len(central),
                                 directory_offset, 0)
    path.write_bytes(bytes(out))
    return path


def grid_members(n: int) -> list[tuple[str, bytes, int]]:
    """Axes x, y (n,) and components u, v (n, n) float32, all zeros."""
    axis = ("<f8", (n,), 8 * n)
    grid = ("<f4", (n, n), 4 * n * n)
    return [(f"{name}.npy", npy_header(shape, dtype), size)
            for name, (dtype, shape, size) in (("x", axis), ("y", axis), ("u", grid), ("v", grid))]


def test_zip_helper_writes_what_numpy_reads(tmp_path: Path) -> None:
    """The bomb maker is sound: a small archive of it loads in numpy with the declared shapes."""
    path = write_zip(tmp_path / "small.npz", grid_members(300))
    with np.load(path) as data:
        assert data["u"].shape == (300, 300) and not data["u"].any() and data["x"].shape == (300,)


def test_3mb_npz_with_a_20000_square_grid_is_refused_before_loading(tmp_path: Path, runner: CliRunner) -> None:
    """Reproducer 9: a (20000, 20000) float32 grid in 3 MB -> `channels import-field` said MemoryError."""
    path = write_zip(tmp_path / "big.npz", grid_members(20000))
    assert path.stat().st_size < 4_000_000
    before = tree(tmp_path)
    with memory_cap():
        result = runner.invoke(cli, ["channels", "import-field", str(path), "--channel", "porto-sudeste", "--out",
                                     str(tmp_path / "out.npz")])
        with pytest.raises(SimulationInputError, match="MAX_NPZ_MEMBER_BYTES"):
            load_field_grid(path)
    assert_one_line_error(result, str(path), "'u.npy'", f"{MAX_NPZ_MEMBER_BYTES:,}")
    assert tree(tmp_path) == before


def test_npz_header_shape_is_checked_before_the_data(tmp_path: Path) -> None:
    """A member whose .npy header declares a huge grid but whose zip entry is small (numpy would allocate the
    declared shape first), and a grid within the bytes limit but above MAX_GRID_CELLS: both refused."""
    lying = tmp_path / "lying.npz"
    write_zip(lying, [("x.npy", npy_header((20000,), "<f8"), 0), ("u.npy", npy_header((20000, 20000)), 0)])
    side = 5000  # 25 M cells of float32: 100 MB, below MAX_NPZ_MEMBER_BYTES, above MAX_GRID_CELLS
    assert side * side > MAX_GRID_CELLS and side * side * 4 < MAX_NPZ_MEMBER_BYTES
    cells = write_zip(tmp_path / "cells.npz", grid_members(side))
    with memory_cap():
        with pytest.raises(SimulationInputError, match="header declares shape"):
            load_field_grid(lying)
        with pytest.raises(SimulationInputError, match=r"\(5000, 5000\).*MAX_GRID_CELLS"):
            load_field_grid(cells)


def _declare_size(path: Path, member: str, size: int) -> None:
    """Make the zip directory (central and local headers) of ``path`` declare ``size`` bytes for ``member``."""
    data = bytearray(path.read_bytes())
    name = member.encode()
    for signature, size_at, name_at in ((b"PK\x01\x02", 24, 46), (b"PK\x03\x04", 22, 30)):
        start = 0
        while (start := data.find(signature, start)) >= 0:
            if data[start + name_at:start + name_at + len(name)] == name:
                data[start + size_at:start + size_at + 4] = struct.pack("<I", size)
            start += 4
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("how", ["deflated", "declared"])
def test_unused_2gb_member_is_refused_without_decompressing(tmp_path: Path, how: str) -> None:
    """Reproducer 9: an NPZ with an unused 2 GB member was decompressed (15 s) and accepted."""
    path = tmp_path / "grid.npz"
    if how == "deflated":  # a real 2 GiB member of zeros next to a valid 3 x 4 grid: a 2 MB file
        values = 2 ** 29 - 32
        members = [(f"{k}.npy", npy_header(shape, "<f8"), 8 * int(np.prod(shape)))
                   for k, shape in (("x", (3,)), ("y", (4,)), ("u", (4, 3)), ("v", (4, 3)))]
        write_zip(path, [*members, ("junk.npy", npy_header((values,)), 4 * values)])
        assert path.stat().st_size < 3_000_000
    else:  # a small member whose zip directory says 2 GB
        np.savez(path, x=np.arange(3.0), y=np.arange(4.0), u=np.zeros((4, 3)), v=np.zeros((4, 3)), junk=np.zeros(4))
        _declare_size(path, "junk.npy", 2 * 10 ** 9)
    with memory_cap():
        with pytest.raises(SimulationInputError, match=r"'junk\.npy' decompresses to 2,.* bytes.*MAX_NPZ_MEMBER"):
            load_field_grid(path)


def test_npz_member_count_and_total_are_bounded(tmp_path: Path) -> None:
    many = tmp_path / "many.npz"
    np.savez(many, **{f"a{k}": np.zeros(1) for k in range(MAX_NPZ_MEMBERS + 1)})
    with pytest.raises(NavsimError, match="MAX_NPZ_MEMBERS"):
        read_npz(many, lambda problem: NavsimError(f"{many}: {problem}"))
    total = tmp_path / "total.npz"
    np.savez(total, a=np.zeros(4), b=np.zeros(4), c=np.zeros(4))
    for name in ("a.npy", "b.npy", "c.npy"):
        _declare_size(total, name, MAX_NPZ_MEMBER_BYTES)
    with pytest.raises(NavsimError, match="MAX_NPZ_TOTAL_BYTES"):
        read_npz(total, lambda problem: NavsimError(f"{total}: {problem}"))


def test_netcdf_variable_size_is_checked_from_its_shape(tmp_path: Path) -> None:
    class Lazy:  # what xarray gives before reading: a shape and a dtype
        shape, dtype = (1, 20000, 20000), np.dtype("float32")

    with pytest.raises(SimulationInputError, match=r"'uo'.*\(1, 20000, 20000\).*MAX_GRID_CELLS"):
        _check_netcdf_size(tmp_path / "c.nc", "uo", Lazy())


def test_csv_grid_rows_are_bounded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import navsim.fields.readers as readers

    monkeypatch.setattr(readers, "MAX_GRID_CELLS", 3)
    path = tmp_path / "g.csv"
    path.write_text("x,y,u,v\n0,0,0,0\n1,0,0,0\n0,1,0,0\n1,1,0,0\n")
    with pytest.raises(SimulationInputError, match="4 data rows.*MAX_GRID_CELLS"):
        load_field_grid(path)


def test_import_field_tiny_resolution_is_refused_before_allocating(tmp_path: Path, runner: CliRunner) -> None:
    lon, lat = np.round(np.arange(-44.02, -43.795, 0.005), 6), np.round(np.arange(-23.035, -22.90, 0.005), 6)
    path = tmp_path / "g.npz"
    np.savez(path, lon=lon, lat=lat, u=np.full((lat.size, lon.size), 0.1), v=np.zeros((lat.size, lon.size)))
    before = tree(tmp_path)
    with memory_cap():
        for resolution in ("1e-300", "1e-6", "0.01"):
            result = runner.invoke(cli, ["channels", "import-field", str(path), "--channel", "porto-sudeste",
                                         "--out", str(tmp_path / "out.npz"), "--resolution-m", resolution])
            assert_one_line_error(result, "MAX_NODES", "coarser resolution")
    assert tree(tmp_path) == before


def test_import_field_npz_is_written_atomically(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A full disk during the write leaves the previous file as it was, and no temporary file."""
    out = tmp_path / "field.npz"
    grid = FieldGrid(0.0, 0.0, 10.0, 10.0, np.zeros((3, 4, 2)), name="g")
    save_field_grid_npz(grid, out)
    before = out.read_bytes()

    def full_disk(file, *args, **kwargs):
        Path(file).write_bytes(b"PK\x03\x04 cut")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", full_disk)
    with pytest.raises(OSError, match="No space"):
        save_field_grid_npz(FieldGrid(0.0, 0.0, 5.0, 5.0, np.ones((2, 2, 2)), name="h"), out)
    assert out.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["field.npz"]


# ------------------------------------------------------------------ special and oversized files
def _readers(tmp_path: Path) -> dict[str, tuple[str, object]]:
    """Reader name -> (file name, call(path)) for every reader of this part's files."""
    from algorithms.run_config import load_run_config, resolve_config
    from channels.gis import import_channel
    from channels.scenarios import load_scenario_file

    return {
        "channel": ("c.toml", load_channel),
        "campaign": ("campaign.toml", load_campaign),
        "scenario": ("s.toml", load_scenario_file),
        "train-config": ("train.toml", lambda p: resolve_config("q-learning", config_file=str(p))),
        "run-config": ("config.toml", lambda p: load_run_config(p.parent)),
        "geojson": ("c.geojson", lambda p: import_channel(p, depth_m=19.0)),
        "grid-npz": ("g.npz", load_field_grid),
        "grid-csv": ("g.csv", load_field_grid),
        "grid-nc": ("g.nc", load_field_grid),
        "npz": ("a.npz", lambda p: read_npz(p, lambda problem: NavsimError(f"{p}: {problem}"))),
    }


SPECIAL_KINDS = ("fifo", "dev-zero", "dev-null", "socket", "directory")


def _make_special(path: Path, kind: str) -> contextlib.AbstractContextManager:
    if kind == "fifo":
        os.mkfifo(path)
    elif kind in ("dev-zero", "dev-null"):
        path.symlink_to(f"/dev/{kind[4:]}")
    elif kind == "socket":
        sock = socket.socket(socket.AF_UNIX)
        sock.bind(str(path))
        return contextlib.closing(sock)
    else:
        path.mkdir()
    return contextlib.nullcontext()


@pytest.mark.parametrize("reader", sorted(_readers(Path("."))))
@few(len(SPECIAL_KINDS) * 2)
@given(kind=st.sampled_from(SPECIAL_KINDS))
def test_special_files_are_refused_at_once(tmp_path_factory: pytest.TempPathFactory, reader: str, kind: str) -> None:
    """Reproducer 8: /dev/zero or a FIFO given as a TOML file read for ever; every reader refuses them (and
    sockets, /dev/null, directories) with one line naming the file, without reading."""
    if kind != "directory" and not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    work = tmp_path_factory.mktemp("special")
    name, read = _readers(work)[reader]
    path = work / name
    with _make_special(path, kind), no_hang(), pytest.raises(NavsimError) as error:
        read(path)
    message = str(error.value)
    assert "\n" not in message and (name in message or str(work) in message), message


@pytest.mark.parametrize("reader", ["channel", "campaign", "train-config", "geojson", "grid-csv"])
def test_oversized_input_files_are_refused_unread(tmp_path: Path, reader: str) -> None:
    """A file above MAX_INPUT_FILE_BYTES (sparse: no disk used) is refused from its size."""
    name, read = _readers(tmp_path)[reader]
    path = tmp_path / name
    with open(path, "wb") as handle:
        handle.truncate(MAX_INPUT_FILE_BYTES + 1)
    with memory_cap(), pytest.raises(NavsimError, match=f"{MAX_INPUT_FILE_BYTES:,} bytes"):
        read(path)


def test_cli_fifo_as_toml_file_is_one_line_error(tmp_path: Path, runner: CliRunner) -> None:
    fifo = tmp_path / "f.toml"
    os.mkfifo(fifo)
    with no_hang():
        for args in (["channels", "check", str(fifo)], ["channels", "check", "/dev/zero"],
                     ["train", "--algo", "q-learning", "--config", str(fifo), "--out", str(tmp_path / "r")]):
            assert_one_line_error(runner.invoke(cli, args), "not a")
    assert not (tmp_path / "r").exists()


# ------------------------------------------------------------------ GIS imports
def _position_line(n: int, lon: float = 3.0, lat: float = 52.0) -> str:
    return "[" + ",".join(f"[{lon + 1e-5 * k:.5f},{lat}]" for k in range(n)) + "]"


def test_million_point_geojson_is_refused_within_seconds(tmp_path: Path, runner: CliRunner) -> None:
    """Reproducer 8: a 10^6-point GeoJSON import gave nothing after 300 s."""
    features = [f'{{"type":"Feature","properties":{{"role":"{role}"}},"geometry":{{"type":"LineString",'
                f'"coordinates":{_position_line(n, lat=52.0 + dlat)}}}}}'
                for role, n, dlat in (("left_margin", 10 ** 6, 0.001), ("right_margin", 10, -0.001))]
    path = tmp_path / "big.geojson"
    path.write_text('{"type":"FeatureCollection","features":[' + ",".join(features) + "]}")
    before = tree(tmp_path)
    with memory_cap():
        result = runner.invoke(cli, ["channels", "import", str(path), "--out", str(tmp_path / "c.toml"),
                                     "--depth-m", "19"])
    assert_one_line_error(result, str(path), "feature 0", "1,000,000 positions", f"{MAX_LINE_POINTS:,}")
    assert tree(tmp_path) == before


def test_points_of_a_whole_geojson_file_are_bounded(tmp_path: Path) -> None:
    from channels.gis import import_channel

    half = MAX_LINE_POINTS // 2 + 1
    features = [{"type": "Feature", "properties": {"role": role},
                 "geometry": {"type": "LineString", "coordinates": json.loads(_position_line(half, lat=lat))}}
                for role, lat in (("left_margin", 52.001), ("right_margin", 51.999))]
    path = tmp_path / "two.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    with pytest.raises(ChannelFileError, match=f"feature 1: more than {MAX_LINE_POINTS:,} positions in the file"):
        import_channel(path, depth_m=19.0)


def _collection(lon: object) -> str:
    """A GeoJSON FeatureCollection of two margins whose first position has longitude ``lon`` (JSON text)."""
    left = [[3.0, 52.001], [3.01, 52.001]]
    right = [[3.0, 51.999], [3.01, 51.999]]
    text = json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"role": "left_margin"},
         "geometry": {"type": "LineString", "coordinates": left}},
        {"type": "Feature", "properties": {"role": "right_margin"},
         "geometry": {"type": "LineString", "coordinates": right}}]})
    return text.replace("[[3.0, 52.001]", f"[[{lon}, 52.001]", 1)


@few(12)
@given(lon=st.one_of(
    st.integers(1, 5000).map(lambda digits: "7" * digits),  # 400 digits: an int too large for a float
    st.integers(310, 400).map(lambda digits: "-" + "9" * digits),
    st.sampled_from(["1e400", "-1e400", "NaN", "Infinity", "-Infinity", "1.7976931348623157e308", "4e-320",
                     "181", "-180.0000001"]),
))
def test_geojson_coordinates_at_the_edges_of_float(tmp_path_factory: pytest.TempPathFactory, lon: str) -> None:
    """Reproducer 10: 400-digit GeoJSON coordinates gave OverflowError; every number is a named error or (a
    valid longitude) an import."""
    from channels.gis import import_channel

    path = tmp_path_factory.mktemp("coords") / "c.geojson"
    path.write_text(_collection(lon))
    try:
        import_channel(path, depth_m=19.0)
    except ChannelFileError as exc:
        assert str(path) in str(exc) and "\n" not in str(exc)
    else:
        assert -180.0 <= float(lon) <= 180.0


def test_crs_that_proj_cannot_use_is_a_named_error(tmp_path: Path, runner: CliRunner) -> None:
    """Reproducer 10: `crs = "+proj=merc +k=1e-300"` gave ProjError, in import --crs and in a channel's [frame]."""
    path = tmp_path / "c.geojson"
    path.write_text(_collection(3.0))
    crs = "+proj=merc +k=1e-300"
    result = runner.invoke(cli, ["channels", "import", str(path), "--out", str(tmp_path / "c.toml"), "--depth-m",
                                 "19", "--crs", crs])
    assert_one_line_error(result, "--crs", crs, "cannot be used as a projection")
    assert runner.invoke(cli, ["channels", "import", str(path), "--out", str(tmp_path / "c.toml"),
                               "--depth-m", "19"]).exit_code == 0
    text = (tmp_path / "c.toml").read_text()
    lines = [f'crs = "{crs}"' if line.startswith("crs = ") else line for line in text.splitlines()]
    (tmp_path / "bad.toml").write_text("\n".join(lines) + "\n")
    result = runner.invoke(cli, ["channels", "show", str(tmp_path / "bad.toml"), "-o", str(tmp_path / "c.png"),
                                 "--geojson", str(tmp_path / "c.out.geojson")])
    assert_one_line_error(result, "frame.crs", "cannot be used as a projection")
    assert not (tmp_path / "c.out.geojson").exists()


def test_derived_centerline_is_bounded() -> None:
    from channels.gis import derive_centerline

    left = np.array([[0.0, 100.0], [1e7, 100.0]])
    right = np.array([[0.0, -100.0], [1e7, -100.0]])
    with pytest.raises(ChannelFileError, match="MAX_LINE_POINTS"):
        derive_centerline(left, right)


# ------------------------------------------------------------------ channel geometry: near-linear, exact
def _random_polyline(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.cumsum(rng.normal(size=(n, 2)) * rng.uniform(0.1, 100.0), axis=0)


@few(25)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(2, 60), m=st.integers(2, 60))
def test_fast_geometry_equals_the_all_pairs_values(seed: int, n: int, m: int) -> None:
    """The STRtree versions give GEOS's (and the all-pairs) values exactly, so no channel changes."""
    rng = np.random.default_rng(seed)
    a, b = _random_polyline(rng, n), _random_polyline(rng, m) + rng.normal(size=2) * 50.0
    points = rng.normal(size=(20, 2)) * 100.0
    assert np.array_equal(distances.nearest_distances(points, a),
                          shapely.distance(shapely.LineString(a), shapely.points(points)))
    assert distances.polyline_distance(a, b) == shapely.LineString(a).distance(shapely.LineString(b))
    wp = a[:: max(1, n // 5)]
    if len(wp) >= 2:
        reach = float(rng.uniform(1.0, 300.0))
        near = distances.segment_distances(wp[:-1], wp[1:], b[:-1], b[1:]) <= reach
        index = geometry.margin_index(wp, b, b, reach)
        assert np.array_equal(index.left_offsets, np.concatenate([[0], np.cumsum(near.sum(axis=1))]))
        assert np.array_equal(index.left_indices, np.nonzero(near)[1])


def test_margin_index_of_a_long_dense_channel_needs_no_all_pairs_array() -> None:
    """40,000-point margins and 400 path segments: the all-pairs distances (16 M pairs, about 2 GB of
    temporaries) would not fit the cap; the tree query does."""
    n = 40_000
    s = np.linspace(0.0, 40_000.0, n)
    y = 200.0 * np.sin(s / 3000.0)
    center, left, right = (np.column_stack([s, y + dy]) for dy in (0.0, 100.0, -100.0))
    waypoints = center[:: n // 400]
    with memory_cap(512 * 1024 ** 2):
        offset = geometry.max_margin_offset(center, left, right)
        index = geometry.margin_index(waypoints, left, right, 4.0 * offset)
        width = distances.polyline_distance(left, right)
    assert offset == pytest.approx(100.0, rel=1e-3) and width == pytest.approx(200.0, rel=1e-2)
    assert len(index.left_offsets) == len(waypoints) and index.left_indices.size > 0


# ------------------------------------------------------------------ campaigns
def _campaign(tmp_path: Path, old: str, new: str) -> Path:
    text = CAMPAIGN_EXAMPLE.read_text()
    assert old in text
    path = tmp_path / "campaign.toml"
    path.write_text(text.replace(old, new, 1))
    return path


_BIG_GRID = ("current_speed_kn = [" + ", ".join(str(k) for k in range(20000)) + "]\ncurrent_scale = ["
             + ", ".join(str(k) for k in range(1, 1000)) + "]")


@pytest.mark.parametrize("old, new, fragment", [
    ("vessels_per_case = 100", "vessels_per_case = 1000000000", f"exceeds the limit of {MAX_VESSELS_PER_CASE:,}"),
    ("vessels_per_case = 100", "vessels_per_case = 100000", "MAX_CAMPAIGN_TRANSITS"),
    ("current_speed_kn = [0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]", _BIG_GRID, "MAX_CAMPAIGN_TRANSITS"),
    ("dt_s = 1.0", "dt_s = 1e-300", "MIN_DT_S"),
    ("seed = 0", f"seed = {MAX_SEED + 1}", "MAX_SEED"),
    ("envelope_bin_m = 50.0", "envelope_bin_m = 1e-300", "MIN_ENVELOPE_BIN_M"),
    ("max_reaction_delay_s = 20.0", "max_reaction_delay_s = 1e300", "MAX_REACTION_DELAY_S"),
    ("chunk_conditions = 0", "chunk_conditions = 100000000000", "chunk_conditions"),
], ids=["vessels-1e9", "transits", "grid-2e7", "dt", "seed", "bin", "delay", "chunk"])
def test_campaign_counts_are_bounded(tmp_path: Path, old: str, new: str, fragment: str) -> None:
    """Reproducer 8: `vessels_per_case = 1000000000` started allocating; each count and step of a campaign file
    is checked against its limit."""
    path = _campaign(tmp_path, old, new)
    with memory_cap(), no_hang(20), pytest.raises(CampaignFileError) as error:
        load_campaign(path)
    assert fragment in str(error.value) and str(path) in str(error.value)


def test_vessels_per_case_option_is_bounded(tmp_path: Path, runner: CliRunner) -> None:
    spec = load_campaign(CAMPAIGN_EXAMPLE)
    with pytest.raises(CampaignFileError, match=f"{MAX_VESSELS_PER_CASE:,}"):
        spec.with_vessels_per_case(10 ** 9)
    too_many = MAX_CAMPAIGN_TRANSITS // len(spec.conditions) + 1
    assert too_many <= MAX_VESSELS_PER_CASE
    with pytest.raises(CampaignFileError, match="MAX_CAMPAIGN_TRANSITS"):
        spec.with_vessels_per_case(too_many)
    before = tree(tmp_path)
    with memory_cap():
        result = runner.invoke(cli, ["campaign", "--pilot", "general", "--grid", str(CAMPAIGN_EXAMPLE), "--out",
                                     str(tmp_path / "out"), "--vessels-per-case", "1000000000"])
    assert_one_line_error(result, "--vessels-per-case", f"{MAX_VESSELS_PER_CASE:,}")
    assert tree(tmp_path) == before


def test_long_grid_lists_are_checked_in_linear_time() -> None:
    """Duplicate detection over a 200,000-value list (a set, not a list scan)."""
    values = list(range(200_000))
    grid = {"tide": ["ebb"], "current_speed_kn": [0.4], "wind_speed_kn": values, "wind_from_deg": [0.0]}
    with no_hang(20):
        spec = parse_campaign({"campaign": {"vessels_per_case": 1}, "grid": [grid]})
    assert len(spec.conditions) == 200_000


# ------------------------------------------------------------------ channels generate
def test_generate_count_is_bounded_before_generating(tmp_path: Path, runner: CliRunner, monkeypatch) -> None:
    """Reproducer 8: `channels generate --count 1000000000` started allocating."""
    import navsim.maneuvers

    def no_simulation(*args, **kwargs):
        raise AssertionError("the turning circle was simulated before the count was checked")

    monkeypatch.setattr(navsim.maneuvers, "steady_turning_radius_m", no_simulation)
    with memory_cap(), no_hang(20):
        result = runner.invoke(cli, ["channels", "generate", "--count", "1000000000", "--out", str(tmp_path / "g")])
    assert_one_line_error(result, "count", f"{MAX_GENERATED_CHANNELS:,}")
    result = runner.invoke(cli, ["channels", "generate", "--count", "1", "--seed", "-1", "--out", str(tmp_path / "g")])
    assert_one_line_error(result, "seed", "MAX_SEED")
    assert not (tmp_path / "g").exists()
    with pytest.raises(GeneratorError, match="MAX_SEED"):
        generate_channels(MAX_SEED + 1, 1)


def test_generator_centerline_size_is_bounded() -> None:
    with pytest.raises(GeneratorError, match="MAX_LINE_POINTS"):
        GeneratorSettings(ship_length_m=1e12).check()
    with pytest.raises(GeneratorError, match="MAX_LINE_POINTS"):
        GeneratorSettings(n_legs=(2, 10 ** 9)).check()


# ------------------------------------------------------------------ run settings
@pytest.mark.parametrize("args, fragments", [
    (["--seed", "-1"], ("'seed'", "MAX_SEED")),
    (["--set", "seed=1e20"], ("'seed'", "MAX_SEED")),
    (["--set", f"seed={MAX_SEED + 1}"], ("'seed'", "MAX_SEED")),
    (["--set", "pool_seed=-1"], ("'pool_seed'",)),
    (["--set", "n_vessels=1e12"], ("'n_vessels'", f"{MAX_BATCH_VESSELS:,}")),
    (["--set", "steps_per_iteration=1e12"], ("'steps_per_iteration'",)),
    (["--set", "dt=1e-300"], ("'dt'", f"{MIN_DT_S:g}")),
    (["--set", "dt=inf"], ("'dt'",)),
    (["--set", "dt=11"], ("'dt'", "10")),
    (["--set", "eval_dt=1e-6"], ("'eval_dt'",)),
])
def test_run_settings_are_bounded(tmp_path: Path, runner: CliRunner, args: list[str], fragments: tuple) -> None:
    """Reproducers 9-10: `--set n_vessels=1e12` gave MemoryError, `--seed -1` ValueError, `dt = 1e-300`
    OverflowError; each is a one-line error before the run directory exists."""
    out = tmp_path / "run"
    with memory_cap():
        result = runner.invoke(cli, ["train", "--algo", "q-learning", "--steps", "10", *args, "--out", str(out)])
    assert_one_line_error(result, *fragments)
    assert not out.exists()


def test_seed_too_large_for_an_integer_option_is_a_usage_error(tmp_path: Path, runner: CliRunner) -> None:
    result = runner.invoke(cli, ["train", "--algo", "q-learning", "--seed", "1e20", "--out", str(tmp_path / "r")])
    assert result.exit_code == 2 and "Traceback" not in result.output and "--seed" in result.output
    assert not (tmp_path / "r").exists()


@few(15)
@given(dt=st.one_of(st.floats(allow_nan=False), st.sampled_from([0.0, 5e-324, MIN_DT_S, 10.0, 10.000001])))
def test_dt_setting_at_the_edges_of_float(dt: float) -> None:
    from algorithms.run_config import resolve_config
    from algorithms.settings import ConfigError

    try:
        resolved = resolve_config("q-learning", settings={"dt": repr(dt), "steps": "10"})
    except ConfigError as exc:
        assert not MIN_DT_S <= dt <= 10.0 and "'dt'" in str(exc)
    else:
        assert MIN_DT_S <= resolved.run.dt <= 10.0


def test_edited_run_directory_settings_are_named(tmp_path: Path) -> None:
    import tomli_w

    from algorithms.run_config import RunDirectoryError, load_run_config, resolve_config

    document = resolve_config("q-learning").to_toml_dict()
    for key, value in (("seed", -1), ("n_vessels", 10 ** 12), ("dt", 1e-300)):
        run_dir = tmp_path / key
        run_dir.mkdir()
        edited = {**document, "run": {**document["run"], key: value}}
        (run_dir / "config.toml").write_text(tomli_w.dumps(edited))
        with pytest.raises(RunDirectoryError, match=f"config.toml: \\[run\\] setting '{key}'"):
            load_run_config(run_dir)


# ------------------------------------------------------------------ learner settings
@pytest.mark.parametrize(("algo", "setting", "fragment"), [
    ("ppo", "rollout_steps=1000000000000", "rollout_steps"),
    ("ppo", "update_epochs=1e12", "update_epochs"),
    ("apex-dqn", "replay_capacity=1000000000000", "replay_capacity"),
    ("apex-dqn", "hidden=100000,100000", "units of a layer"),
    ("apex-dqn", "hidden=" + ",".join(["8"] * 100), "hidden layers"),
    ("apex-dqn", "actor_processes=100000", "actor_processes"),
    ("fqi", "n_estimators=100000000", "n_estimators"),
    ("autopilot", "population=1000000000", "population"),
])
def test_learner_sizes_are_bounded_before_anything_is_built(tmp_path: Path, runner: CliRunner, algo: str,
                                                            setting: str, fragment: str) -> None:
    """`--set rollout_steps=1e12` ended in numpy's MemoryError (1.59 PiB); each learner's sizes have a limit."""
    with memory_cap(), no_hang(60):
        result = runner.invoke(cli, ["train", "--algo", algo, "--set", setting, "--steps", "2000",
                                     "--out", str(tmp_path / "run")])
    assert_one_line_error(result, fragment, "exceeds the limit")
    assert not (tmp_path / "run").exists()


# ------------------------------------------------------------------ h5: dense channels, frame CRS, campaign envelopes
def _shapely_width_and_offset(channel) -> tuple[float, float]:
    left, right = shapely.LineString(channel.left_margin), shapely.LineString(channel.right_margin)
    margins = shapely.points(np.vstack([channel.left_margin, channel.right_margin]))
    return left.distance(right), float(np.max(shapely.distance(shapely.LineString(channel.centerline), margins)))


def test_min_width_and_margin_offset_are_geos_values_on_built_in_and_generated_channels() -> None:
    """min_width_m (now distances.polyline_distance) and max_margin_offset_m equal shapely's all-pairs values
    exactly, so no channel report changes."""
    import tomllib

    from channels.generate import generate_channels
    from channels.loader import channel_from_document, list_channels

    channels = [load_channel(name) for name in list_channels()]
    generated, _ = generate_channels(5, 4)
    channels += [channel_from_document(tomllib.loads(g.toml)) for g in generated]
    for channel in channels:
        width, offset = _shapely_width_and_offset(channel)
        assert channel.min_width_m == width and channel.max_margin_offset_m == offset, channel.name


def _oblique_channel(n: int, bend: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = np.linspace(0.0, 5000.0, n)
    if bend:  # a quarter circle of radius 2 km, margins 100 m either side
        angle = s / 2000.0 * (np.pi / 2) / (5000.0 / 2000.0)
        unit = np.column_stack([np.cos(angle), np.sin(angle)])
        return unit * 2000.0, unit * 2100.0, unit * 1900.0
    center = np.column_stack([s, s]) / np.sqrt(2.0)
    return center, center + [-72.832, 72.832], center + [72.832, -72.832]


@pytest.mark.parametrize("bend", [False, True], ids=["oblique-straight", "quarter-circle"])
def test_dense_oblique_margins_give_exact_distances(bend: bool) -> None:
    """The densified straight channel at 045 deg (the worst case of axis-aligned trees) and a dense arc: the fast
    distances are GEOS's exactly."""
    center, left, right = _oblique_channel(1500, bend)
    assert distances.polyline_distance(left, right) == shapely.LineString(left).distance(shapely.LineString(right))
    points = np.vstack([left, right])
    assert np.array_equal(distances.nearest_distances(points, center),
                          shapely.distance(shapely.LineString(center), shapely.points(points)))


def test_channel_at_max_line_points_is_checked_with_bounded_memory() -> None:
    """Reproducer 8: `channels check` was quadratic in the points (GEOS's all-pairs margin distance and the
    STRtree's nearest search along a dense oblique line: about 30 s here at 50k points); a 45-degree channel of
    MAX_LINE_POINTS / 2 points per line now builds in a few seconds, under the memory cap."""
    from channels.model import Channel

    center, left, right = _oblique_channel(MAX_LINE_POINTS // 2, False)
    with memory_cap(512 * 1024 ** 2), no_hang(25):
        channel = Channel(name="dense", title="t", source="s", provenance="synthetic", centerline=center,
                          left_margin=left, right_margin=right, min_depth_m=19.0)
    assert channel.min_width_m == pytest.approx(206.0, abs=0.01)


def test_oversized_polyline_is_refused_before_the_per_point_checks() -> None:
    """A polyline of MAX_LINE_POINTS + 1 entries is refused by its length, before any entry is looked at (the
    entries here are not even pairs), in the loader and in Channel itself."""
    from channels.loader import channel_from_document
    from channels.model import Channel

    document = {"name": "x", "title": "x", "source": "x", "provenance": "synthetic",
                "geometry": {"min_depth_m": 19.0, "centerline": ["oops"] * (MAX_LINE_POINTS + 1),
                             "left_margin": [[0.0, 1.0], [1.0, 1.0]], "right_margin": [[0.0, -1.0], [1.0, -1.0]]}}
    with no_hang(5), pytest.raises(ChannelFileError) as error:
        channel_from_document(document, Path("big.toml"))
    assert "big.toml: geometry.centerline:" in str(error.value) and "MAX_LINE_POINTS" in str(error.value)
    line = np.column_stack([np.arange(MAX_LINE_POINTS + 1.0), np.zeros(MAX_LINE_POINTS + 1)])
    with pytest.raises(ChannelFileError, match="geometry.centerline: .*MAX_LINE_POINTS"):
        Channel(name="x", title="x", source="x", provenance="synthetic", centerline=line, left_margin=line + [0, 1],
                right_margin=line - [0, 1], min_depth_m=19.0)


@pytest.mark.parametrize("crs, fragment", [
    ("+proj=merc +k=1e-300", "cannot be used as a projection"),
    ("+proj=tmerc +k_0=0", "unknown CRS"),
    ("EPSG:4326", "not a projected CRS in metres"),
])
def test_unusable_frame_crs_is_refused_at_load(tmp_path: Path, runner: CliRunner, crs: str, fragment: str) -> None:
    """Reproducer 10: a [frame] crs PROJ cannot project with was accepted by `channels check` (and failed in
    `channels show --geojson`); it is refused when the channel is loaded."""
    text = (ROOT / "channels" / "data" / "porto_sudeste.toml").read_text()
    assert 'crs = "EPSG:32723"' in text
    path = tmp_path / "c.toml"
    path.write_text(text.replace('crs = "EPSG:32723"', f"crs = {json.dumps(crs)}"))
    with pytest.raises(ChannelFileError) as error:
        load_channel(path)
    assert f"{path}: frame.crs:" in str(error.value) and fragment in str(error.value)
    before = tree(tmp_path)
    assert_one_line_error(runner.invoke(cli, ["channels", "check", str(path)]), "frame.crs", fragment)
    assert tree(tmp_path) == before


def test_channels_stays_free_of_pyproj_and_of_import_circles() -> None:
    """The CRS check lives in channels.crs, which imports neither model, loader nor gis; loading a channel without
    a [frame] imports no pyproj."""
    import ast
    import subprocess
    import sys

    imported = {node.module for node in ast.walk(ast.parse((ROOT / "channels" / "crs.py").read_text()))
                if isinstance(node, ast.ImportFrom)}
    assert not imported & {"channels.model", "channels.loader", "channels.gis"}
    code = ("import sys, channels.loader, channels.gis, channels.model; channels.loader.load_channel('straight'); "
            "assert 'pyproj' not in sys.modules, 'pyproj imported'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})


def test_campaign_envelope_cells_are_bounded_before_simulating(tmp_path: Path) -> None:
    """Transits x station bins of the swept-path extents: at MAX_CAMPAIGN_TRANSITS with 50 m bins on Porto
    Sudeste it was 3.2e8 cells (2.5 GB of float32 pairs, more at the peak); refused before anything runs."""
    from channels.limits import MAX_CAMPAIGN_ENVELOPE_CELLS
    from navsim.campaign.plan import check_envelope_size, check_runnable
    from navsim.campaign.run import run_campaign

    channel = load_channel("porto-sudeste")
    spec = load_campaign(CAMPAIGN_EXAMPLE)
    bins = int(np.ceil(channel.length_m / spec.output.envelope_bin_m))
    fits = MAX_CAMPAIGN_ENVELOPE_CELLS // (bins * len(spec.conditions))
    assert (fits + 1) * len(spec.conditions) <= MAX_CAMPAIGN_TRANSITS and fits + 1 <= MAX_VESSELS_PER_CASE
    assert check_envelope_size(spec.with_vessels_per_case(fits), channel) <= MAX_CAMPAIGN_ENVELOPE_CELLS
    too_big = spec.with_vessels_per_case(fits + 1)
    with pytest.raises(CampaignFileError) as error:
        check_runnable(too_big, channel)
    message = str(error.value)
    assert "output.envelope_bin_m" in message and "MAX_CAMPAIGN_ENVELOPE_CELLS" in message and "\n" not in message
    assert f"{bins:,} station bins" in message and str(CAMPAIGN_EXAMPLE) in message
    before = tree(tmp_path)
    with memory_cap(), no_hang(30), pytest.raises(CampaignFileError, match="MAX_CAMPAIGN_ENVELOPE_CELLS"):
        run_campaign(too_big, policy=lambda *args: None, channel=channel, out_dir=tmp_path / "out",
                     show_progress=False)
    assert tree(tmp_path) == before


@pytest.mark.parametrize("bad, fragment", [
    (True, "pair of numbers, got list"), ("1", "pair of numbers"), (10 ** 400, "too large for a float"),
    ([1.0], "pair of numbers"),
], ids=["bool", "str", "huge-int", "nested"])
def test_polyline_entries_are_still_named_after_the_fast_path(bad: object, fragment: str) -> None:
    """The loader converts well-formed pairs in one go; any other entry is named with its index as before."""
    import tomllib

    from channels.loader import channel_from_document

    document = tomllib.loads((ROOT / "channels" / "data" / "straight.toml").read_text())
    assert channel_from_document(document).min_width_m == pytest.approx(206.0, abs=0.01)
    document["geometry"]["left_margin"][1] = [document["geometry"]["left_margin"][1][0], bad]
    with pytest.raises(ChannelFileError, match=f"geometry.left_margin\\[1\\]: .*{fragment}"):
        channel_from_document(document, Path("s.toml"))
