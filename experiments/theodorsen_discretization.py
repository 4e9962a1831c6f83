"""Plunging wing vs Theodorsen: how the ring lattice converges (docs/theory.md §4).

The 3-D lattice of this package and an independent, deliberately plain 2-D ring-vortex lattice
(written here in NumPy, no shared code) are run on the same plunge, z = h0 sin(w t) with
h0 = 0.01 c, prescribed flat wake, over a grid of chordwise panel counts ``nc`` and steps per
cycle ``pc``. The lift coefficient of the last of 4 cycles is fitted with one harmonic and
compared with Theodorsen's (../shared/reference/uvlm/theodorsen_table.csv): ratio = |CL| /
|CL_Theodorsen|, phase = arg(CL / CL_Theodorsen).

What it shows:
- The 2-D ring lattice converges to Theodorsen when both the chordwise mesh and the step are
  refined with the wake panels as long as the bound panels (U dt = dx, the usual UVLM
  practice): ratio 0.999-1.000 at nc = 8-16. At a fixed chordwise mesh, shortening the step
  well below that makes the amplitude grow past Theodorsen's in both lattices (the newest shed
  rings crowd within a panel length of the last collocation point).
- The 3-D lattice with its default vortex core (0.03 c, sized for rotor blades at 20 steps per
  revolution) does not converge under chordwise refinement: at nc = 16 the core is half the
  distance from a collocation point to its bound legs. With a core small against the panels
  (1e-4 c here) it converges (k = 0.2: 0.9424, 0.9433, 0.9435 at nc = 4, 8, 16).
- What remains is the finite wing: at nc = 8, U dt = dx the deficit against Theodorsen halves
  with each doubling of the aspect ratio (AR 20, 40, 80), and the extrapolation in 1/AR lands
  on Theodorsen within a fraction of a percent.

    python experiments/theodorsen_discretization.py [--out FILE] [--quick]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys

import equinox as eqx
import numpy as np

import proprotor_jax as pj

SHARED = pathlib.Path(os.environ.get("PROPROTOR_SHARED", pathlib.Path(__file__).resolve().parents[2] / "shared"))
REFERENCE = SHARED / "reference" / "uvlm" / "theodorsen_table.csv"
CHORD, SPEED, H0, CYCLES = 1.0, 1.0, 0.01, 4


def theodorsen_plunge_cl(k, table):
    """Theodorsen's complex CL amplitude for z = h0 sin(w t) (up), in the fit's convention."""
    i = int(np.argmin(np.abs(table[:, 0] - k)))
    if abs(table[i, 0] - k) > 1e-9:
        raise ValueError(f"k: {k} is not a row of the Theodorsen table")
    clhat = table[i, 1] + 1j * table[i, 2]  # per h0/b, Theodorsen's h positive down
    return clhat * 1j * H0 / (0.5 * CHORD)


def read_table(path):
    import csv

    with open(path) as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(r["k"]), float(r["plunge_CL_per_h0b_re"]), float(r["plunge_CL_per_h0b_im"])]
                     for r in rows])


def fit_harmonic(t, cl, w):
    m = np.stack([np.cos(w * t), -np.sin(w * t), np.ones_like(t)], 1)
    coef = np.linalg.lstsq(m, cl, rcond=None)[0]
    return coef[0] + 1j * coef[1]


def lattice_3d(k, nc, pc, aspect_ratio=20.0, num_span=16, core_radius=None):
    """This package's lattice: rectangular wing, cosine spanwise spacing, uniform chordwise;
    ``core_radius`` [m] of all vortex segments (None: simulate's default, 0.03 c)."""
    w = 2 * k * SPEED / CHORD
    dt = 2 * np.pi / w / pc
    wing = pj.uvlm.Wing.rectangle(span=aspect_ratio * CHORD, chord=CHORD, incidence=0.0, side=1,
                                  num_span=num_span, num_chord=nc, spacing="cosine")
    numerics = pj.uvlm.LatticeNumerics(num_steps=CYCLES * pc, dt=dt, free_wake=False, wake_chunks=2,
                                       core_radius=core_radius)
    sim = eqx.filter_jit(lambda wg: pj.uvlm.simulate(
        wing=wg, v_inf=SPEED, plunge=(H0, w), corrections=pj.uvlm.Corrections.none(),
        numerics=numerics))(wing)
    t = np.asarray(sim.time)[-pc:]
    return fit_harmonic(t, np.asarray(sim.wing_lift_coefficient)[-pc:], w)


def lattice_2d(k, nc, pc):
    """Independent 2-D ring lattice (Katz & Plotkin's lumped vortices, as rings): ring i has
    its leading leg at (i + 1/4) dx and its aft leg one panel behind; collocation at
    (i + 3/4) dx; each step sheds the trailing-edge ring's strength into a flat wake that
    convects at U; lift = rho U (sum of bound leg strengths, the trailing-edge line included)
    + rho sum dGamma_i/dt dx, the force the 3-D lattice and PteraSoftware use."""
    dx = CHORD / nc
    w = 2 * k * SPEED / CHORD
    dt = 2 * np.pi / w / pc
    legs = (np.arange(nc + 1) + 0.25) * dx
    xc = (np.arange(nc) + 0.75) * dx

    def downwash(xt, xv):  # w at xt per unit clockwise circulation at xv (2-D point vortex)
        return -1.0 / (2 * np.pi * (xt[:, None] - xv[None, :]))

    a = downwash(xc, legs[:-1]) - downwash(xc, legs[1:])
    wake_x, wake_g = np.zeros(0), np.zeros(0)
    g_prev = np.zeros(nc)
    times, cls = [], []
    for n in range(CYCLES * pc):
        t = n * dt
        hdot = H0 * w * np.cos(w * t)
        ww = ((downwash(xc, wake_x[:-1]) - downwash(xc, wake_x[1:])) @ wake_g) if wake_g.size else np.zeros(nc)
        g = np.linalg.solve(a, hdot - ww)  # no penetration: induced w equals the plate's hdot
        lift = SPEED * g_prev[-1] + np.sum((g - g_prev) / dt * dx)  # rho = 1
        times.append(t)
        cls.append(lift / (0.5 * SPEED**2 * CHORD))
        g_prev = g
        shifted = wake_x + SPEED * dt if wake_x.size else np.array([legs[-1] + SPEED * dt])
        wake_x = np.concatenate([[legs[-1]], shifted])
        wake_g = np.concatenate([[g[-1]], wake_g])
    return fit_harmonic(np.array(times[-pc:]), np.array(cls[-pc:]), w)


def convective_steps(k, nc):
    """Steps per cycle with U dt equal to the chordwise panel length."""
    return int(round(2 * np.pi / (2 * k * SPEED / CHORD) / (CHORD / nc / SPEED)))


SMALL_CORE = 1e-4 * CHORD


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=pathlib.Path, default=None, help="also write the tables here")
    p.add_argument("--quick", action="store_true", help="a smaller grid")
    args = p.parse_args(argv)
    table = read_table(REFERENCE)
    lines = []

    def emit(line):
        print(line, flush=True)
        lines.append(line)

    emit("Plunging wing vs Theodorsen, h0 = 0.01 c, prescribed flat wake, last of 4 cycles; "
         "ratio = |CL| / |CL_Theodorsen|, phase = arg(CL / CL_Theodorsen) [deg]")
    emit("A. Mesh and step. 3-D: this package, AR 20, 16 cosine spanwise panels, default core "
         "(0.03 c) and small core (1e-4 c); 2-D: independent NumPy ring lattice (no core)")
    emit(f"{'k':>5} {'nc':>4} {'pc':>5} {'U dt/dx':>8} {'':>10} {'3-D default':>12} {'phase':>7} "
         f"{'3-D small':>10} {'phase':>7} {'2-D ratio':>10} {'phase':>7}")
    for k in (0.2, 0.5):
        fixed = [(4, 40), (4, 80), (4, 160), (8, 40), (8, 80)]
        diag = [(nc, convective_steps(k, nc)) for nc in ((4, 8) if args.quick else (4, 8, 16))]
        ref = theodorsen_plunge_cl(k, table)
        for (nc, pc), kind in [(x, "fixed") for x in fixed] + [(x, "U dt = dx") for x in diag]:
            amps = [lattice_3d(k, nc, pc), lattice_3d(k, nc, pc, core_radius=SMALL_CORE), lattice_2d(k, nc, pc)]
            ratio_dx = (2 * np.pi / (2 * k) / pc) / (CHORD / nc)
            cells = " ".join(f"{abs(a) / abs(ref):{w}.4f} {np.degrees(np.angle(a / ref)):+7.2f}"
                             for a, w in zip(amps, (12, 10, 10)))
            emit(f"{k:5.2f} {nc:4d} {pc:5d} {ratio_dx:8.2f} {kind:>10} {cells}")
    emit("")
    emit("B. Aspect ratio. 3-D, small core, nc = 8, U dt = dx; spanwise panels 16, 32, 48 (cosine); "
         "'1/AR limit' = 2 r(AR) - r(AR/2)")
    emit(f"{'k':>5} {'AR':>5} {'ratio':>8} {'phase':>7} {'1/AR limit':>11}")
    for k in (0.2, 0.5):
        ref = theodorsen_plunge_cl(k, table)
        prev = None
        for ar, ns in ((20.0, 16), (40.0, 32)) if args.quick else ((20.0, 16), (40.0, 32), (80.0, 48)):
            a = lattice_3d(k, 8, convective_steps(k, 8), aspect_ratio=ar, num_span=ns, core_radius=SMALL_CORE)
            r = abs(a) / abs(ref)
            limit = f"{2 * r - prev:11.4f}" if prev is not None else f"{'':>11}"
            emit(f"{k:5.2f} {ar:5.0f} {r:8.4f} {np.degrees(np.angle(a / ref)):+7.2f} {limit}")
            prev = r
    if args.out is not None:
        args.out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
