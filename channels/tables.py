"""The optional tables of a channel file as frozen dataclasses: ``[frame]`` (:class:`Frame`), ``[bathymetry]``,
``[tidal_current]`` and ``[current_grids]``; plain data, checked by :mod:`channels.validation` when a
:class:`~channels.model.Channel` is built. Lengths in m, directions in nautical degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DEFAULT_BANK_SLOPE", "DEFAULT_TRENCH_HEIGHT_M", "DEPTH_GRID_MARGIN_M", "DEPTH_GRID_RESOLUTION_M",
           "Bathymetry", "CurrentGrids", "DirectionSpec", "Frame", "TidalCurrentParams"]


@dataclass(frozen=True)
class Frame:
    """Where the local frame sits in a projected CRS (optional ``[frame]`` of a channel file).

    The local frame is the CRS's axes translated to the origin (no rotation): ``easting = x +
    origin_easting_m``, ``northing = y + origin_northing_m``. ``origin_lat_deg``/``origin_lon_deg``
    (WGS 84 degrees, south and west negative) are informative.
    """

    crs: str
    origin_easting_m: float | None = None
    origin_northing_m: float | None = None
    origin_lat_deg: float | None = None
    origin_lon_deg: float | None = None


DirectionSpec = float | tuple[tuple[float, float], ...]


#: the cross-section of a channel file without a [bathymetry] table (assumptions, as Porto Sudeste's): banks
#: rising 1 m per 5 m (1:5) from the dredged depth to an overbank this many metres shallower
DEFAULT_BANK_SLOPE = 5.0
DEFAULT_TRENCH_HEIGHT_M = 8.0
DEPTH_GRID_RESOLUTION_M = 25.0
DEPTH_GRID_MARGIN_M = 1000.0


@dataclass(frozen=True)
class Bathymetry:
    """The depth (m below the chart datum, + down) around a channel: a parametric cross-section or a grid file.

    Parametric: ``dredged_depth_m`` between the margins (default: ``geometry.min_depth_m``), banks of slope
    1:``bank_slope`` (horizontal metres per metre of rise; 0 = vertical walls) outside them up to the
    ``outside_depth_m`` of the surrounding water (0: banks that pierce the surface, i.e. land), sampled on a
    grid of ``grid_resolution_m`` reaching ``grid_margin_m`` beyond the margins. Grid file: ``grid`` (an NPZ,
    CSV or NetCDF file, path relative to the channel file; the same readers as current grids) with the depth
    in ``variable`` on the axes ``coords`` (channel frame, m).
    """

    dredged_depth_m: float | None = None
    outside_depth_m: float | None = None
    bank_slope: float = DEFAULT_BANK_SLOPE
    grid_resolution_m: float = DEPTH_GRID_RESOLUTION_M
    grid_margin_m: float = DEPTH_GRID_MARGIN_M
    grid: str | None = None
    variable: str = "depth"
    coords: tuple[str, str] = ("x", "y")
    notes: str = ""


@dataclass(frozen=True)
class TidalCurrentParams:
    """Parameters of the synthetic flood/ebb current pattern (stored here, the fields are made elsewhere).

    Directions are nautical degrees the current sets *towards*. Each is either one number or a tuple of
    ``(station_m, deg)`` pairs with strictly increasing stations (the direction turns with the bay along
    the centerline; the field generator, ``navsim.fields.tidal``, interpolates between pairs along the
    shorter turn and holds the end values).
    The scenario's current speed applies at ``reference_station_m`` (the main curve); far from it the
    speed tends to ``min_speed_ratio`` times that speed over ``decay_length_m`` (m). The field grid has
    ``grid_resolution_m`` spacing and extends ``grid_margin_m`` beyond the channel's bounding box.
    """

    flood_towards_deg: DirectionSpec
    ebb_towards_deg: DirectionSpec
    reference_station_m: float
    decay_length_m: float
    min_speed_ratio: float
    grid_resolution_m: float = 50.0
    grid_margin_m: float = 1000.0


@dataclass(frozen=True)
class CurrentGrids:
    """A hydrodynamic model's current per tide (optional ``[current_grids]`` of a channel file), in place of the
    synthetic pattern.

    ``ebb`` and ``flood`` name grid files (NPZ, CSV or NetCDF, paths relative to the channel file; lon/lat or
    another CRS is reprojected through ``[frame]``). A scenario of that tide sails the file's field scaled so that
    its speed at ``reference_station_m`` (default: ``[tidal_current]``'s) is the scenario's current speed:
    the spatial pattern is the model's, the strength the scenario's (as for the synthetic pattern).
    """

    ebb: str | None = None
    flood: str | None = None
    reference_station_m: float | None = None
    variables: tuple[str, str] | None = None
    coords: tuple[str, str] | None = None

    def file_for(self, tide: str) -> str | None:
        return {"ebb": self.ebb, "flood": self.flood}.get(tide)
