"""Current and wind fields: regular grids, bilinear sampling, synthetic tidal patterns, external grids."""

from navsim.fields.grid import (
    KNOT_MPS,
    FieldGrid,
    FieldSet,
    current_vector_towards,
    wind_vector_from,
)

__all__ = ["KNOT_MPS", "FieldGrid", "FieldSet", "current_vector_towards", "wind_vector_from"]
