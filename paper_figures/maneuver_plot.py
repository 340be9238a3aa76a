"""Tracks of the IMO maneuvers."""

from __future__ import annotations

import numpy as np

from paper_figures.style import new_figure, save


def plot_turning_circle(result, path: str) -> None:
    """Midship track of a turning circle (x east, y north, m) with advance and tactical diameter marked."""
    fig, ax = new_figure(6, 6)
    tr = result.track
    ax.plot(tr[:, 1], tr[:, 2], lw=1.5, label=f"{result.vessel}, {result.speed_kn} kn, rudder {result.rudder_deg} deg")
    ax.axhline(result.advance_m, ls="--", lw=0.8, color="gray")
    sign = 1 if result.rudder_deg > 0 else -1
    ax.axvline(sign * result.tactical_diameter_m, ls=":", lw=0.8, color="gray")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_aspect("equal")
    ax.set_title(f"Turning circle: AD {result.advance_L:.2f} L, TR {result.transfer_L:.2f} L, "
                 f"TD {result.tactical_diameter_L:.2f} L")
    ax.legend(loc="lower right")
    save(fig, path)


def plot_zigzag(result, path: str) -> None:
    """Heading and rudder angle (deg) against time (s) for a zig-zag."""
    fig, ax = new_figure(7, 4)
    tr = result.track
    ax.plot(tr[:, 0], np.degrees(tr[:, 3]), label="heading change (deg)")
    ax.plot(tr[:, 0], np.degrees(tr[:, 7]), label="rudder angle, effective (deg)")
    ax.plot(tr[:, 0], np.degrees(tr[:, 8]), ls="--", lw=0.8, label="rudder angle, commanded (deg)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angle (deg)")
    ax.set_title(f"{result.angle_deg:.0f}/{result.angle_deg:.0f} zig-zag, {result.vessel}, {result.speed_kn} kn: "
                 f"OS1 {result.overshoot1_deg:.1f} deg, OS2 {result.overshoot2_deg:.1f} deg")
    ax.legend()
    save(fig, path)
