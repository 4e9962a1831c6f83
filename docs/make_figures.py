"""Figures of docs/theory.md: the rotor frame and its sign conventions.

    python docs/make_figures.py        # writes docs/figures/frames.png

Drawn from the package's own definitions (blade positions from the rotation about -x used by
the lattice, the study microphone and wing from settings / uvlm.Wing), so the picture cannot
drift from the code.
"""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import proprotor_jax as pj  # noqa: E402
from proprotor_jax.geometry import HUB_RADIUS, TIP_RADIUS  # noqa: E402
from proprotor_jax.settings import STUDY_MICROPHONE  # noqa: E402
from proprotor_jax.uvlm.lattice import rotation_about_minus_x  # noqa: E402

OUT = pathlib.Path(__file__).resolve().parent / "figures"


def frames(path):
    R = TIP_RADIUS
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5.4))
    # --- view from downstream looking upstream: y right, z up, so +x points out of the page
    # (right-handed); the rotation about -x then appears clockwise
    t = np.linspace(0, 2 * np.pi, 200)
    ax1.plot(R * np.cos(t), R * np.sin(t), color="0.7", lw=0.8)
    ax1.plot(HUB_RADIUS * np.cos(t), HUB_RADIUS * np.sin(t), color="0.7", lw=0.8)
    for k in range(3):
        rot = np.asarray(rotation_about_minus_x(2 * np.pi * k / 3))
        tip = rot @ np.array([0.0, R, 0.0])
        hub = rot @ np.array([0.0, HUB_RADIUS, 0.0])
        ax1.plot([hub[1], tip[1]], [hub[2], tip[2]], "k-", lw=4 if k == 0 else 2)
        ax1.annotate(f"blade {k + 1}" + (" (t = 0)" if k == 0 else ""), (tip[1], tip[2]),
                     textcoords="offset points", xytext=(6, 6), fontsize=9)
    # direction of motion of blade 1 at t = 0: d/dt of rot(omega t) @ (0, R, 0)
    rot_small = np.asarray(rotation_about_minus_x(0.35))
    p1 = rot_small @ np.array([0.0, 0.8 * R, 0.0])
    ax1.annotate("", xy=(p1[1], p1[2]), xytext=(0.8 * R, 0.0),
                 arrowprops=dict(arrowstyle="->", color="C3", lw=2, connectionstyle="arc3,rad=0.3"))
    ax1.text(0.12, -0.2, "rotation about -x\n(clockwise in this view;\nTp > 0 opposes it)", color="C3",
             fontsize=9, ha="left")
    wing = pj.uvlm.Wing.rectangle(span=2 * R, chord=0.919 * R, incidence=np.deg2rad(5.0),
                                  tip_leading_edge=(R / 4, 0.0, 0.0), side=-1)
    le = np.asarray(wing.leading_edges)
    ax1.plot(le[:, 1], le[:, 2], "C0-", lw=6, alpha=0.4, label="case-6 wing (downstream of the disk, -y side)")
    ax1.plot(0, 0, "ko", ms=4)
    ax1.text(-0.02, 0.03, "x out of the page\n(free stream toward the viewer)", fontsize=8, ha="right")
    ax1.set(xlabel="y [m]", ylabel="z [m]", title="seen from downstream (+x out of the page)")
    ax1.set_aspect("equal")
    ax1.legend(loc="lower left", fontsize=8)
    ax1.grid(alpha=0.3)
    # --- side view (x to the right, z up)
    ax2.plot([0, 0], [-R, R], "k-", lw=3, label="rotor disk (x = 0)")
    ax2.annotate("", xy=(-0.15, 0.42), xytext=(-0.45, 0.42), arrowprops=dict(arrowstyle="->", lw=2))
    ax2.text(-0.48, 0.45, "free stream V along +x", fontsize=9)
    ax2.annotate("", xy=(-0.25, 0.0), xytext=(0.0, 0.0), arrowprops=dict(arrowstyle="->", lw=2, color="C2"))
    ax2.text(-0.3, 0.03, "thrust (Np > 0)\ntoward -x", color="C2", fontsize=9)
    panels = np.asarray(wing.panel_nodes())
    ax2.plot(panels[:, 0, 0], panels[:, 0, 2], "C0-", lw=4, label="wing section (5 deg)")
    mic = np.asarray(STUDY_MICROPHONE)
    ax2.plot(mic[0], np.hypot(mic[1], mic[2]), "C1^", ms=10, label="study microphone (x, distance from axis)")
    ax2.plot([0, mic[0]], [0, np.hypot(mic[1], mic[2])], "C1:", lw=1)
    ax2.axhline(0, color="0.5", lw=0.8)
    ax2.text(4.0, -0.25, "rotation axis x", fontsize=8)
    ax2.set(xlabel="x [m] (downstream)", ylabel="distance from the axis [m]", title="side view",
            xlim=(-0.6, 4.8), ylim=(-0.5, 3.8))
    ax2.legend(loc="upper left", fontsize=8)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


if __name__ == "__main__":
    OUT.mkdir(parents=True, exist_ok=True)
    print(frames(OUT / "frames.png"))
