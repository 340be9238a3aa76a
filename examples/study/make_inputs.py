"""Writes the example inputs of the "Study your own channel" walk-through (docs/study_your_channel.md; run from the
repository root: ``python examples/study/make_inputs.py``); the committed files are its output.

They stand in for what a port engineer brings, and are synthetic:

- ``my_channel.geojson``: the two margins of a channel (generated channel 0 of seed 6, placed at 23.10 S, 44.05 W in
  UTM zone 23S) as RFC 7946 WGS 84 longitude/latitude LineStrings with a ``role`` property, nothing else;
- ``my_ebb.nc`` and ``my_flood.nc``: a "hydrodynamic model's" surface current in CF conventions (``lon``/``lat`` in
  degrees, ``uo``/``vo`` eastward/northward sea water velocity in cm/s) on a 0.002 deg grid: navsim's synthetic
  tidal pattern of that channel at 1.2 kn, resampled onto the lon/lat grid.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyproj
import xarray as xr

from channels.generate import generate_channels
from channels.loader import channel_from_document
from channels.scenarios import Scenario
from navsim.fields.scenario import current_field

HERE = Path(__file__).resolve().parent
CRS, ORIGIN_LAT, ORIGIN_LON = "EPSG:32723", -23.10, -44.05


def main() -> None:
    import tomllib

    generated = generate_channels(6, 1)[0][0]
    channel = channel_from_document(tomllib.loads(generated.toml))
    to_crs = pyproj.Transformer.from_crs("EPSG:4326", CRS, always_xy=True)
    to_lonlat = pyproj.Transformer.from_crs(CRS, "EPSG:4326", always_xy=True)
    e0, n0 = to_crs.transform(ORIGIN_LON, ORIGIN_LAT)

    def lonlat(xy: np.ndarray) -> list[list[float]]:
        lon, lat = to_lonlat.transform(xy[:, 0] + e0, xy[:, 1] + n0)
        return [[round(float(a), 8), round(float(b), 8)] for a, b in zip(lon, lat, strict=True)]

    features = [{"type": "Feature", "properties": {"role": role},
                 "geometry": {"type": "LineString", "coordinates": lonlat(getattr(channel, role))}}
                for role in ("left_margin", "right_margin")]
    (HERE / "my_channel.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": features}) + "\n")

    xy = np.vstack([channel.left_margin, channel.right_margin])
    lon, lat = to_lonlat.transform(xy[:, 0] + e0, xy[:, 1] + n0)
    lons = np.round(np.arange(np.floor(lon.min() / 0.002) * 0.002 - 0.02, lon.max() + 0.02, 0.002), 6)
    lats = np.round(np.arange(np.floor(lat.min() / 0.002) * 0.002 - 0.02, lat.max() + 0.02, 0.002), 6)
    glon, glat = np.meshgrid(lons, lats)
    ge, gn = to_crs.transform(glon, glat)
    for tide in ("ebb", "flood"):
        grid = current_field(channel, Scenario(f"model-{tide}", tide, 1.2, 0.0, 0.0))
        uv = grid.sample(np.asarray(ge) - e0, np.asarray(gn) - n0) * 100.0  # m/s -> cm/s (grid axes, ~east/north)
        ds = xr.Dataset(
            {"uo": (("lat", "lon"), uv[..., 0].astype(np.float32),
                    {"units": "cm/s", "standard_name": "eastward_sea_water_velocity"}),
             "vo": (("lat", "lon"), uv[..., 1].astype(np.float32),
                    {"units": "cm/s", "standard_name": "northward_sea_water_velocity"})},
            coords={"lon": ("lon", lons, {"units": "degrees_east", "standard_name": "longitude"}),
                    "lat": ("lat", lats, {"units": "degrees_north", "standard_name": "latitude"})},
            attrs={"Conventions": "CF-1.8", "title": f"synthetic {tide} current for the navsim walk-through",
                   "source": "navsim synthetic tidal pattern (examples/study/make_inputs.py), not model output"})
        ds.to_netcdf(HERE / f"my_{tide}.nc", engine="scipy")
    print(f"wrote {HERE}: my_channel.geojson, my_ebb.nc, my_flood.nc ({len(lats)} x {len(lons)} nodes); "
          f"tidal reference station of the generated channel: {channel.tidal_current.reference_station_m:.1f} m")


if __name__ == "__main__":
    main()
