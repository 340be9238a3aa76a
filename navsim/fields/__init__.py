"""Current and wind fields: regular grids, bilinear sampling, synthetic tidal patterns, external grids."""

from navsim.fields.external import check_extent, save_field_grid_npz
from navsim.fields.geographic import load_field_grid
from navsim.fields.grid import (
    KNOT_MPS,
    FieldGrid,
    FieldSet,
    current_vector_towards,
    wind_vector_from,
)
from navsim.fields.tidal import (
    centerline_stations,
    project_onto_polyline,
    synthetic_tidal_current,
    uniform_current,
    uniform_wind,
)

__all__ = [
    "KNOT_MPS", "FieldGrid", "FieldSet", "current_vector_towards", "wind_vector_from",
    "synthetic_tidal_current", "uniform_current", "uniform_wind", "project_onto_polyline", "centerline_stations",
    "load_field_grid", "save_field_grid_npz", "check_extent",
]
