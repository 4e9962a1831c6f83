"""Public entry points called as a user calls them: does a second call reuse the compiled program?

    python experiments/benchmarks/public_calls.py [--repeats 3] [--no-ptera]

1. ``pj.uvlm.simulate`` on the AR-8 wing of issue 24 (20 x 4 panels, chord c = 0.2 m, span
   8 c, incidence 5 deg, v_inf 10 m/s, dt = c / (4 v_inf), 60 steps, free wake,
   ``Corrections.none()``), called ``--repeats`` times in a row with the same arguments, no
   wrapper: the first call pays validation, tracing and compilation, every later one should
   pay only validation and the run. Beside it the same call inside the user's own
   ``eqx.filter_jit`` (its first call, then the best of ``--repeats``), and PteraSoftware
   5.1.0 on the same wing (its symmetric wing, 10 x 4 panels per half, both halves solved;
   first run with numba's compilation, then a second run) when it is importable
   (``pip install PteraSoftware==5.1.0``; else "n/a").
2. ``pj.bemt.solve`` (the baseline design, 20 stations, v_inf 37.432 m/s) called twice, and
   inside ``jax.jit``.

Targets (issue 24, item 0): the second public call <= 1.5 x the wrapped call, and >= 10 x
faster than PteraSoftware in the same run. Every ratio is measured in this run (the shared
2-core machine's load, printed, moves absolute times by 2-3 x). The first call's time depends
on JAX's persistent compilation cache (on by default in proprotor_jax; its state is printed):
with ``PROPROTOR_JAX_COMPILATION_CACHE=0`` it is a cold compile.
"""

from __future__ import annotations

import argparse
import logging
import os
import time

import equinox as eqx
import jax
import numpy as np

import proprotor_jax as pj
from proprotor_jax import compilation_cache

CHORD, SPEED, STEPS, ALPHA_DEG = 0.2, 10.0, 60, 5.0
DT = CHORD / (4.0 * SPEED)


def wing():
    return pj.uvlm.Wing.rectangle(span=8.0 * CHORD, chord=CHORD, incidence=np.deg2rad(ALPHA_DEG), side=1,
                                  num_span=20, num_chord=4)


def public_call(w):
    """The call as a user writes it: returns the last-step lift coefficient (a float)."""
    sim = pj.uvlm.simulate(wing=w, v_inf=SPEED, corrections=pj.uvlm.Corrections.none(),
                           numerics=pj.uvlm.LatticeNumerics(num_steps=STEPS, dt=DT))
    return float(sim.wing_lift_coefficient[-1])


def timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return time.perf_counter() - t0, out


def ours(repeats):
    w = wing()
    public = [timed(public_call, w) for _ in range(repeats)]
    wrapped_fn = eqx.filter_jit(lambda w_: pj.uvlm.simulate(
        wing=w_, v_inf=SPEED, corrections=pj.uvlm.Corrections.none(),
        numerics=pj.uvlm.LatticeNumerics(num_steps=STEPS, dt=DT)).wing_lift_coefficient[-1])
    wrapped_first = timed(lambda: float(wrapped_fn(w)))
    wrapped = min(timed(lambda: float(wrapped_fn(w))) for _ in range(repeats))
    return public, wrapped_first, wrapped


def ptera_case():
    """The same wing in PteraSoftware 5.1.0 (driven as experiments/benchmarks/uvlm.py and
    experiments/plunge_vs_pterasoftware.py do): a symmetric wing of 10 x 4 panels per half."""
    import pterasoftware as ps

    airfoil = ps.geometry.airfoil.Airfoil(name="naca0012")
    root = ps.geometry.wing_cross_section.WingCrossSection(
        airfoil=airfoil, num_spanwise_panels=10, chord=CHORD, spanwise_spacing="uniform",
        control_surface_symmetry_type="symmetric")
    tip = ps.geometry.wing_cross_section.WingCrossSection(
        airfoil=airfoil, num_spanwise_panels=None, chord=CHORD, Lp_Wcsp_Lpp=(0.0, 4.0 * CHORD, 0.0),
        control_surface_symmetry_type="symmetric")
    ps_wing = ps.geometry.wing.Wing(wing_cross_sections=[root, tip], symmetric=True,
                                    symmetryNormal_G=(0.0, 1.0, 0.0), symmetryPoint_G_Cg=(0.0, 0.0, 0.0),
                                    num_chordwise_panels=4, chordwise_spacing="uniform")
    plane = ps.geometry.airplane.Airplane(wings=[ps_wing])
    op = ps.operating_point.OperatingPoint(vCg__E=SPEED, alpha=ALPHA_DEG)
    wcsm = [ps.movements.wing_cross_section_movement.WingCrossSectionMovement(base_wing_cross_section=c)
            for c in ps_wing.wing_cross_sections]
    wm = ps.movements.wing_movement.WingMovement(base_wing=ps_wing, wing_cross_section_movements=wcsm)
    am = ps.movements.airplane_movement.AirplaneMovement(base_airplane=plane, wing_movements=[wm])
    om = ps.movements.operating_point_movement.OperatingPointMovement(base_operating_point=op)
    mv = ps.movements.movement.Movement(airplane_movements=[am], operating_point_movement=om,
                                        delta_time=DT, num_steps=STEPS)
    solver = ps.unsteady_ring_vortex_lattice_method.UnsteadyRingVortexLatticeMethodSolver(
        ps.problems.UnsteadyProblem(movement=mv))
    solver.run(prescribed_wake=False, calculate_streamlines=False, show_progress=False)
    airplane = solver.unsteady_problem.steady_problems[-1].airplanes[0]
    return -float(airplane.forceCoefficients_W[2]), int(airplane.num_panels)


def ptera():
    """(first run [s], second run [s], CL, panels) or a reason string."""
    try:
        import pterasoftware  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any import failure: report it, print n/a
        return f"PteraSoftware 5.1.0 not importable ({type(exc).__name__}: {exc})"
    logging.disable(logging.WARNING)
    try:
        first, _ = timed(ptera_case)  # includes numba's compilation of its kernels
        second, (cl, panels) = timed(ptera_case)
    except Exception as exc:  # noqa: BLE001
        return f"PteraSoftware run failed ({type(exc).__name__}: {exc})"
    return first, second, cl, panels


def bemt(repeats):
    design = pj.baseline_design()
    rotor = pj.rotor_from_design(design, num_stations=20)
    omega = float(design.omega)

    def call(r):
        return float(pj.bemt.solve(r, v_inf=37.432, omega=omega).thrust)

    public = [timed(call, rotor) for _ in range(2)]
    jitted_fn = jax.jit(lambda r: pj.bemt.solve(r, v_inf=37.432, omega=omega).thrust)
    timed(lambda: float(jitted_fn(rotor)))
    jitted = min(timed(lambda: float(jitted_fn(rotor))) for _ in range(max(repeats, 5)))
    return public, jitted


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="public calls in a row (>= 2)")
    parser.add_argument("--no-ptera", action="store_true", help="skip PteraSoftware")
    args = parser.parse_args()
    if args.repeats < 2:
        raise ValueError(f"--repeats must be >= 2 (a first and a second call), got {args.repeats}")
    native = pj.uvlm.native
    cache = "on" if compilation_cache.enabled_by_environment() else "off"
    print(f"machine: {jax.devices()[0].platform}, {os.cpu_count()} CPUs, float64, JAX {jax.__version__}; "
          f"Biot-Savart kernel {pj.uvlm.kernel.resolve_backend(None)}"
          + (f" ({native.num_threads()} threads)" if native.available() else "")
          + f"; persistent compilation cache {cache}; load average {os.getloadavg()[0]:.2f}")

    public, wrapped_first, wrapped = ours(args.repeats)
    pt = "PteraSoftware skipped (--no-ptera)" if args.no_ptera else ptera()
    print(f"\n1. AR-8 wing, 20 x 4 panels, {STEPS} steps (c = {CHORD} m, {ALPHA_DEG:g} deg, "
          f"v_inf {SPEED:g} m/s, dt = c / (4 v_inf)), free wake, Corrections.none()")
    print("| call | time [s] | CL (last step) | time / wrapped call | PteraSoftware (2nd run) / time |")
    print("|---|---|---|---|---|")
    pt_time = pt[1] if isinstance(pt, tuple) else None

    def row(name, t, cl):
        speedup = f"{pt_time / t:.1f}" if pt_time is not None else "n/a"
        print(f"| {name} | {t:.3f} | {cl:.5f} | {t / wrapped[0]:.2f} | {speedup} |")

    for k, (t, cl) in enumerate(public):
        row(f"pj.uvlm.simulate, call {k + 1}", t, cl)
    row("eqx.filter_jit(simulate), first call", *wrapped_first)
    row(f"eqx.filter_jit(simulate), best of {args.repeats}", *wrapped)
    if isinstance(pt, tuple):
        first, second, cl, panels = pt
        print(f"| PteraSoftware 5.1.0, first run (numba compiles) | {first:.3f} | {cl:.5f} "
              f"| {first / wrapped[0]:.2f} | |")
        print(f"| PteraSoftware 5.1.0, second run ({panels} panels) | {second:.3f} | {cl:.5f} "
              f"| {second / wrapped[0]:.2f} | 1.0 |")
    else:
        print(f"| PteraSoftware 5.1.0 | n/a | n/a | n/a | n/a |\n{pt}")
    second = public[1][0]
    print(f"second public call / wrapped call: {second / wrapped[0]:.2f} (target <= 1.5); "
          + (f"PteraSoftware second run / second public call: {pt_time / second:.1f} (target >= 10)"
             if pt_time is not None else "PteraSoftware: n/a"))

    public_b, jitted_b = bemt(args.repeats)
    print("\n2. pj.bemt.solve, baseline design, 20 stations, v_inf 37.432 m/s")
    print("| call | time [ms] | thrust [N] | time / jitted call |")
    print("|---|---|---|---|")
    for k, (t, thrust) in enumerate(public_b):
        print(f"| pj.bemt.solve, call {k + 1} | {1e3 * t:.2f} | {thrust:.5f} | {t / jitted_b[0]:.1f} |")
    print(f"| jax.jit(solve), best of {max(args.repeats, 5)} | {1e3 * jitted_b[0]:.3f} | {jitted_b[1]:.5f} | 1.0 |")
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
