"""Plunging AR-20 wing: this package's lattice and PteraSoftware 5.1.0 side by side against
Theodorsen (the oscillating-wing check of docs/theory.md §4, "Oscillating wings").

Both codes run the same case: flat rectangular wing, AR 20, 16 uniform spanwise panels
(PteraSoftware: 8 per half of its symmetric wing) x 4 chordwise, plunge z = h0 sin(w t) with
h0 = 0.01 c, prescribed flat wake, 4 cycles; the lift coefficient of the last cycle is fitted
with one harmonic and compared with Theodorsen's (../shared/reference/uvlm/theodorsen_table.csv).
PteraSoftware is optional (``pip install pterasoftware==5.1.0``); without it only this
package's rows are printed.

    python experiments/plunge_vs_pterasoftware.py [--out FILE]

The committed table is experiments/results/validation/plunge_vs_pterasoftware.txt.
"""

from __future__ import annotations

import argparse
import logging
import pathlib
import sys

import equinox as eqx
import numpy as np

import proprotor_jax as pj

CHORD, SPEED, H0, CYCLES, AR = 1.0, 10.0, 0.01, 4, 20.0


def _fit(t, cl, w):
    m = np.stack([np.cos(w * t), -np.sin(w * t), np.ones_like(t)], 1)
    coef = np.linalg.lstsq(m, cl, rcond=None)[0]
    return coef[0] + 1j * coef[1]


def ours(k, per_cycle):
    w = 2 * k * SPEED / CHORD
    dt = 2 * np.pi / w / per_cycle
    wing = pj.uvlm.Wing.rectangle(span=AR * CHORD, chord=CHORD, incidence=0.0, side=1, num_span=16, num_chord=4)
    numerics = pj.uvlm.LatticeNumerics(num_steps=CYCLES * per_cycle, dt=dt, free_wake=False, wake_chunks=2)
    sim = eqx.filter_jit(lambda wg: pj.uvlm.simulate(
        wing=wg, v_inf=SPEED, plunge=(H0, w), corrections=pj.uvlm.Corrections.none(),
        numerics=numerics))(wing)
    t = np.asarray(sim.time)[-per_cycle:]
    return _fit(t, np.asarray(sim.wing_lift_coefficient)[-per_cycle:], w)


def ptera(k, per_cycle):
    try:
        import pterasoftware as ps
    except Exception:  # noqa: BLE001
        return None
    logging.disable(logging.WARNING)
    w = 2 * k * SPEED / CHORD
    period = 2 * np.pi / w
    dt = period / per_cycle
    airfoil = ps.geometry.airfoil.Airfoil(name="naca0012")
    root = ps.geometry.wing_cross_section.WingCrossSection(
        airfoil=airfoil, num_spanwise_panels=8, chord=CHORD, spanwise_spacing="uniform",
        control_surface_symmetry_type="symmetric")
    tip = ps.geometry.wing_cross_section.WingCrossSection(
        airfoil=airfoil, num_spanwise_panels=None, chord=CHORD, Lp_Wcsp_Lpp=(0.0, AR * CHORD / 2, 0.0),
        control_surface_symmetry_type="symmetric")
    wing = ps.geometry.wing.Wing(wing_cross_sections=[root, tip], symmetric=True, symmetryNormal_G=(0.0, 1.0, 0.0),
                                 symmetryPoint_G_Cg=(0.0, 0.0, 0.0), num_chordwise_panels=4,
                                 chordwise_spacing="uniform")
    plane = ps.geometry.airplane.Airplane(wings=[wing])
    op = ps.operating_point.OperatingPoint(vCg__E=SPEED, alpha=0.0)
    wcsm = [ps.movements.wing_cross_section_movement.WingCrossSectionMovement(base_wing_cross_section=c)
            for c in wing.wing_cross_sections]
    wm = ps.movements.wing_movement.WingMovement(base_wing=wing, wing_cross_section_movements=wcsm,
                                                 ampLer_Gs_Cgs=(0.0, 0.0, H0), periodLer_Gs_Cgs=(0.0, 0.0, period))
    am = ps.movements.airplane_movement.AirplaneMovement(base_airplane=plane, wing_movements=[wm])
    om = ps.movements.operating_point_movement.OperatingPointMovement(base_operating_point=op)
    mv = ps.movements.movement.Movement(airplane_movements=[am], operating_point_movement=om, delta_time=dt,
                                        num_steps=CYCLES * per_cycle)
    solver = ps.unsteady_ring_vortex_lattice_method.UnsteadyRingVortexLatticeMethodSolver(
        ps.problems.UnsteadyProblem(movement=mv))
    solver.run(prescribed_wake=True, calculate_streamlines=False, show_progress=False)
    steps = solver.unsteady_problem.steady_problems
    cl = np.array([-float(sp.airplanes[0].forceCoefficients_W[2]) for sp in steps])
    z = np.array([float(sp.airplanes[0].wings[0].Ler_Gs_Cgs[2]) for sp in steps])
    t = np.arange(len(cl)) * dt
    # the plunge PteraSoftware applied, fitted like the lift: z = Im(zhat e^{iwt}) must be h0 sin(wt)
    zhat = _fit(t[-per_cycle:], z[-per_cycle:], w)
    if abs(zhat - (-1j * H0)) > 1e-6 * H0:
        raise RuntimeError(f"PteraSoftware plunge is not h0 sin(w t): fitted {zhat}")
    return _fit(t[-per_cycle:], cl[-per_cycle:], w)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    shared = pathlib.Path(__file__).resolve().parents[2] / "shared"
    tab = np.genfromtxt(shared / "reference" / "uvlm" / "theodorsen_table.csv", delimiter=",", names=True)
    lines = ["AR-20 plunging wing, 16 x 4 uniform panels, prescribed wake, last of 4 cycles; "
             "ratio = |CL| / |CL_Theodorsen|, phase = arg(CL / CL_Theodorsen)",
             f"{'k':>5}{'steps/cycle':>13}{'U dt / panel':>14}   {'code':<22}{'ratio':>8}{'phase [deg]':>13}"]
    for k, pc in ((0.2, 40), (0.5, 40), (0.5, 80)):
        i = int(np.argmin(np.abs(tab["k"] - k)))
        ref = (tab["plunge_CL_per_h0b_re"][i] + 1j * tab["plunge_CL_per_h0b_im"][i]) * 1j * (H0 / (0.5 * CHORD))
        ratio_dt = SPEED * (2 * np.pi / (2 * k * SPEED / CHORD) / pc) / (CHORD / 4)
        for name, amp in (("proprotor_jax", ours(k, pc)), ("PteraSoftware 5.1.0", ptera(k, pc))):
            if amp is None:
                lines.append(f"{k:>5}{pc:>13}{ratio_dt:>14.2f}   {name:<22}{'not installed':>21}")
                continue
            lines.append(f"{k:>5}{pc:>13}{ratio_dt:>14.2f}   {name:<22}{abs(amp) / abs(ref):>8.4f}"
                         f"{np.degrees(np.angle(amp / ref)):>+13.2f}")
            print(lines[-1], flush=True)
    text = "\n".join(lines)
    print("\n" + text)
    if args.out:
        pathlib.Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    sys.exit(main())
