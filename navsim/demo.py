"""The demo of `navsim simulate`: a few vessels with fixed rudder programs in a uniform current and wind."""

from __future__ import annotations

import math

import numpy as np

from navsim.env.spec import APPROACH_SPEED_MPS
from navsim.fields.grid import FieldGrid, FieldSet, current_vector_towards, wind_vector_from
from navsim.physics.simulator import BatchSimulator

#: (name, rudder level as a fraction of 35 deg, time the rudder is put over, s)
RUDDER_PROGRAMS = (
    ("straight (0 %)", 0.0, 0.0),
    ("starboard 20 % after 300 s", 0.2, 300.0),
    ("port 20 % after 300 s", -0.2, 300.0),
    ("starboard 50 % after 600 s", 0.5, 600.0),
    ("port 50 % after 600 s", -0.5, 600.0),
)


def run_demo(*, duration_s: float = 1800.0, current_kn: float = 1.0, current_towards_deg: float = 90.0,
             wind_kn: float = 20.0, wind_from_deg: float = 0.0) -> dict:
    """Simulate the rudder programs side by side (one batch, dt = 2 s, 10 s control interval).

    Returns ``duration_s``, ``final`` (per program: x_m, y_m, heading_deg, speed_mps), and for drawing
    (:func:`paper_figures.demo_plot.plot_demo_tracks`) ``track`` ((T, N, 7) states every 10 s), ``names``
    and ``title``.
    """
    fields = FieldSet([
        FieldGrid.uniform(*current_vector_towards(current_kn, current_towards_deg), name="current"),
        FieldGrid.uniform(*wind_vector_from(wind_kn, wind_from_deg), name="wind"),
    ])
    n = len(RUDDER_PROGRAMS)
    sim = BatchSimulator(n, "suezmax", depth_m=19.0, fields=fields)
    state = np.zeros((n, 7))
    state[:, 0] = np.arange(n) * 400.0  # abreast, 400 m apart, heading north at the approach speed
    state[:, 3] = APPROACH_SPEED_MPS
    sim.set_state(state)
    sim.set_field_ids(np.zeros(n, np.int32), np.ones(n, np.int32))
    levels = np.array([p[1] for p in RUDDER_PROGRAMS])
    starts = np.array([p[2] for p in RUDDER_PROGRAMS])
    intervals = int(math.ceil(duration_s / sim.control_interval_s))
    track = np.zeros((intervals + 1, n, 7))
    track[0] = sim.state_numpy()
    for k in range(intervals):
        t = k * sim.control_interval_s
        sim.set_rudder_levels(np.where(t >= starts, levels, 0.0))
        sim.step()
        track[k + 1] = sim.state_numpy()
    final = {}
    for i, (name, _, _) in enumerate(RUDDER_PROGRAMS):
        s = track[-1, i]
        final[name] = {"x_m": float(s[0]), "y_m": float(s[1]),
                       "heading_deg": float(math.degrees(s[2]) % 360.0), "speed_mps": float(math.hypot(s[3], s[4]))}
    title = (f"{duration_s:.0f} s, current {current_kn} kn towards {current_towards_deg:.0f} deg, "
             f"wind {wind_kn} kn from {wind_from_deg:.0f} deg, 19 m depth")
    return {"duration_s": intervals * sim.control_interval_s, "final": final, "track": track,
            "names": [p[0] for p in RUDDER_PROGRAMS], "title": title}
