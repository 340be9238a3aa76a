"""Channel names, paths and GeoJSON export."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import channels
from channels.errors import ChannelFileError
from channels.geojson import to_geojson
from channels.loader import DATA_DIR, list_channels, load_channel


def test_builtin_names_and_paths(tmp_path: Path) -> None:
    assert list_channels() == ["porto-sudeste", "s-curve", "straight"]
    by_dash, by_underscore = load_channel("porto-sudeste"), load_channel("porto_sudeste")
    assert by_dash.path == by_underscore.path == DATA_DIR / "porto_sudeste.toml"
    copy = tmp_path / "copy.toml"
    shutil.copy(DATA_DIR / "s_curve.toml", copy)
    from_path = load_channel(copy)
    assert from_path.path == copy and from_path.name == "s-curve"
    np.testing.assert_array_equal(from_path.waypoints, load_channel(str(copy)).waypoints)


def test_lazy_package_exports() -> None:
    assert channels.load_channel is load_channel
    assert channels.get_scenario("E08").name == "E08"
    with pytest.raises(AttributeError):
        _ = channels.no_such_name


def test_geojson_structure() -> None:
    channel = load_channel("porto-sudeste")
    collection = json.loads(json.dumps(to_geojson(channel, coordinates="local")))
    assert collection["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in collection["features"]]
    assert kinds[:3] == ["left_margin", "right_margin", "centerline"]
    assert kinds[3:] == ["waypoint"] * channel.n_waypoints
    for feature, source in zip(
        collection["features"][:3], (channel.left_margin, channel.right_margin, channel.centerline), strict=True
    ):
        assert feature["type"] == "Feature" and feature["geometry"]["type"] == "LineString"
        np.testing.assert_allclose(feature["geometry"]["coordinates"], source)
    points = collection["features"][3:]
    assert [p["properties"]["index"] for p in points] == list(range(channel.n_waypoints))
    np.testing.assert_allclose([p["properties"]["station_m"] for p in points], channel.waypoint_stations_m)
    np.testing.assert_allclose([p["geometry"]["coordinates"] for p in points], channel.waypoints)
    assert all(p["geometry"]["type"] == "Point" for p in points)
    properties = collection["properties"]
    assert properties["crs"] == "EPSG:32723" and properties["units"] == "m"
    assert properties["origin"]["easting_m"] == 605845.0 and properties["provenance"] == "approximate"
    assert "local metres" in properties["coordinates"]


def test_geojson_in_crs_translates_by_the_origin() -> None:
    channel = load_channel("porto-sudeste")
    projected = to_geojson(channel, coordinates="crs")
    first = projected["features"][3]["geometry"]["coordinates"]
    assert first == [605845.0, 7456261.0]
    straight = load_channel("straight")
    assert "crs" not in to_geojson(straight, coordinates="local")["properties"]
    with pytest.raises(ChannelFileError, match="frame"):
        to_geojson(straight, coordinates="crs")
