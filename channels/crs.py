"""Projected CRSs of channel frames (pyproj, imported on first use so that loading channels stays light).

Both :mod:`channels.validation` (the ``[frame] crs`` check at load time) and :mod:`channels.gis` (imports and
exports) use these, so neither imports the other.
"""

from __future__ import annotations

from typing import Any

from channels.errors import ChannelFileError


def _pyproj():
    import pyproj  # a core dependency; imported here so that loading channels stays light

    return pyproj


def projected_crs(text: str, label: str, key: str = "crs"):
    """``text`` as a pyproj CRS that is projected with metre axes, else a ChannelFileError naming ``key``."""
    pyproj = _pyproj()
    try:
        crs = pyproj.CRS.from_user_input(text)
    except pyproj.exceptions.CRSError as exc:
        raise ChannelFileError(f"{label}: {key}: unknown CRS {text!r} ({' '.join(str(exc).split())[:120]})") from None
    units = {axis.unit_name for axis in crs.axis_info}
    if not crs.is_projected or not units <= {"metre", "meter"}:
        raise ChannelFileError(f"{label}: {key}: {text!r} ({crs.name}) is not a projected CRS in metres; the local "
                               "frame needs one (e.g. a UTM zone, EPSG:326ZZ north / EPSG:327ZZ south)")
    for source, target in (("EPSG:4326", crs), (crs, "EPSG:4326")):
        transformer(source, target, label, key, text)  # e.g. +proj=merc +k=1e-300: a CRS, but no projection
    return crs


def transformer(source: Any, target: Any, label: str, key: str = "crs", text: str | None = None):
    """``pyproj.Transformer.from_crs(source, target, always_xy=True)``; a CRS PROJ cannot project with (a scale
    factor of 0, a parameter out of range) raises ChannelFileError naming ``key`` instead of ProjError."""
    pyproj = _pyproj()
    try:
        return pyproj.Transformer.from_crs(source, target, always_xy=True)
    except (pyproj.exceptions.ProjError, pyproj.exceptions.CRSError) as exc:
        shown = text if text is not None else str(target if source == "EPSG:4326" else source)
        raise ChannelFileError(f"{label}: {key}: {shown[:80]!r} cannot be used as a projection "
                               f"({' '.join(str(exc).split())[:120]})") from None
