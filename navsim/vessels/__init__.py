"""The vessel library: one TOML data file per ship, loaded into :class:`Vessel`.

Every particular and coefficient is read from the file, where each carries its source in a comment.
Built-in ships: ``suezmax`` (the paper's, default) and ``kvlcc2`` (full scale, the MMG validation case).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields
from functools import cache
from pathlib import Path
from typing import Any

from navsim.errors import NavsimError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_DATA_DIR = Path(__file__).parent
DEFAULT_VESSEL = "suezmax"


@dataclass(frozen=True)
class Vessel:
    """Particulars (SI: m, m^2, m^3, kg/m^3, m/s) and non-dimensional MMG coefficients of one ship."""

    name: str
    description: str
    # particulars
    lpp_m: float
    loa_m: float
    beam_m: float
    draft_m: float
    displacement_m3: float
    xg_m: float
    block_coefficient: float
    yaw_radius_of_gyration_lpp: float
    water_density: float
    design_speed_mps: float
    propeller_diameter_m: float
    rudder_span_m: float
    rudder_area_m2: float
    # added mass (non-dimensional)
    mx: float
    my: float
    jz: float
    # hull derivatives (non-dimensional)
    R0: float
    Xvv: float
    Xvr: float
    Xrr: float
    Xvvvv: float
    Yv: float
    Yr: float
    Yvvv: float
    Yvvr: float
    Yvrr: float
    Yrrr: float
    Nv: float
    Nr: float
    Nvvv: float
    Nvvr: float
    Nvrr: float
    Nrrr: float
    # propeller
    tP: float
    wP0: float
    xP: float
    k0: float
    k1: float
    k2: float
    C1: float
    C2_pos: float
    C2_neg: float
    # rudder and steering gear
    tR: float
    aH: float
    xH: float
    xR: float
    epsilon: float
    kappa: float
    lR: float
    gammaR_neg: float
    gammaR_pos: float
    f_alpha: float
    max_angle_deg: float
    max_rate_deg_s: float
    time_constant_s: float
    # wind (Blendermann 1994)
    lateral_area_m2: float
    frontal_area_m2: float
    lateral_centroid_loa: float
    CDt: float
    CDl_bow: float
    CDl_stern: float
    delta_B: float
    # engine
    rps_60pct: float

    @property
    def mass_kg(self) -> float:
        return self.water_density * self.displacement_m3

    @property
    def eta(self) -> float:
        """Propeller diameter over rudder span (MMG's eta)."""
        return self.propeller_diameter_m / self.rudder_span_m

    @property
    def max_angle_rad(self) -> float:
        return math.radians(self.max_angle_deg)


_SECTIONS = ("particulars", "added_mass", "hull", "propeller", "rudder", "wind", "engine")


def vessel_from_dict(data: dict[str, Any], source: str) -> Vessel:
    """Build a Vessel from the parsed TOML layout; errors name the file and the key."""
    flat: dict[str, Any] = {}
    for key in ("name", "description"):
        if key not in data:
            raise NavsimError(f"{source}: missing key {key!r}")
        flat[key] = data[key]
    unknown_top = set(data) - set(_SECTIONS) - {"name", "description"}
    if unknown_top:
        raise NavsimError(f"{source}: unknown key(s) {sorted(unknown_top)}")
    names = {f.name for f in fields(Vessel)}
    for section in _SECTIONS:
        table = data.get(section)
        if not isinstance(table, dict):
            raise NavsimError(f"{source}: missing section [{section}]")
        for key, value in table.items():
            if key not in names:
                raise NavsimError(f"{source}: [{section}] unknown key {key!r}")
            if not isinstance(value, (int, float)) or not math.isfinite(float(value)):
                raise NavsimError(f"{source}: [{section}] {key} must be a finite number, got {value!r}")
            flat[key] = float(value)
    missing = names - set(flat)
    if missing:
        raise NavsimError(f"{source}: missing key(s) {sorted(missing)}")
    return Vessel(**flat)


def list_vessels() -> list[str]:
    return sorted(p.stem for p in _DATA_DIR.glob("*.toml"))


@cache
def load_vessel(name_or_path: str = DEFAULT_VESSEL) -> Vessel:
    """A built-in vessel by name (``suezmax``, ``kvlcc2``) or a vessel TOML file by path."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = _DATA_DIR / f"{name_or_path}.toml"
        if not path.exists():
            raise NavsimError(f"unknown vessel {name_or_path!r}; known: {', '.join(list_vessels())}")
    if not path.exists():
        raise NavsimError(f"vessel file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise NavsimError(f"{path}: not valid TOML ({exc})") from exc
    return vessel_from_dict(data, str(path))
