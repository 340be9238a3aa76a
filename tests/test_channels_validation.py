"""Every validation error of the channel loader, each on a deliberately broken file."""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from channels.errors import ChannelFileError, NavsimError
from channels.loader import load_channel


def valid_document() -> dict[str, Any]:
    """A 2000 m straight channel due north, 200 m wide: valid as is."""
    return {
        "name": "test",
        "title": "Test channel",
        "source": "tests",
        "provenance": "synthetic",
        "geometry": {
            "min_depth_m": 19.0,
            "waypoint_spacing_m": 500.0,
            "centerline": [[0.0, 0.0], [0.0, 2000.0]],
            "left_margin": [[-100.0, 0.0], [-100.0, 2000.0]],
            "right_margin": [[100.0, 0.0], [100.0, 2000.0]],
        },
        "tidal_current": {
            "flood_towards_deg": 0.0,
            "ebb_towards_deg": [[0.0, 180.0], [1000.0, 185.0]],
            "reference_station_m": 1000.0,
            "decay_length_m": 500.0,
            "min_speed_ratio": 0.5,
        },
        "frame": {"crs": "EPSG:32723", "origin_easting_m": 600000.0, "origin_northing_m": 7450000.0},
    }


def write(tmp_path: Path, document: dict[str, Any]) -> Path:
    path = tmp_path / "broken.toml"
    path.write_bytes(tomli_w.dumps(document).encode())
    return path


def setter(*keys: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def apply(document: dict[str, Any]) -> None:
        table = document
        for key in keys[:-1]:
            table = table[key]
        table[keys[-1]] = value

    return apply


def deleter(*keys: str) -> Callable[[dict[str, Any]], None]:
    def apply(document: dict[str, Any]) -> None:
        table = document
        for key in keys[:-1]:
            table = table[key]
        del table[keys[-1]]

    return apply


G = "geometry"
NAN = float("nan")

BROKEN = {
    # (mutation, field named in the message, words of the problem)
    "unknown top-level key": (setter("colour", value="blue"), "colour", "unknown key"),
    "unknown geometry key": (setter(G, "width_m", value=200.0), "geometry.width_m", "unknown key"),
    "unknown tidal key": (setter("tidal_current", "speed_kn", value=1.0), "tidal_current.speed_kn", "unknown key"),
    "unknown frame key": (setter("frame", "zone", value=23), "frame.zone", "unknown key"),
    "missing source": (deleter("source"), "source", "missing"),
    "missing geometry": (deleter(G), "geometry", "missing"),
    "missing left margin": (deleter(G, "left_margin"), "geometry.left_margin", "missing"),
    "missing tidal reference": (
        deleter("tidal_current", "reference_station_m"),
        "tidal_current.reference_station_m",
        "missing",
    ),
    "depth is a string": (setter(G, "min_depth_m", value="19"), "geometry.min_depth_m", "must be a number"),
    "depth is a boolean": (setter(G, "min_depth_m", value=True), "geometry.min_depth_m", "must be a number"),
    "name is a number": (setter("name", value=3), "name", "must be a string"),
    "geometry is not a table": (setter(G, value=[1, 2]), "geometry", "must be a table"),
    "point is not a pair": (
        setter(G, "centerline", value=[[0.0, 0.0], [0.0, 1.0, 2.0]]),
        "geometry.centerline[1]",
        "pair",
    ),
    "polyline is not a list": (setter(G, "right_margin", value="none"), "geometry.right_margin", "list"),
    "unknown provenance": (setter("provenance", value="guess"), "provenance", "must be one of"),
    "one-point centerline": (setter(G, "centerline", value=[[0.0, 0.0]]), "geometry.centerline", "at least two"),
    "non-finite margin": (
        setter(G, "left_margin", value=[[-100.0, NAN], [-100.0, 2000.0]]),
        "geometry.left_margin",
        "not finite",
    ),
    "infinite centerline": (
        setter(G, "centerline", value=[[0.0, 0.0], [float("inf"), 2000.0]]),
        "geometry.centerline",
        "not finite",
    ),
    "repeated point": (
        setter(G, "right_margin", value=[[100.0, 0.0], [100.0, 0.0], [100.0, 2000.0]]),
        "geometry.right_margin",
        "coincide",
    ),
    "self-intersecting margin": (
        setter(
            G,
            "left_margin",
            value=[[-100.0, 0.0], [-100.0, 1000.0], [-50.0, 1000.0], [-50.0, 900.0], [-120.0, 950.0], [-100.0, 2000.0]],
        ),
        "geometry.left_margin",
        "intersects itself",
    ),
    "margins cross": (
        setter(G, "right_margin", value=[[100.0, 0.0], [100.0, 1000.0], [-150.0, 1100.0], [100.0, 2000.0]]),
        "geometry.left_margin/right_margin",
        "cross",
    ),
    "margins swapped": (
        lambda d: d[G].update(left_margin=d[G]["right_margin"], right_margin=d[G]["left_margin"]),
        "geometry.left_margin/right_margin",
        "starboard",
    ),
    "right margin reversed": (
        lambda d: d[G].update(right_margin=d[G]["right_margin"][::-1]),
        "geometry.left_margin/right_margin",
        "not a valid polygon",
    ),
    "centerline leaves the channel": (
        setter(G, "centerline", value=[[0.0, 0.0], [0.0, 1000.0], [150.0, 1500.0], [0.0, 2000.0]]),
        "geometry.centerline",
        "leaves the channel polygon",
    ),
    "zero depth": (setter(G, "min_depth_m", value=0.0), "geometry.min_depth_m", "> 0"),
    "negative depth": (setter(G, "min_depth_m", value=-3.0), "geometry.min_depth_m", "> 0"),
    "zero spacing": (setter(G, "waypoint_spacing_m", value=0.0), "geometry.waypoint_spacing_m", "> 0"),
    "negative spacing": (setter(G, "waypoint_spacing_m", value=-650.0), "geometry.waypoint_spacing_m", "> 0"),
    "spacing longer than the channel": (
        setter(G, "waypoint_spacing_m", value=2500.0),
        "geometry.waypoint_spacing_m",
        "longer than the channel",
    ),
    "ratio above one": (
        setter("tidal_current", "min_speed_ratio", value=1.5),
        "tidal_current.min_speed_ratio",
        "[0, 1]",
    ),
    "reference off the channel": (
        setter("tidal_current", "reference_station_m", value=2500.0),
        "tidal_current.reference_station_m",
        "must lie on the channel",
    ),
    "zero decay": (setter("tidal_current", "decay_length_m", value=0.0), "tidal_current.decay_length_m", "> 0"),
    "zero grid resolution": (
        setter("tidal_current", "grid_resolution_m", value=0.0),
        "tidal_current.grid_resolution_m",
        "> 0",
    ),
    "direction out of range": (
        setter("tidal_current", "flood_towards_deg", value=400.0),
        "tidal_current.flood_towards_deg",
        "[0, 360)",
    ),
    "direction stations decrease": (
        setter("tidal_current", "ebb_towards_deg", value=[[500.0, 180.0], [100.0, 185.0]]),
        "tidal_current.ebb_towards_deg",
        "increase",
    ),
    "direction is a string": (
        setter("tidal_current", "ebb_towards_deg", value="ebb"),
        "tidal_current.ebb_towards_deg",
        "list",
    ),
    "empty direction table": (
        setter("tidal_current", "ebb_towards_deg", value=[]),
        "tidal_current.ebb_towards_deg",
        "at least one",
    ),
    "latitude out of range": (
        lambda d: d["frame"].update(origin_lat_deg=95.0, origin_lon_deg=0.0),
        "frame.origin_lat_deg",
        "[-90, 90]",
    ),
    "easting without northing": (
        deleter("frame", "origin_northing_m"),
        "frame.origin_easting_m/origin_northing_m",
        "both or neither",
    ),
    "frame without crs": (deleter("frame", "crs"), "frame.crs", "missing"),
}


def test_the_base_document_is_valid(tmp_path: Path) -> None:
    channel = load_channel(write(tmp_path, valid_document()))
    assert channel.n_waypoints == 5 and channel.min_width_m == pytest.approx(200.0)


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_broken_file_names_file_field_and_problem(tmp_path: Path, case: str) -> None:
    mutate, field_name, problem = BROKEN[case]
    document = copy.deepcopy(valid_document())
    mutate(document)
    path = write(tmp_path, document)
    with pytest.raises(ChannelFileError) as raised:
        load_channel(path)
    message = str(raised.value)
    assert message.startswith(f"{path}: {field_name}:"), message
    assert problem in message, message


def test_chord_between_waypoints_leaving_a_sharp_corner(tmp_path: Path) -> None:
    document = valid_document()
    del document["tidal_current"]
    document[G].update(
        waypoint_spacing_m=650.0,
        centerline=[[0.0, 0.0], [0.0, 1000.0], [1000.0, 1000.0]],
        left_margin=[[-50.0, 0.0], [-50.0, 1050.0], [1000.0, 1050.0]],
        right_margin=[[50.0, 0.0], [50.0, 950.0], [1000.0, 950.0]],
    )
    path = write(tmp_path, document)
    with pytest.raises(ChannelFileError, match=r"geometry\.waypoint_spacing_m: path segment 1 .* leaves"):
        load_channel(path)
    document[G]["waypoint_spacing_m"] = 100.0  # short chords cut the corner inside the channel
    corner = load_channel(write(tmp_path, document))
    assert corner.bends[0].radius_m == 0.0 and corner.bends[0].deflection_deg == pytest.approx(90.0)


def test_width_below_the_vessel_beam(tmp_path: Path) -> None:
    path = write(tmp_path, valid_document())
    assert load_channel(path, beam_m=48.0).min_width_m == pytest.approx(200.0)
    with pytest.raises(ChannelFileError) as raised:
        load_channel(path, beam_m=250.0)
    message = str(raised.value)
    assert str(path) in message and "geometry.left_margin/right_margin" in message
    assert "minimum width 200.0 m is below the vessel beam 250 m" in message
    with pytest.raises(NavsimError, match="beam_m"):
        load_channel(path, beam_m=-1.0)


def test_builtin_porto_sudeste_fits_the_suezmax_beam() -> None:
    load_channel("porto-sudeste", beam_m=48.0)
    with pytest.raises(ChannelFileError, match="below the vessel beam"):
        load_channel("porto-sudeste", beam_m=210.0)


def test_not_toml(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("name = [unclosed\n")
    with pytest.raises(ChannelFileError, match="not valid TOML") as raised:
        load_channel(path)
    assert str(path) in str(raised.value)


def test_missing_file_and_unknown_name(tmp_path: Path) -> None:
    with pytest.raises(ChannelFileError, match="no such channel file"):
        load_channel(tmp_path / "absent.toml")
    with pytest.raises(ChannelFileError) as raised:
        load_channel("atlantis")
    assert "porto-sudeste" in str(raised.value) and "s-curve" in str(raised.value)
