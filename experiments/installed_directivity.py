"""Tonal noise of the rotor with and without the wing, around the rotation axis.

The study's OASPL limit is checked at one microphone. With the wing behind the rotor the blade
loads vary around the revolution (each blade is unloaded after it passes the wing), and the
tone of those unsteady loads adds to or cancels the tone of the mean loads depending on where
the microphone sits around the axis. This script shows how much: for a committed design
(default: the case-6 optimum), the vortex lattice with the case's settings, with the wing and
without it, then compact F1A at a ring of observers around the rotation axis at the study
microphone's axial station and distance from the axis (observer azimuth beta from +y in the
sense of rotation; the microphone is at beta = -50 deg), from the unsteady last-revolution
loads and from their time mean.

    python experiments/installed_directivity.py [--design case6] [--out DIR]

Writes DIR/results.json, DIR/table.md and DIR/directivity.png
(default experiments/results/installed_directivity).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import proprotor_jax as pj  # noqa: E402
from proprotor_jax import acoustics, problem  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent
NUM_AZIMUTHS = 36


def committed_design(label: str, settings) -> pj.Design:
    return problem.design_from_result(ROOT / "results" / label / "result.json", settings.rotor)


def ring_of_observers(microphone, num_azimuths: int):
    """(M, 3) observers at the microphone's axial station and axis distance, and their
    azimuths beta [rad] from +y in the sense of rotation (+y turns toward -z)."""
    x, y, z = microphone
    radius, beta0 = np.hypot(y, z), np.arctan2(-z, y)
    betas = beta0 + 2 * np.pi * np.arange(num_azimuths) / num_azimuths
    return np.stack([np.full_like(betas, x), radius * np.cos(betas), -radius * np.sin(betas)], -1), betas


def levels(design, settings, observers):
    """OASPL [dB] at the observers from the unsteady last-revolution loads and from their time
    mean, and the peak-to-peak load variation relative to the mean (largest over the stations)."""
    out = problem.aerodynamics_and_noise(design, settings, with_oaspl=False, details=True)
    rotor = problem.case_rotor(design, settings)
    air = pj.Atmosphere(settings.density, settings.speed_of_sound, settings.viscosity)
    np_t, tp_t = np.asarray(out["Np_t"]), np.asarray(out["Tp_t"])
    mean_np = np.broadcast_to(np_t.mean(axis=0, keepdims=True), np_t.shape)
    mean_tp = np.broadcast_to(tp_t.mean(axis=0, keepdims=True), tp_t.shape)
    kw = dict(air=air, observer_moves_with_rotor=settings.observer_moves_with_rotor)
    unsteady = acoustics.unsteady_rotor_oaspl(rotor, np_t, tp_t, design.omega, settings.v_inf, observers, **kw)
    steady = acoustics.unsteady_rotor_oaspl(rotor, mean_np, mean_tp, design.omega, settings.v_inf, observers, **kw)
    variation = (np_t.max(axis=0) - np_t.min(axis=0)) / np.abs(np_t.mean(axis=0))
    return np.asarray(unsteady), np.asarray(steady), float(variation.max()), float(out["thrust"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--design", default="case6", help="committed result folder under experiments/results")
    ap.add_argument("--out", default=str(ROOT / "results" / "installed_directivity"))
    args = ap.parse_args()
    with_wing = problem.case_settings("case6")
    design = committed_design(args.design, with_wing)
    configurations = {"with the wing": with_wing, "isolated": dataclasses.replace(with_wing, wing=False)}
    observers, betas = ring_of_observers(with_wing.observer, NUM_AZIMUTHS)
    rows = {}
    for name, settings in configurations.items():
        unsteady, steady, variation, thrust = levels(design, settings, observers)
        rows[name] = dict(unsteady=unsteady.tolist(), time_mean=steady.tolist(), thrust=thrust,
                          load_variation=variation)
        print(f"{name}: thrust {thrust:.2f} N, load peak-to-peak / mean {variation:.3f}, OASPL at the "
              f"microphone {unsteady[0]:.2f} dB (time-mean loads {steady[0]:.2f}), around the axis "
              f"{unsteady.min():.2f}-{unsteady.max():.2f} dB", flush=True)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(dict(design=args.design, azimuth_deg=np.rad2deg(betas).tolist(),
                                                      configurations=rows), indent=1))
    write_table(out, args.design, betas, rows)
    plot(out, args.design, betas, rows)


def write_table(out, label, betas, rows):
    lines = [f"# Tonal OASPL around the axis, {label} design (written by experiments/installed_directivity.py)", "",
             "Observer azimuth from +y in the sense of rotation; the study microphone is the first row.", "",
             "| azimuth [deg] | " + " | ".join(f"{n}: unsteady / time-mean loads [dB]" for n in rows) + " |",
             "|---|" + "---|" * len(rows)]
    for i, b in enumerate(np.rad2deg(betas)):
        cells = [f"{r['unsteady'][i]:.2f} / {r['time_mean'][i]:.2f}" for r in rows.values()]
        lines.append(f"| {b:.0f} | " + " | ".join(cells) + " |")
    (out / "table.md").write_text("\n".join(lines) + "\n")


def plot(out, label, betas, rows):
    fig, ax = plt.subplots(figsize=(7, 4))
    deg = np.rad2deg(betas)
    order = np.argsort(np.mod(deg + 180, 360) - 180)
    wrapped = (np.mod(deg + 180, 360) - 180)[order]
    for (name, r), colour in zip(rows.items(), ("C3", "C0")):
        ax.plot(wrapped, np.asarray(r["unsteady"])[order], "-o", ms=3, color=colour, label=f"{name}, unsteady loads")
        ax.plot(wrapped, np.asarray(r["time_mean"])[order], "--", color=colour, label=f"{name}, time-mean loads")
    ax.axvline(np.mod(deg[0] + 180, 360) - 180, color="k", lw=0.8, ls=":", label="study microphone")
    ax.set_xlabel("observer azimuth from +y in the sense of rotation [deg]")
    ax.set_ylabel("tonal OASPL [dB]")
    ax.set_title(f"{label} design: noise around the axis at the microphone's station")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "directivity.png", dpi=150)


if __name__ == "__main__":
    main()
