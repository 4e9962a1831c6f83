"""UVLM benchmark: prints side-by-side tables (run: /tmp/venv/bin/python experiments/benchmarks/uvlm.py).

1. Free-wake wing, 20 x 4 panels, 60 steps (AR 8, alpha 5 deg, U dt / c = 1/16): this package
   (the full lattice, and its half mirrored about the symmetry plane, Wing(symmetric=True))
   vs PteraSoftware 5.1.0 (if importable; its symmetric wing, both halves meshed), all timed
   after compilation / JIT warm-up, CL at the last step side by side.
2. The paper-size rotor (3 blades x 20 stations x 4 chordwise, 3 revolutions x 20 steps, free
   wake, corrections), run in a child process (its own peak memory): forward time,
   forward + exact gradient (13 design variables via one reverse pass of thrust) time, their
   ratio, peak memory (max RSS of the child, compilation included), and Biot-Savart pair
   throughput. "pairs" are the (target, segment) pairs the kernel evaluates: with the native
   kernel the live wake rows only (empty preallocated slots are skipped at run time), with
   the JAX kernel every slot of its 3 chunked capacities.
3. Cost growth with the number of steps and of stations (a table, forward).

The machine's load average is printed at the start and the end: on the shared 2-core machine
other jobs change these timings by up to 2-3x.

Options: ``--wing-only`` runs part 1 alone; ``--quick`` skips the paper-size gradient (the longest part); ``--jax`` adds the
paper-size rows for the pure-JAX kernel (PROPROTOR_JAX_NATIVE=0; its gradient takes minutes).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import proprotor_jax as pj


def timed(fn, *args, repeats=1):
    out = fn(*args)
    jax.block_until_ready(out)
    t0 = time.perf_counter()
    for _ in range(repeats):
        out = fn(*args)
        jax.block_until_ready(out)
    return out, (time.perf_counter() - t0) / repeats


def peak_rss_gb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2


# ---- 1. wing vs PteraSoftware ---------------------------------------------------------------
def wing_ours(steps=60, symmetric=False):
    """The AR-8 wing: the full 20 x 4 lattice, or (symmetric) its half of 10 x 4 panels on
    y in [0, 4] mirrored about y = 0 (image vortices; the same lattice and answer)."""
    if symmetric:
        w = pj.uvlm.Wing.rectangle(span=4.0, chord=1.0, incidence=np.deg2rad(5.0), tip_leading_edge=(0.0, 4.0, 0.0),
                                   side=-1, num_span=10, num_chord=4, symmetric=True)
    else:
        w = pj.uvlm.Wing.rectangle(span=8.0, chord=1.0, incidence=np.deg2rad(5.0), side=1, num_span=20,
                                   num_chord=4)
    numerics = pj.uvlm.LatticeNumerics(num_steps=steps, dt=1.0 / 160.0)
    f = jax.jit(lambda: pj.uvlm.simulate(wing=w, v_inf=10.0, corrections=pj.uvlm.Corrections.none(),
                                         numerics=numerics).wing_lift_coefficient)
    t0 = time.perf_counter()
    jax.block_until_ready(f())
    first = time.perf_counter() - t0
    cl, t = timed(f, repeats=3)
    return float(cl[-1]), t, first


def wing_ptera(steps=60):
    try:
        import logging

        import pterasoftware as ps
    except Exception as exc:  # noqa: BLE001
        return None, None, f"PteraSoftware not importable: {exc}", None
    logging.disable(logging.WARNING)

    def build():
        airfoil = ps.geometry.airfoil.Airfoil(name="naca0012")
        root = ps.geometry.wing_cross_section.WingCrossSection(
            airfoil=airfoil, num_spanwise_panels=10, chord=1.0, spanwise_spacing="uniform",
            control_surface_symmetry_type="symmetric")
        tip = ps.geometry.wing_cross_section.WingCrossSection(
            airfoil=airfoil, num_spanwise_panels=None, chord=1.0, Lp_Wcsp_Lpp=(0.0, 4.0, 0.0),
            control_surface_symmetry_type="symmetric")
        wing = ps.geometry.wing.Wing(wing_cross_sections=[root, tip], symmetric=True,
                                     symmetryNormal_G=(0.0, 1.0, 0.0), symmetryPoint_G_Cg=(0.0, 0.0, 0.0),
                                     num_chordwise_panels=4, chordwise_spacing="uniform")
        plane = ps.geometry.airplane.Airplane(wings=[wing])
        op = ps.operating_point.OperatingPoint(vCg__E=10.0, alpha=5.0)
        wcsm = [ps.movements.wing_cross_section_movement.WingCrossSectionMovement(base_wing_cross_section=c)
                for c in wing.wing_cross_sections]
        wm = ps.movements.wing_movement.WingMovement(base_wing=wing, wing_cross_section_movements=wcsm)
        am = ps.movements.airplane_movement.AirplaneMovement(base_airplane=plane, wing_movements=[wm])
        om = ps.movements.operating_point_movement.OperatingPointMovement(base_operating_point=op)
        mv = ps.movements.movement.Movement(airplane_movements=[am], operating_point_movement=om,
                                            delta_time=1.0 / 160.0, num_steps=steps)
        return ps.problems.UnsteadyProblem(movement=mv)

    def run():
        prob = build()
        solver = ps.unsteady_ring_vortex_lattice_method.UnsteadyRingVortexLatticeMethodSolver(prob)
        solver.run(prescribed_wake=False, calculate_streamlines=False, show_progress=False)
        return solver

    try:
        run()  # numba JIT warm-up
        t0 = time.perf_counter()
        solver = run()
        t = time.perf_counter() - t0
        cl = solver.unsteady_problem.coefficients if hasattr(solver.unsteady_problem, "coefficients") else None
        try:
            # panels PteraSoftware solves for (its symmetric wing is meshed on both halves)
            panels = int(solver.unsteady_problem.steady_problems[-1].airplanes[0].num_panels)
        except Exception:  # noqa: BLE001
            panels = None
        try:
            ap = solver.unsteady_problem.steady_problems[-1].airplanes[0]
            cl = float(ap.forceCoefficients_W[2] * -1.0) if hasattr(ap, "forceCoefficients_W") else None
        except Exception:  # noqa: BLE001
            cl = None
        return cl, t, None, panels
    except Exception as exc:  # noqa: BLE001
        return None, None, f"PteraSoftware run failed: {type(exc).__name__}: {exc}", None


# ---- 2./3. rotor ------------------------------------------------------------------------------
BASE = pj.baseline_design()


def rotor_fns(num_stations, revs, spr):
    def thrust_torque(x):
        d = pj.Design(omega=x[0], chord_cp=x[1:7], twist_cp=x[7:13], cp_radii=BASE.cp_radii)
        rotor = pj.rotor_from_design(d, num_stations=num_stations)
        sim = pj.uvlm.simulate(rotor=rotor, v_inf=37.432, omega=d.omega,
                               numerics=pj.uvlm.LatticeNumerics(num_revolutions=revs, steps_per_revolution=spr))
        return sim.mean_thrust_last_revolution, sim.mean_torque_last_revolution

    fwd = jax.jit(thrust_torque)
    grad = jax.jit(jax.value_and_grad(lambda x: thrust_torque(x)[0]))
    return fwd, grad


def pair_count(num_stations, revs, spr, num_chord=4, initial_revs=1.0, blades=3, chunks=3):
    """Biot-Savart (target, segment) pairs of one forward run of the JAX kernel (symmetric
    rotor path, every slot of each chunk's preallocated wake; wake grids ordered by row with
    n + 1 placeholder segments per grid)."""
    n, m = num_stations, num_chord
    steps = revs * spr
    r0 = int(round(initial_revs * spr))
    cuts = [int(round(steps * (c + 1) / chunks)) for c in range(chunks)]
    total, start = 0, 0
    for end in cuts:
        cap = r0 + end
        wake_seg = blades * (cap + 1) * (2 * n + 1)
        bound_seg = blades * ((m + 1) * n + m * (n + 1))
        t1 = m * n + n
        t2 = (m + 1) * n + m * (n + 1) + cap * (n + 1)
        total += (end - start) * (t1 * wake_seg + t2 * (wake_seg + bound_seg))
        start = end
    return total


def live_pair_count(num_stations, revs, spr, num_chord=4, initial_revs=1.0, blades=3):
    """Pairs the native kernel evaluates in one forward run: at step k the wake holds
    r = r0 + k rings; live segments are rows 0..r, live nodes rows 0..r."""
    n, m = num_stations, num_chord
    steps = revs * spr
    r0 = int(round(initial_revs * spr))
    cap = r0 + steps
    bound_seg = blades * ((m + 1) * n + m * (n + 1))
    total = 0
    for k in range(steps):
        r = r0 + k
        wake_seg = blades * (r + 1) * (2 * n + 1)
        t1 = m * n + n
        t2 = (m + 1) * n + m * (n + 1) + min(r + 1, cap) * (n + 1)
        total += t1 * wake_seg + t2 * (wake_seg + bound_seg)
    return total


def wing_live_pairs(steps=60, n=20, m=4):
    bound_t = (m + 1) * n + m * (n + 1)
    total = 0
    for r in range(steps):
        wake = (r + 1) * (2 * n + 1)
        total += (m * n + n) * wake + (bound_t + (r + 1) * (n + 1)) * (bound_t + wake)
    return total


def paper_child(quick):
    """Child process: paper-size forward (+ gradient) timings as JSON on stdout."""
    backend = pj.uvlm.kernel.resolve_backend(None)
    x0 = jnp.concatenate([jnp.array([BASE.omega]), BASE.chord_cp * np.linspace(0.9, 1.1, 6), BASE.twist_cp])
    fwd, grad = rotor_fns(20, 3, 20)
    t0 = time.perf_counter()
    jax.block_until_ready(fwd(x0))
    out = dict(backend=backend, compile_fwd=time.perf_counter() - t0)
    (tt, qq), out["fwd"] = timed(fwd, x0, repeats=2)
    out["thrust"], out["torque"] = float(tt), float(qq)
    if not quick:
        t0 = time.perf_counter()
        jax.block_until_ready(grad(x0))
        out["compile_grad"] = time.perf_counter() - t0
        _, out["grad"] = timed(grad, x0)
    out["peak_rss_gb"] = peak_rss_gb()
    print("RESULT " + json.dumps(out))


def run_paper_child(quick, native=True):
    env = dict(os.environ)
    if not native:
        env["PROPROTOR_JAX_NATIVE"] = "0"
    cmd = [sys.executable, os.path.abspath(__file__), "--paper-child"] + (["--quick"] if quick else [])
    res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    for line in res.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"paper-size child failed:\n{res.stdout[-2000:]}\n{res.stderr[-4000:]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--jax", action="store_true")
    ap.add_argument("--paper-child", action="store_true")
    ap.add_argument("--wing-only", action="store_true")
    args = ap.parse_args()
    if args.paper_child:
        paper_child(args.quick)
        return
    native = pj.uvlm.native
    print(f"machine: {jax.devices()[0].platform}, {os.cpu_count()} CPUs, float64, JAX {jax.__version__}; "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"Biot-Savart kernel: {pj.uvlm.kernel.resolve_backend(None)}"
          + ("" if native.available() else f" (native unavailable: {native.unavailable_reason()})")
          + (f", {native.num_threads()} threads" if native.available() else ""))

    print("\n1. free-wake wing 20x4 panels, 60 steps (AR 8, alpha 5 deg, U dt/c = 1/16)")
    cl_o, t_o, first_o = wing_ours()
    cl_s, t_s, first_s = wing_ours(symmetric=True)
    cl_p, t_p, msg, panels = wing_ptera()
    print(f"{'code':<34}{'run [s]':>10}{'CL(last)':>12}{'first call [s]':>16}")
    print(f"{'proprotor_jax, full 20x4 lattice':<34}{t_o:>10.3f}{cl_o:>12.5f}{first_o:>16.1f}")
    print(f"{'proprotor_jax, 10x4 half + mirror':<34}{t_s:>10.3f}{cl_s:>12.5f}{first_s:>16.1f}")
    if t_p is not None:
        cl_txt = f"{cl_p:>12.5f}" if cl_p is not None else f"{'n/a':>12}"
        print(f"{'PteraSoftware 5.1.0':<34}{t_p:>10.3f}{cl_txt}"
              + (f"   ({panels} panels solved)" if panels else ""))
        print(f"speed-up: {t_p / t_o:.1f}x (full lattice), {t_p / t_s:.1f}x (half + mirror)")
    else:
        print(msg)
    wp = wing_live_pairs()
    print(f"proprotor_jax: {wp / 1e6:.0f} M live pairs -> {wp / t_o / 1e6:.0f} M pairs/s")
    if args.wing_only:
        print(f"\nload average at the end: {os.getloadavg()[0]:.2f}")
        return

    print("\n2. paper-size rotor: 3 blades x 20 stations x 4 chordwise, 3 rev x 20 steps, free wake")
    rows = [run_paper_child(args.quick, native=True)]
    if args.jax:
        rows.append(run_paper_child(args.quick, native=False))
    print(f"{'kernel':<8}{'fwd [s]':>9}{'fwd+grad [s]':>14}{'ratio':>7}{'compile f/g [s]':>17}"
          f"{'peak RSS [GB]':>15}{'M pairs':>9}{'M pairs/s':>11}{'T [N]':>10}{'Q [N m]':>10}")
    for r in rows:
        pairs = live_pair_count(20, 3, 20) if r["backend"] == "native" else pair_count(20, 3, 20)
        g = r.get("grad")
        gtxt = f"{g:>14.2f}{g / r['fwd']:>7.2f}" if g is not None else f"{'-':>14}{'-':>7}"
        comp = f"{r['compile_fwd']:.0f}/{r['compile_grad']:.0f}" if g is not None else f"{r['compile_fwd']:.0f}/-"
        print(f"{r['backend']:<8}{r['fwd']:>9.2f}{gtxt}{comp:>17}{r['peak_rss_gb']:>15.2f}{pairs / 1e6:>9.0f}"
              f"{pairs / r['fwd'] / 1e6:>11.0f}{r['thrust']:>10.3f}{r['torque']:>10.4f}")

    print("\n3. cost growth (forward, after compilation)")
    print(f"{'stations':>9}{'rev x spr':>11}{'steps':>7}{'time [s]':>10}{'M pairs':>9}{'M pairs/s':>11}")
    x0 = jnp.concatenate([jnp.array([BASE.omega]), BASE.chord_cp * np.linspace(0.9, 1.1, 6), BASE.twist_cp])
    count = live_pair_count if pj.uvlm.kernel.resolve_backend(None) == "native" else pair_count
    for n, revs, spr in ((8, 1, 20), (8, 2, 20), (8, 3, 20), (8, 4, 20), (12, 3, 20), (20, 3, 20), (30, 3, 20)):
        f, _ = rotor_fns(n, revs, spr)
        _, t = timed(f, x0)
        p = count(n, revs, spr)
        print(f"{n:>9}{f'{revs} x {spr}':>11}{revs * spr:>7}{t:>10.2f}{p / 1e6:>9.0f}{p / t / 1e6:>11.0f}")
    print(f"\nload average at the end: {os.getloadavg()[0]:.2f}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
