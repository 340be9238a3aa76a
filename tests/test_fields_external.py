"""External field grids: NPZ/CSV/NetCDF loading, their errors, and the extent check."""

from __future__ import annotations

import csv
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from navsim.errors import NavsimError, SimulationInputError
from navsim.fields.external import check_extent, save_field_grid_npz
from navsim.fields.geographic import load_field_grid
from navsim.fields.grid import FieldGrid
from navsim.fields.tidal import synthetic_tidal_current, uniform_current

CHANNEL = np.array([[0.0, 0.0], [4876.3, 3047.0], [11600.6, 3635.3], [13350.6, 6666.4]])


def _synthetic() -> FieldGrid:
    return synthetic_tidal_current(
        CHANNEL,
        tide="flood",
        reference_speed_kn=1.0,
        towards_deg=[(0.0, 60.0), (14000.0, 80.0)],
        reference_station_m=12420.0,
        decay_length_m=2500.0,
        min_speed_ratio=0.4,
        resolution_m=200.0,
        margin_m=1000.0,
        name="flood 1.0",
    )


def _small(nx: int = 4, ny: int = 3, x0: float = 605_000.0, y0: float = 7_456_000.0) -> FieldGrid:
    rng = np.random.default_rng(0)
    return FieldGrid(x0, y0, 50.0, 25.0, rng.normal(size=(ny, nx, 2)), name="small")


def _write_csv(
    path: Path,
    grid: FieldGrid,
    *,
    drop: int | None = None,
    duplicate: int | None = None,
    shuffle: bool = True,
    header: tuple[str, ...] = ("x", "y", "u", "v"),
) -> Path:
    xs = grid.x0 + grid.dx * np.arange(grid.nx)
    ys = grid.y0 + grid.dy * np.arange(grid.ny)
    rows = [
        [
            repr(float(xs[i])),
            repr(float(ys[j])),
            repr(float(grid.values[j, i, 0])),
            repr(float(grid.values[j, i, 1])),
        ]
        for j in range(grid.ny)
        for i in range(grid.nx)
    ]
    if duplicate is not None:
        rows.append(rows[duplicate])
    if drop is not None:
        del rows[drop]
    if shuffle:
        order = np.random.default_rng(1).permutation(len(rows))
        rows = [rows[k] for k in order]
    with path.open("w", newline="") as fh:
        fh.write("# exported from a hydrodynamic model, local channel frame\n")
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def _assert_same(a: FieldGrid, b: FieldGrid, atol: float = 0.0) -> None:
    assert (a.nx, a.ny) == (b.nx, b.ny)
    assert a.x0 == pytest.approx(b.x0, abs=1e-9) and a.y0 == pytest.approx(b.y0, abs=1e-9)
    assert a.dx == pytest.approx(b.dx, rel=1e-12) and a.dy == pytest.approx(b.dy, rel=1e-12)
    np.testing.assert_allclose(a.values, b.values, rtol=0, atol=atol)


def test_npz_round_trip(tmp_path: Path) -> None:
    grid = _synthetic()
    path = save_field_grid_npz(grid, tmp_path / "flood")
    assert path.suffix == ".npz"
    loaded = load_field_grid(path)
    _assert_same(loaded, grid)
    assert loaded.name == "flood 1.0"
    assert load_field_grid(path, name="other").name == "other"


def test_npz_custom_variable_names_and_uniform_grid(tmp_path: Path) -> None:
    grid = _small()
    np.savez(
        tmp_path / "model.npz",
        x=grid.x0 + grid.dx * np.arange(grid.nx),
        y=grid.y0 + grid.dy * np.arange(grid.ny),
        water_u=grid.values[..., 0],
        water_v=grid.values[..., 1],
    )
    loaded = load_field_grid(tmp_path / "model.npz", variables=("water_u", "water_v"))
    _assert_same(loaded, grid)
    assert loaded.name == "model"
    uni = uniform_current(0.5, 75.0, name="u")
    back = load_field_grid(save_field_grid_npz(uni, tmp_path / "uniform.npz"))
    assert (back.nx, back.ny, back.name) == (1, 1, "u")
    np.testing.assert_array_equal(back.values, uni.values)


@pytest.mark.parametrize(
    "x, y, match",
    [
        ([0.0, 50.0, 150.0, 200.0], [0.0, 25.0, 50.0], "'x' is not evenly spaced"),
        ([0.0, 50.0, 100.0, 150.0], [0.0, 50.0, 25.0], "'y' is not strictly increasing"),
        ([200.0, 150.0, 100.0, 50.0], [0.0, 25.0, 50.0], "'x' is not strictly increasing"),
    ],
)
def test_npz_irregular_axis_names_file_and_axis(tmp_path: Path, x: list, y: list, match: str) -> None:
    path = tmp_path / "bad.npz"
    np.savez(path, x=np.array(x), y=np.array(y), u=np.zeros((3, 4)), v=np.zeros((3, 4)))
    with pytest.raises(SimulationInputError, match=match) as err:
        load_field_grid(path)
    assert "bad.npz" in str(err.value)


def test_axis_tolerance_accepts_float_noise(tmp_path: Path) -> None:
    x = 605_000.0 + 50.0 * np.arange(4)
    x[2] += 1e-8  # far below 1e-6 of the spacing
    y = (7_456_000.0 + 25.0 * np.arange(3)).astype(np.float32)  # float32 UTM northings
    path = tmp_path / "noisy.npz"
    np.savez(path, x=x, y=y, u=np.ones((3, 4)), v=np.zeros((3, 4)))
    grid = load_field_grid(path)
    assert grid.dx == pytest.approx(50.0) and grid.dy == pytest.approx(25.0, rel=1e-6)


def test_npz_shape_missing_keys_and_nan(tmp_path: Path) -> None:
    x, y = np.arange(4) * 50.0, np.arange(3) * 25.0
    np.savez(tmp_path / "t.npz", x=x, y=y, u=np.zeros((4, 3)), v=np.zeros((4, 3)))
    with pytest.raises(SimulationInputError, match=r"shape \(4, 3\), expected \(ny, nx\) = \(3, 4\)"):
        load_field_grid(tmp_path / "t.npz")
    np.savez(tmp_path / "m.npz", x=x, y=y, u=np.zeros((3, 4)))
    with pytest.raises(SimulationInputError, match="missing array"):
        load_field_grid(tmp_path / "m.npz")
    u = np.zeros((3, 4))
    u[1, 2] = np.nan
    np.savez(tmp_path / "nan.npz", x=x, y=y, u=u, v=np.zeros((3, 4)))
    with pytest.raises(SimulationInputError, match="1 NaN/inf node"):
        load_field_grid(tmp_path / "nan.npz")
    assert load_field_grid(tmp_path / "nan.npz", fill_value=0.0).values[1, 2, 0] == 0.0


def test_csv_round_trip_any_row_order(tmp_path: Path) -> None:
    grid = _small(nx=6, ny=5)
    loaded = load_field_grid(_write_csv(tmp_path / "cur.csv", grid))
    _assert_same(loaded, grid, atol=1e-15)
    assert loaded.name == "cur"


def test_csv_extra_columns_and_custom_names(tmp_path: Path) -> None:
    grid = _small()
    path = _write_csv(tmp_path / "c.csv", grid, header=("east", "north", "ue", "vn"), shuffle=False)
    text = path.read_text().splitlines()
    text = [text[0], text[1] + ",depth"] + [line + ",12.5" for line in text[2:]]
    path.write_text("\n".join(text) + "\n")
    loaded = load_field_grid(path, variables=("ue", "vn"), coords=("east", "north"))
    _assert_same(loaded, grid)


def test_csv_incomplete_duplicate_irregular(tmp_path: Path) -> None:
    grid = _small(nx=5, ny=4, x0=0.0, y0=0.0)
    with pytest.raises(SimulationInputError, match=r"incomplete: 1 of 5 x 4 = 20 nodes missing") as err:
        load_field_grid(_write_csv(tmp_path / "hole.csv", grid, drop=7))
    assert "hole.csv" in str(err.value)
    with pytest.raises(SimulationInputError, match="more than once"):
        load_field_grid(_write_csv(tmp_path / "dup.csv", grid, duplicate=3))
    path = _write_csv(tmp_path / "irr.csv", grid, shuffle=False)
    path.write_text(path.read_text().replace("\n100.0,", "\n110.0,"))
    with pytest.raises(SimulationInputError, match="'x' is not evenly spaced"):
        load_field_grid(path)


def test_csv_header_and_number_errors(tmp_path: Path) -> None:
    (tmp_path / "h.csv").write_text("x,y,speed\n0,0,1\n")
    with pytest.raises(SimulationInputError, match="lacks column"):
        load_field_grid(tmp_path / "h.csv")
    (tmp_path / "n.csv").write_text("x,y,u,v\n0,0,1,0\n50,0,abc,0\n")
    with pytest.raises(SimulationInputError, match="line 3"):
        load_field_grid(tmp_path / "n.csv")
    (tmp_path / "e.csv").write_text("")
    with pytest.raises(SimulationInputError, match="empty"):
        load_field_grid(tmp_path / "e.csv")


def test_unknown_format_and_missing_file(tmp_path: Path) -> None:
    (tmp_path / "f.txt").write_text("x")
    with pytest.raises(SimulationInputError, match="unknown format"):
        load_field_grid(tmp_path / "f.txt")
    with pytest.raises(SimulationInputError, match="not found"):
        load_field_grid(tmp_path / "absent.npz")


def test_netcdf_without_xarray_says_how_to_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "model.nc"
    path.write_bytes(b"CDF\x01")
    monkeypatch.setitem(sys.modules, "xarray", None)  # makes `import xarray` raise ImportError
    with pytest.raises(NavsimError, match=r"pip install navsim\[netcdf\]"):
        load_field_grid(path)


class _FakeArray:
    def __init__(self, dims: tuple[str, ...], values: np.ndarray):
        self.dims = dims
        self.values = values


class _FakeDataset(dict):
    closed = False

    def close(self) -> None:
        _FakeDataset.closed = True


def test_netcdf_dimension_handling_with_a_stand_in_xarray(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Exercises the NetCDF branch's logic (dims order, singleton time) without xarray installed."""
    grid = _small(nx=4, ny=3)
    x = grid.x0 + grid.dx * np.arange(4)
    y = grid.y0 + grid.dy * np.arange(3)
    ds = _FakeDataset(
        x=_FakeArray(("x",), x),
        y=_FakeArray(("y",), y),
        # (time, x, y) ordering, as some models write it: must be squeezed and transposed.
        u=_FakeArray(("time", "x", "y"), grid.values[..., 0].T[None]),
        v=_FakeArray(("y", "x"), grid.values[..., 1]),
        w=_FakeArray(("time", "y", "x"), np.zeros((2, 3, 4))),
    )
    fake = types.ModuleType("xarray")
    fake.open_dataset = lambda p: ds  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "xarray", fake)
    path = tmp_path / "model.nc"
    path.write_bytes(b"CDF\x01")
    loaded = load_field_grid(path)
    _assert_same(loaded, grid)
    assert _FakeDataset.closed
    with pytest.raises(SimulationInputError, match="2 entries along 'time'"):
        load_field_grid(path, variables=("w", "v"))
    with pytest.raises(SimulationInputError, match="missing variable"):
        load_field_grid(path, variables=("uu", "v"))


def test_netcdf_with_real_xarray(tmp_path: Path) -> None:
    xr = pytest.importorskip("xarray")
    pytest.importorskip("scipy")
    grid = _small(nx=5, ny=4)
    ds = xr.Dataset(
        {"u": (("y", "x"), grid.values[..., 0]), "v": (("y", "x"), grid.values[..., 1])},
        coords={"x": grid.x0 + grid.dx * np.arange(5), "y": grid.y0 + grid.dy * np.arange(4)},
    )
    path = tmp_path / "model.nc"
    ds.to_netcdf(path, engine="scipy")
    _assert_same(load_field_grid(path), grid)


def test_check_extent() -> None:
    grid = _synthetic()
    check_extent(grid, CHANNEL)
    outside = CHANNEL + np.array([0.0, 1500.0])  # grid reaches 1000-1200 m beyond the channel's top
    with pytest.raises(SimulationInputError, match=r"'flood 1.0'.*1 of 4 point\(s\).* m beyond") as err:
        check_extent(grid, outside, what="channel 'porto_sudeste'")
    message = str(err.value)
    assert message.startswith("channel 'porto_sudeste' extends outside")
    beyond = 6666.4 + 1500.0 - grid.extent[3]
    assert f"{beyond:.1f} m beyond" in message
    check_extent(grid, outside, tolerance_m=beyond + 1.0)
    check_extent(uniform_current(1.0, 75.0), outside + 1e6)  # uniform: covers everything
