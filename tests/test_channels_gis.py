"""Channel import from GIS files and the RFC 7946 export (channels/gis.py, `navsim channels import|show`).

Every GIS file here is written by the test (no network, no pyogrio needed).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pyproj
import pytest
from click.testing import CliRunner

from channels.errors import ChannelFileError, NavsimError
from channels.generate import generate_channels
from channels.geojson import to_geojson
from channels.gis import derive_centerline, import_channel, local_to_lonlat, lonlat_to_local, utm_crs
from channels.loader import load_channel
from channels.tables import Frame
from cli.channels import channels
from tests.cli_helpers import assert_one_line_error

#: A frame in the North Sea (WGS 84 / UTM 31N), for channels drawn in local metres.
NORTH_SEA = Frame("EPSG:32631", 500000.0, 5800000.0)


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def _lonlat(frame: Frame, xy: np.ndarray) -> list[list[float]]:
    """Local points as RFC 7946 positions, computed with pyproj directly (not the module under test)."""
    to_lonlat = pyproj.Transformer.from_crs(frame.crs, "EPSG:4326", always_xy=True)
    lon, lat = to_lonlat.transform(xy[:, 0] + frame.origin_easting_m, xy[:, 1] + frame.origin_northing_m)
    return [[float(a), float(b)] for a, b in zip(lon, lat, strict=True)]


def _line(coords: list, **properties) -> dict:
    return {"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords}, "properties": properties}


def _collection(*features: dict, **properties) -> dict:
    return {"type": "FeatureCollection", "properties": properties, "features": list(features)}


def _write(path: Path, document: object) -> Path:
    path.write_text(json.dumps(document) if not isinstance(document, str) else document, encoding="utf-8")
    return path


def _s_curve_features(frame: Frame = NORTH_SEA) -> tuple[dict, dict, dict]:
    s = load_channel("s-curve")
    return (_line(_lonlat(frame, s.left_margin), role="left_margin"),
            _line(_lonlat(frame, s.right_margin), role="right_margin"),
            _line(_lonlat(frame, s.centerline), role="centerline"))


def _max_error(a, b) -> float:
    return max(float(np.max(np.abs(getattr(a, k) - getattr(b, k)))) for k in
               ("centerline", "left_margin", "right_margin"))


# ------------------------------------------------------------------ export
def test_export_is_rfc7946_lonlat_through_the_frame() -> None:
    ps = load_channel("porto-sudeste")
    document = json.loads(json.dumps(to_geojson(ps)))
    entrance = document["features"][2]["geometry"]["coordinates"][0]
    # the frame origin is the entrance: Sepetiba Bay, Brazil (not local metres off the coast of Africa)
    assert entrance == pytest.approx([ps.frame.origin_lon_deg, ps.frame.origin_lat_deg], abs=1e-5)
    assert "RFC 7946" in document["properties"]["coordinates"] and "units" not in document["properties"]
    assert [f["properties"]["role"] for f in document["features"][:3]] == ["left_margin", "right_margin",
                                                                           "centerline"]
    with pytest.raises(ChannelFileError, match=r"no \[frame\].*--geojson-local"):
        to_geojson(load_channel("straight"))


def test_show_geojson_without_frame_is_one_line_error_and_local_option_says_so(runner: CliRunner,
                                                                              tmp_path: Path) -> None:
    png, out = tmp_path / "s.png", tmp_path / "s.geojson"
    result = runner.invoke(channels, ["show", "straight", "-o", str(png), "--geojson", str(out)])
    assert_one_line_error(result, "frame", "--geojson-local")
    assert not png.exists() and not out.exists()
    local = tmp_path / "local.geojson"
    result = runner.invoke(channels, ["show", "straight", "-o", str(png), "--geojson-local", str(local)])
    assert result.exit_code == 0, result.output
    properties = json.loads(local.read_text())["properties"]
    assert properties["units"] == "m" and "NOT longitude/latitude" in properties["coordinates"]
    # and re-importing it is refused with a reason instead of misplacing the channel
    again = runner.invoke(channels, ["import", str(local), "--out", str(tmp_path / "x.toml")])
    assert_one_line_error(again, "local metres", "--geojson")


# ------------------------------------------------------------------ round trips
def test_porto_sudeste_round_trip_through_the_cli(runner: CliRunner, tmp_path: Path) -> None:
    ps = load_channel("porto-sudeste")
    exported, out = tmp_path / "ps.geojson", tmp_path / "ps.toml"
    result = runner.invoke(channels, ["show", "porto-sudeste", "-o", str(tmp_path / "ps.png"), "--geojson",
                                      str(exported)])
    assert result.exit_code == 0, result.output
    result = runner.invoke(channels, ["import", str(exported), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "EPSG:32723" in result.output
    checked = runner.invoke(channels, ["check", str(out)])
    assert checked.exit_code == 0, checked.output
    back = load_channel(out)
    assert back.frame.crs == ps.frame.crs
    assert (back.frame.origin_easting_m, back.frame.origin_northing_m) == (605845.0, 7456261.0)
    assert back.min_depth_m == ps.min_depth_m and back.name == ps.name
    assert _max_error(back, ps) <= 0.1
    # before the file's millimetre rounding the lon/lat round trip is far below that
    left = np.array(json.loads(exported.read_text())["features"][0]["geometry"]["coordinates"])
    assert float(np.max(np.abs(lonlat_to_local(ps.frame, left, "t") - ps.left_margin))) < 1e-3


def test_generated_channel_round_trip_without_properties(tmp_path: Path) -> None:
    """A generated channel given a frame, exported, its properties dropped (as a GIS edit may do): the UTM zone
    is chosen from the data and the origin is the entrance, so the same frame comes back."""
    made, _ = generate_channels(3, 1)
    text = made[0].toml.replace("\n[geometry]", "\n[frame]\ncrs = \"EPSG:32631\"\norigin_easting_m = 500000.0\n"
                                                "origin_northing_m = 5800000.0\n\n[geometry]")
    source = tmp_path / "gen.toml"
    source.write_text(text)
    channel = load_channel(source)
    document = to_geojson(channel)
    document["properties"] = {}
    path = _write(tmp_path / "gen.geojson", document)
    imported = import_channel(path, depth_m=19.0)
    back = imported.channel
    assert imported.crs == "EPSG:32631" and "UTM zone" in imported.crs_reason
    assert (back.frame.origin_easting_m, back.frame.origin_northing_m) == (500000.0, 5800000.0)
    assert _max_error(back, channel) <= 0.1
    assert any("provenance" in d for d in imported.defaults)
    assert 'provenance = "approximate"' in imported.text and "Default: provenance" in imported.text


def test_utm_zone_choice() -> None:
    assert utm_crs(-43.97, -23.0) == "EPSG:32723"
    assert utm_crs(3.0, 52.0) == "EPSG:32631"
    assert utm_crs(-0.5, 51.5) == "EPSG:32630"
    assert utm_crs(180.0, 10.0) == "EPSG:32660" and utm_crs(-180.0, -10.0) == "EPSG:32701"


def test_crs_and_origin_options(runner: CliRunner, tmp_path: Path) -> None:
    path = _write(tmp_path / "sc.geojson", _collection(*_s_curve_features()))
    origin_lat, origin_lon = 52.33, 3.01
    out = tmp_path / "sc.toml"
    result = runner.invoke(channels, ["import", str(path), "--out", str(out), "--crs", "EPSG:25831", "--origin",
                                      f"{origin_lat},{origin_lon}", "--depth-m", "15", "--name", "my-sc"])
    assert result.exit_code == 0, result.output
    back = load_channel(out)
    assert back.frame.crs == "EPSG:25831" and back.name == "my-sc" and back.min_depth_m == 15.0
    e, n = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:25831", always_xy=True).transform(origin_lon, origin_lat)
    assert (back.frame.origin_easting_m, back.frame.origin_northing_m) == (round(e), round(n))
    assert back.frame.origin_lat_deg == pytest.approx(origin_lat, abs=1e-4)
    # local = CRS - origin: the channel's entrance, given in EPSG:32631 as (500000, 5800000), lies there
    entrance = pyproj.Transformer.from_crs("EPSG:32631", "EPSG:25831", always_xy=True).transform(500000.0, 5800000.0)
    np.testing.assert_allclose(back.centerline[0], np.array(entrance) - [round(e), round(n)], atol=0.01)
    # ETRS89 and WGS 84 differ by well under a metre here, so the shape is kept
    assert back.length_m == pytest.approx(load_channel("s-curve").length_m, rel=1e-3)


def test_two_lines_without_roles_and_derived_centerline(tmp_path: Path) -> None:
    """Fallback rule: the right margin first and drawn end-to-entrance, the left one second: both are found."""
    s = load_channel("s-curve")
    features = (_line(_lonlat(NORTH_SEA, s.right_margin[::-1])), _line(_lonlat(NORTH_SEA, s.left_margin)))
    imported = import_channel(_write(tmp_path / "two.geojson", _collection(*features)), depth_m=19.0)
    back = imported.channel
    assert imported.derived_centerline and any("centerline derived" in d for d in imported.defaults)
    # the first line's first vertex is the entrance: here the channel's end, so the channel comes back reversed,
    # in a frame whose origin is that entrance (the derived centerline's first point), rounded to metres
    assert imported.crs == "EPSG:32631"
    shift = np.array([back.frame.origin_easting_m - 500000.0, back.frame.origin_northing_m - 5800000.0])
    np.testing.assert_allclose(shift, [4500.0, 7100.0], atol=0.5)
    np.testing.assert_allclose(back.left_margin + shift, s.right_margin[::-1], atol=0.01)
    np.testing.assert_allclose(back.right_margin + shift, s.left_margin[::-1], atol=0.01)
    # the derived centerline runs mid-channel: 125 m from both margins of the 250 m channel
    from shapely.geometry import LineString, Point

    left, right = LineString(back.left_margin), LineString(back.right_margin)
    for x, y in back.centerline[::20]:
        assert left.distance(Point(x, y)) == pytest.approx(125.0, abs=1.0)
        assert right.distance(Point(x, y)) == pytest.approx(125.0, abs=1.0)
    assert back.length_m == pytest.approx(s.length_m, rel=2e-3)


def test_porto_sudeste_margins_only_give_its_centerline_and_legs(tmp_path: Path) -> None:
    ps = load_channel("porto-sudeste")
    margins = [_line(_lonlat(ps.frame, getattr(ps, role)), role=role) for role in ("left_margin", "right_margin")]
    back = import_channel(_write(tmp_path / "m.geojson", _collection(*margins)), depth_m=19.0).channel
    from shapely.geometry import LineString, Point

    true_center = LineString(ps.centerline)
    assert max(true_center.distance(Point(p)) for p in back.centerline) < 0.05
    # densely sampled legs are still found (leg reference = length-weighted median heading)
    assert [round(leg.heading_deg, 1) for leg in back.legs] == [58.0, 85.0, 30.0]
    assert [round(b.deflection_deg) for b in back.bends] == [27, -55]


def test_derive_centerline_of_parallel_lines() -> None:
    left = np.array([[0.0, 100.0], [1000.0, 100.0]])
    right = np.array([[0.0, -100.0], [400.0, -100.0], [1000.0, -100.0]])
    center = derive_centerline(left, right, step_m=100.0)
    np.testing.assert_allclose(center[:, 1], 0.0)
    np.testing.assert_allclose(center[[0, -1], 0], [0.0, 1000.0])
    assert len(center) == 11


def test_buoys_are_joined_in_order(tmp_path: Path) -> None:
    left, right, center = _s_curve_features()
    buoys = [{"type": "Feature", "geometry": {"type": "Point", "coordinates": c},
              "properties": {"role": "left_margin", "order": k}}
             for k, c in enumerate(left["geometry"]["coordinates"])]
    rng = np.random.default_rng(0)
    shuffled = [buoys[k] for k in rng.permutation(len(buoys))]
    by_points = import_channel(_write(tmp_path / "b.geojson", _collection(*shuffled, right, center)), depth_m=19.0)
    by_line = import_channel(_write(tmp_path / "l.geojson", _collection(left, right, center)), depth_m=19.0)
    np.testing.assert_array_equal(by_points.channel.left_margin, by_line.channel.left_margin)


def test_coordinates_are_reversible_through_the_frame() -> None:
    ps = load_channel("porto-sudeste")
    lonlat = local_to_lonlat(ps.frame, ps.centerline, "ps")
    np.testing.assert_allclose(lonlat_to_local(ps.frame, lonlat, "ps"), ps.centerline, atol=1e-6)
    with pytest.raises(ChannelFileError, match="no \\[frame\\]"):
        local_to_lonlat(None, ps.centerline, "straight")


# ------------------------------------------------------------------ bad inputs
def _bad_cases() -> dict[str, tuple[object, list[str], tuple[str, ...]]]:
    left, right, center = _s_curve_features()
    polygon = {"type": "Feature", "properties": {"role": "centerline"},
               "geometry": {"type": "Polygon", "coordinates": [[[3, 52], [3.1, 52], [3.1, 52.1], [3, 52]]]}}
    far = _line([[3.0, 52.0], [3.0, 95.0]], role="right_margin")
    metres = _line([[500000.0, 5800000.0], [501000.0, 5800000.0]], role="right_margin")
    buoy = {"type": "Feature", "geometry": {"type": "Point", "coordinates": [3.0, 52.0]},
            "properties": {"role": "left_margin", "order": 1}}
    depth = ["--depth-m", "19"]
    return {
        "not-json": ("{not json", depth, ("not valid JSON", "line 1")),
        "not-collection": ({"type": "Feature", "geometry": None, "properties": {}}, depth,
                           ("not a GeoJSON FeatureCollection", "'Feature'")),
        "no-lines": (_collection(), depth, ("no features",)),
        "unknown-role": (_collection(left, right, _line(center["geometry"]["coordinates"], role="middle")), depth,
                         ("unknown role 'middle'", "feature 2")),
        "duplicate-role": (_collection(left, right, center, _line(left["geometry"]["coordinates"],
                                                                  role="left_margin")), depth,
                           ("duplicate role 'left_margin'", "feature 0", "feature 3")),
        "missing-margin": (_collection(left, center), depth, ("no right_margin",)),
        "latitude-out-of-range": (_collection(left, far, center), depth, ("feature 1", "latitude [-90, 90]")),
        "projected-metres": (_collection(left, metres, center), depth, ("feature 1", "projected metres")),
        "wrong-geometry": (_collection(left, right, polygon), depth, ("feature 2", "geometry type 'Polygon'")),
        "role-missing-on-one": (_collection(left, right, _line(center["geometry"]["coordinates"])), depth,
                                ("feature 2", "has no 'role'")),
        "three-lines-no-roles": (_collection(*(_line(f["geometry"]["coordinates"]) for f in (left, right, center))),
                                 depth, ("exactly two LineStrings", "3 LineString(s)")),
        "buoys-same-order": (_collection(buoy, dict(buoy), right, center), depth, ("same order",)),
        "buoy-without-order": (_collection({**buoy, "properties": {"role": "left_margin"}}, right, center), depth,
                               ("needs an 'order'",)),
        "old-crs-member": ({**_collection(left, right, center), "crs": {"type": "name", "properties":
                                                                       {"name": "EPSG:31983"}}}, depth,
                           ("RFC 7946", "EPSG:4326")),
        "no-depth": (_collection(left, right, center), [], ("no depth", "--depth-m")),
        "geographic-crs": (_collection(left, right, center), [*depth, "--crs", "EPSG:4326"],
                           ("--crs", "not a projected CRS")),
        "unknown-crs": (_collection(left, right, center), [*depth, "--crs", "EPSG:99999999"],
                        ("--crs", "unknown CRS")),
        "bad-origin": (_collection(left, right, center), [*depth, "--origin", "52.3"], ("--origin", "LAT,LON")),
        "origin-out-of-range": (_collection(left, right, center), [*depth, "--origin", "95.0,3.0"],
                                ("--origin", "out of range")),
        "not-a-channel": (_collection(left, _line(left["geometry"]["coordinates"][::-1], role="right_margin"),
                                      center), depth, ("geometry.left_margin/right_margin",)),
    }


@pytest.mark.parametrize("case", sorted(_bad_cases()))
def test_bad_gis_files_give_one_line_errors(runner: CliRunner, tmp_path: Path, case: str) -> None:
    document, options, fragments = _bad_cases()[case]
    path = _write(tmp_path / f"{case}.geojson", document)
    out = tmp_path / "out.toml"
    result = runner.invoke(channels, ["import", str(path), "--out", str(out), *options])
    line = assert_one_line_error(result, *fragments)
    assert str(path) in line or "--" in line
    assert not out.exists()


def test_other_formats_need_pyogrio(runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "channel.gpkg"
    path.write_bytes(b"SQLite format 3\x00")
    monkeypatch.setitem(sys.modules, "pyogrio", None)  # makes `import pyogrio` raise ImportError
    with pytest.raises(NavsimError, match=r"pip install navsim\[gis\]"):
        import_channel(path, depth_m=19.0)
    result = runner.invoke(channels, ["import", str(path), "--out", str(tmp_path / "c.toml"), "--depth-m", "19"])
    assert_one_line_error(result, "channel.gpkg", "navsim[gis]")
