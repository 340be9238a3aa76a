"""The trajectory error of an integration step against a fine one (float64), with and without the
restricted-water terms: the check behind the training step's 2 s (paper IV-C) in restricted water.

``python -m navsim.physics.step_error`` sails 16 Suezmax through the first leg of Porto Sudeste in E08 with a
seeded random +-20 % rudder order every 10 s for 600 s, at dt 2 s and 0.1 s, and prints the position error.
"""

from __future__ import annotations

import math

import numpy as np

from channels.loader import load_channel
from channels.scenarios import get_scenario
from navsim.fields.bathymetry import channel_depth_field
from navsim.fields.grid import FieldSet
from navsim.fields.scenario import build_scenario_fields
from navsim.physics.confined import PAPER_TERMS, RESTRICTED_TERMS, PhysicsTerms
from navsim.physics.simulator import BatchSimulator


def step_error(terms: PhysicsTerms, *, coarse_dt: float = 2.0, fine_dt: float = 0.1, n_vessels: int = 16,
               orders: int = 60, seed: int = 5) -> dict[str, float]:
    """Position error (m) and heading error (deg) of ``coarse_dt`` against ``fine_dt`` after ``orders`` x 10 s."""
    channel = load_channel("porto-sudeste")
    bathymetry = FieldSet([channel_depth_field(channel)])
    fields = build_scenario_fields(channel, [get_scenario("E08")])
    cur, wind = fields.ids_for(["E08"])
    rng = np.random.default_rng(seed)
    levels = rng.choice([-0.2, -0.1, 0.0, 0.1, 0.2], size=(orders, n_vessels))
    start, heading = channel.waypoints[1], channel.segment_headings_rad[0]
    offset = rng.uniform(-30.0, 30.0, n_vessels)
    s0 = np.zeros((n_vessels, 7))
    s0[:, 0] = start[0] + offset * math.cos(heading)
    s0[:, 1] = start[1] - offset * math.sin(heading)
    s0[:, 2] = heading
    s0[:, 3] = 4.0
    tracks = {}
    for dt in (coarse_dt, fine_dt):
        sim = BatchSimulator(n_vessels, "suezmax", fields=fields.fields, bathymetry=bathymetry, terms=terms, dt=dt,
                             precision="float64")
        sim.set_field_ids(np.full(n_vessels, cur[0]), np.full(n_vessels, wind[0]))
        sim.set_state(s0)
        poses = []
        for k in range(orders):
            sim.set_rudder_levels(levels[k])
            sim.step(1)
            poses.append(sim.state_numpy()[:, :3].copy())
        tracks[dt] = np.array(poses)
    a, b = tracks[coarse_dt], tracks[fine_dt]
    distance = np.hypot(a[..., 0] - b[..., 0], a[..., 1] - b[..., 1])
    return {"median_m": float(np.median(distance[-1])), "max_m": float(distance.max()),
            "heading_max_deg": float(np.degrees(np.abs(a[..., 2] - b[..., 2]).max()))}


if __name__ == "__main__":  # pragma: no cover - a report
    for name, terms in (("paper", PAPER_TERMS), ("restricted", RESTRICTED_TERMS)):
        print(name, step_error(terms))
