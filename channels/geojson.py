"""The GeoJSON export of a channel (:func:`to_geojson`): RFC 7946 lon/lat through its ``[frame]``, or local or
projected metres when asked."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from channels.errors import ChannelFileError, NavsimError
from channels.gis import local_to_lonlat

if TYPE_CHECKING:
    from channels.model import Channel

__all__ = ["GEOJSON_COORDINATES", "LONLAT_DECIMALS", "to_geojson"]

#: Decimal places of the degrees written by the export (1e-9 deg is 0.1 mm; RFC 7946 sec. 11.2 suggests 6 for
#: display, but a round trip to 0.1 m needs more).
LONLAT_DECIMALS = 9
#: What ``to_geojson(coordinates=...)`` writes.
GEOJSON_COORDINATES = ("lonlat", "local", "crs")


def to_geojson(channel: Channel, *, coordinates: str = "lonlat") -> dict[str, Any]:
    """The channel as a GeoJSON FeatureCollection (dict, ready for ``json.dump``).

    Features: ``left_margin``, ``right_margin`` and ``centerline`` LineStrings and one Point per way-point
    (``index``, ``station_m``), each with ``role`` (and the older ``kind``) naming it. ``coordinates``:

    - ``"lonlat"`` (default): WGS 84 longitude/latitude as RFC 7946 requires, through the channel's ``[frame]``
      (a channel without a frame and origin raises ChannelFileError); 9 decimals (0.1 mm);
    - ``"local"``: the channel's local metres (x east, y north), which no GIS tool places correctly: the
      collection's ``coordinates`` property says so, ``units`` is ``"m"``;
    - ``"crs"``: the ``[frame]`` CRS's easting/northing (local + origin; not RFC 7946 either).

    The collection's ``properties`` carry the channel metadata, ``min_depth_m``, ``waypoint_spacing_m`` and,
    with a ``[frame]``, ``crs`` and ``origin``, so that ``navsim channels import`` restores the same frame.
    """
    if coordinates not in GEOJSON_COORDINATES:
        raise NavsimError(f"coordinates must be one of {', '.join(GEOJSON_COORDINATES)}, got {coordinates!r}")
    frame = channel.frame
    label = str(channel.path or channel.name)
    if coordinates == "lonlat":
        if frame is None:
            raise ChannelFileError(
                f"{label}: frame: the channel has no [frame] (crs, origin_easting_m/origin_northing_m), so it cannot "
                "be written as RFC 7946 longitude/latitude; add one, or write local metres explicitly "
                "(navsim channels show --geojson-local)"
            )
        def coords(points: Any) -> list[list[float]]:
            lonlat = local_to_lonlat(frame, np.asarray(points, dtype=np.float64).reshape(-1, 2), label)
            return [[round(float(lon), LONLAT_DECIMALS), round(float(lat), LONLAT_DECIMALS)] for lon, lat in lonlat]
    else:
        dx = dy = 0.0
        if coordinates == "crs":
            if frame is None or frame.origin_easting_m is None or frame.origin_northing_m is None:
                raise ChannelFileError(
                    f"{label}: frame: coordinates='crs' needs [frame] origin_easting_m/origin_northing_m"
                )
            dx, dy = frame.origin_easting_m, frame.origin_northing_m

        def coords(points: Any) -> list[list[float]]:
            return [[float(x) + dx, float(y) + dy] for x, y in np.asarray(points, dtype=np.float64).reshape(-1, 2)]

    def line(role: str, points: Any, **properties: Any) -> dict[str, Any]:
        return {
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": coords(points)},
            "properties": {"role": role, "kind": role, **properties},
        }

    features = [
        line("left_margin", channel.left_margin),
        line("right_margin", channel.right_margin),
        line("centerline", channel.centerline, length_m=channel.length_m),
    ]
    for index, (point, station) in enumerate(zip(coords(channel.waypoints), channel.waypoint_stations_m,
                                                 strict=True)):
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": point},
                "properties": {"role": "waypoint", "kind": "waypoint", "index": index, "station_m": float(station)},
            }
        )
    properties: dict[str, Any] = {
        "name": channel.name,
        "title": channel.title,
        "source": channel.source,
        "provenance": channel.provenance,
        "min_depth_m": channel.min_depth_m,
        "waypoint_spacing_m": channel.waypoint_spacing_m,
    }
    if coordinates == "lonlat":
        properties["coordinates"] = "WGS 84 longitude/latitude, deg (RFC 7946), through the channel's [frame]"
    elif coordinates == "local":
        properties["units"] = "m"
        properties["coordinates"] = ("local metres: x east, y north from the frame origin; NOT longitude/latitude, "
                                     "so not RFC 7946: GIS tools will misplace it")
    else:
        properties["units"] = "m"
        properties["coordinates"] = f"projected easting/northing in {frame.crs}; NOT RFC 7946 longitude/latitude"
    if frame is not None:
        properties["crs"] = frame.crs
        properties["origin"] = {
            "easting_m": frame.origin_easting_m,
            "northing_m": frame.origin_northing_m,
            "lat_deg": frame.origin_lat_deg,
            "lon_deg": frame.origin_lon_deg,
        }
    return {"type": "FeatureCollection", "properties": properties, "features": features}
