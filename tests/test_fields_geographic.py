"""Geographic current and depth grids reprojected onto a channel's frame (navsim/fields/geographic.py).

The NetCDF files are written here in CF conventions with xarray's scipy engine (NetCDF3; no netCDF4 needed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyproj
import pytest
from click.testing import CliRunner

from channels.loader import load_channel
from channels.tables import Frame
from cli.channels import channels
from navsim.errors import SimulationInputError
from navsim.fields.bathymetry import channel_depth_field
from navsim.fields.geographic import grid_north_azimuth_deg, load_channel_field, load_field_grid
from tests.cli_helpers import assert_one_line_error

xr = pytest.importorskip("xarray")

#: Around Porto Sudeste (lon -43.97..-43.84, lat -23.00..-22.94); latitude stored north to south, as many
#: model outputs do.
LON = np.round(np.arange(-44.02, -43.795, 0.005), 6)
LAT = np.round(np.arange(-22.90, -23.035, -0.005), 6)


def _cf_dataset(u: np.ndarray, v: np.ndarray, lon: np.ndarray = LON, lat: np.ndarray = LAT,
                units: str = "m s-1") -> object:
    return xr.Dataset(
        {"uo": (("lat", "lon"), u, {"units": units, "standard_name": "eastward_sea_water_velocity"}),
         "vo": (("lat", "lon"), v, {"units": units, "standard_name": "northward_sea_water_velocity"})},
        coords={"lon": ("lon", lon, {"units": "degrees_east", "standard_name": "longitude"}),
                "lat": ("lat", lat, {"units": "degrees_north", "standard_name": "latitude"})},
        attrs={"Conventions": "CF-1.8"},
    )


def _write_nc(path: Path, ds: object) -> Path:
    ds.to_netcdf(path, engine="scipy")
    return path


def _node_lonlat(grid, frame: Frame) -> tuple[np.ndarray, np.ndarray]:
    """WGS 84 lon/lat of every node of a local grid, with pyproj directly."""
    gx, gy = np.meshgrid(grid.x0 + grid.dx * np.arange(grid.nx), grid.y0 + grid.dy * np.arange(grid.ny))
    to_lonlat = pyproj.Transformer.from_crs(frame.crs, "EPSG:4326", always_xy=True)
    return to_lonlat.transform(gx + frame.origin_easting_m, gy + frame.origin_northing_m)


def _true_north_azimuth(frame: Frame, lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
    """Grid azimuth of true north, deg, by finite differences (independent of pyproj's convergence)."""
    to_crs = pyproj.Transformer.from_crs("EPSG:4326", frame.crs, always_xy=True)
    e0, n0 = to_crs.transform(lon, lat)
    e1, n1 = to_crs.transform(lon, lat + 1e-5)
    return np.degrees(np.arctan2(np.asarray(e1) - e0, np.asarray(n1) - n0))


def test_cf_netcdf_linear_field_round_trips_onto_the_frame(tmp_path: Path) -> None:
    """A field linear in lon/lat (exact under bilinear sampling), in cm/s: the local grid holds it, converted
    to m/s and rotated to grid north, at every node."""
    ps = load_channel("porto-sudeste")
    glon, glat = np.meshgrid(LON, LAT)
    u = 20.0 + 100.0 * (glon + 44.0)  # cm/s
    v = -30.0 + 200.0 * (glat + 23.0)
    path = _write_nc(tmp_path / "current.nc", _cf_dataset(u, v, units="cm/s"))
    loaded = load_channel_field(ps, path, resolution_m=200.0)
    grid = loaded.grid
    assert grid.dx == grid.dy == 200.0 and grid.x0 % 200.0 == 0.0
    lon, lat = _node_lonlat(grid, ps.frame)
    ue, vn = (20.0 + 100.0 * (lon + 44.0)) / 100.0, (-30.0 + 200.0 * (lat + 23.0)) / 100.0
    theta = np.radians(_true_north_azimuth(ps.frame, lon, lat))
    expected_u = ue * np.cos(theta) + vn * np.sin(theta)
    expected_v = -ue * np.sin(theta) + vn * np.cos(theta)
    np.testing.assert_allclose(grid.values[..., 0], expected_u, atol=1e-5)
    np.testing.assert_allclose(grid.values[..., 1], expected_v, atol=1e-5)
    # the same file through the plain loader, given the frame, is the same grid
    again = load_field_grid(path, frame=ps.frame, resolution_m=200.0)
    np.testing.assert_array_equal(again.values, grid.values)
    assert "longitude/latitude" in loaded.source and loaded.source_crs == "EPSG:4326"


def test_meridian_convergence_rotation_near_a_zone_edge(tmp_path: Path) -> None:
    """At 60 N, 2.9 deg east of the UTM 32N central meridian, grid north is ~2.5 deg off true north: a 1 m/s
    current towards true north has a 4 cm/s grid-west component there."""
    frame = Frame("EPSG:32632", 665000.0, 6655000.0)  # ~11.9 E, 60.0 N
    to_lonlat = pyproj.Transformer.from_crs(frame.crs, "EPSG:4326", always_xy=True)
    lon0, lat0 = to_lonlat.transform(frame.origin_easting_m, frame.origin_northing_m)
    lon = np.round(np.arange(lon0 - 0.1, lon0 + 0.1, 0.01), 6)
    lat = np.round(np.arange(lat0 - 0.05, lat0 + 0.05, 0.005), 6)
    ones = np.ones((lat.size, lon.size))
    path = _write_nc(tmp_path / "north.nc", _cf_dataset(0.0 * ones, ones, lon=lon, lat=lat))
    grid = load_field_grid(path, frame=frame, resolution_m=250.0)
    glon, glat = _node_lonlat(grid, frame)
    theta = _true_north_azimuth(frame, glon, glat)
    pyproj_theta = grid_north_azimuth_deg(frame.crs, glon, glat)
    np.testing.assert_allclose(pyproj_theta, theta, atol=1e-3)  # the sign convention of meridian_convergence
    assert float(np.mean(theta)) == pytest.approx(-2.5, abs=0.1)  # true north to the grid's west, deg
    np.testing.assert_allclose(grid.values[..., 0], np.sin(np.radians(theta)), atol=1e-9)
    np.testing.assert_allclose(grid.values[..., 1], np.cos(np.radians(theta)), atol=1e-9)
    np.testing.assert_allclose(np.hypot(grid.values[..., 0], grid.values[..., 1]), 1.0, atol=1e-12)


def test_lonlat_csv_and_npz_and_0_360_longitudes(tmp_path: Path) -> None:
    ps = load_channel("porto-sudeste")
    glon, glat = np.meshgrid(LON, LAT[::-1])
    u, v = 0.1 + 0.0 * glon, 0.2 + 0.0 * glat
    np.savez(tmp_path / "g.npz", lon=LON, lat=LAT[::-1], u=u, v=v)
    rows = ["lon,lat,u,v"] + [f"{a},{b},{c},{d}" for a, b, c, d in zip(glon.ravel(), glat.ravel(), u.ravel(),
                                                                       v.ravel(), strict=True)]
    (tmp_path / "g.csv").write_text("\n".join(rows) + "\n")
    np.savez(tmp_path / "g360.npz", longitude=LON + 360.0, latitude=LAT[::-1], u=u, v=v)
    grids = [load_channel_field(ps, tmp_path / name, resolution_m=500.0).grid
             for name in ("g.npz", "g.csv", "g360.npz")]
    for grid in grids[1:]:
        np.testing.assert_allclose(grid.values, grids[0].values, atol=1e-12)
    speed = np.hypot(grids[0].values[..., 0], grids[0].values[..., 1])
    np.testing.assert_allclose(speed, np.hypot(0.1, 0.2), atol=1e-12)  # a rotation keeps the speed


def test_projected_source_crs_from_cf_grid_mapping(tmp_path: Path) -> None:
    """A grid in SIRGAS 2000 / UTM 23S (EPSG:31983) named by a CF grid_mapping crs_wkt lands on the WGS 84 /
    UTM 23S frame almost unchanged (the two datums agree to well under a metre; same projection, no rotation)."""
    ps = load_channel("porto-sudeste")
    e = ps.frame.origin_easting_m + np.arange(-3000.0, 16001.0, 250.0)
    n = ps.frame.origin_northing_m + np.arange(-3000.0, 10001.0, 250.0)
    ge, gn = np.meshgrid(e, n)
    u = 1e-4 * (ge - ps.frame.origin_easting_m)
    ds = xr.Dataset({"u": (("y", "x"), u, {"units": "m/s", "grid_mapping": "crs"}),
                     "v": (("y", "x"), 0.5 + 0.0 * u, {"units": "m/s", "grid_mapping": "crs"}),
                     "crs": ((), 0, {"grid_mapping_name": "transverse_mercator",
                                     "crs_wkt": pyproj.CRS("EPSG:31983").to_wkt()})},
                    coords={"x": ("x", e, {"units": "m"}), "y": ("y", n, {"units": "m"})})
    path = _write_nc(tmp_path / "sirgas.nc", ds)
    loaded = load_channel_field(ps, path)
    grid = loaded.grid
    assert grid.dx == 250.0 and loaded.max_rotation_deg < 1e-6
    gx = grid.x0 + grid.dx * np.arange(grid.nx)
    np.testing.assert_allclose(grid.values[0, :, 0], 1e-4 * gx, atol=1e-4)  # within 1 m of position
    np.testing.assert_allclose(grid.values[..., 1], 0.5, atol=1e-9)


def test_geographic_depth_grid_of_a_channel(tmp_path: Path) -> None:
    """A [bathymetry] grid file in lon/lat is reprojected through the channel's frame, not rotated."""
    glon, glat = np.meshgrid(LON, LAT)
    depth = 15.0 + 0.0 * glon
    ds = xr.Dataset({"depth": (("lat", "lon"), depth, {"units": "m", "positive": "down"})},
                    coords={"lon": ("lon", LON, {"units": "degrees_east"}),
                            "lat": ("lat", LAT, {"units": "degrees_north"})})
    _write_nc(tmp_path / "depth.nc", ds)
    text = (Path(load_channel("porto-sudeste").path).read_text()
            .replace('grid_margin_m = 1000.0\nnotes = "Dredged', 'grid = "depth.nc"\nnotes = "Dredged'))
    assert 'grid = "depth.nc"' in text
    (tmp_path / "ps.toml").write_text(text)
    field = channel_depth_field(load_channel(tmp_path / "ps.toml"))
    np.testing.assert_allclose(field.values[..., 0], 15.0)
    assert field.dx == pytest.approx(512.0)  # 0.005 deg of longitude at 23 S, rounded to the metre


@pytest.mark.parametrize("case, fragments", [
    ("bad-units", ("variable 'uo'", "furlongs", "expected m/s")),
    ("bad-axis-units", ("axis 'lon'", "radians")),
    ("outside", ("channel 'porto-sudeste' extends outside field",)),
    ("no-frame", ("not the local frame", "channel 'straight' has none")),
])
def test_bad_geographic_grids_are_one_line_errors(tmp_path: Path, case: str, fragments: tuple[str, ...]) -> None:
    glon, glat = np.meshgrid(LON, LAT)
    zeros = 0.0 * glon
    channel = "porto-sudeste"
    if case == "bad-units":
        ds = _cf_dataset(zeros, zeros, units="furlongs/fortnight")
    elif case == "bad-axis-units":
        ds = _cf_dataset(zeros, zeros)
        ds["lon"].attrs["units"] = "radians"
    elif case == "outside":
        ds = _cf_dataset(zeros[:, :10], zeros[:, :10], lon=LON[:10])  # stops west of the channel's end
    else:
        ds, channel = _cf_dataset(zeros, zeros), "straight"
    path = _write_nc(tmp_path / f"{case}.nc", ds)
    with pytest.raises(SimulationInputError):
        load_channel_field(load_channel(channel), path)
    result = CliRunner().invoke(channels, ["import-field", str(path), "--channel", channel, "--out",
                                           str(tmp_path / "out.npz")])
    line = assert_one_line_error(result, *fragments)
    assert case == "outside" or str(path) in line
    assert not (tmp_path / "out.npz").exists()


def test_import_field_cli_writes_a_local_grid(tmp_path: Path) -> None:
    glon, glat = np.meshgrid(LON, LAT)
    path = _write_nc(tmp_path / "c.nc", _cf_dataset(0.3 + 0.0 * glon, 0.0 * glat))
    out = tmp_path / "local.npz"
    result = CliRunner().invoke(channels, ["import-field", str(path), "--channel", "porto-sudeste", "--out", str(out),
                                           "--resolution-m", "250"])
    assert result.exit_code == 0, result.output
    assert "covers channel 'porto-sudeste'" in result.output and "meridian convergence" in result.output
    grid = load_field_grid(out)  # a plain local-frame grid now
    assert grid.dx == 250.0
    np.testing.assert_allclose(np.hypot(grid.values[..., 0], grid.values[..., 1]), 0.3, atol=1e-12)
