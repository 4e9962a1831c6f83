"""Benchmark: BEMT solve, solve + gradient, and batched throughput.

Case: the study's baseline propeller (pj.rotor_from_design(pj.baseline_design()), 3 blades x
20 stations, NACA 0012 Re-dependent polar), V = 37.432 m/s, omega = 733.04 rad/s (7000 rpm),
ISA sea level, no Mach correction.

Rows (times after compilation; best and median of repeats; compile time separate):
* solve: thrust and efficiency from pj.bemt.solve, with the native root finder (when it
  builds) and with the pure-JAX one in the same run (the ratio is the machine-independent
  number);
* solve + gradient: d(efficiency, thrust)/d(chord (20), twist (20), omega) by reverse mode
  (jax.jacrev, implicit-function derivatives of the inflow angles); also with a
  single-Reynolds-number polar (the Re = 2e5 row), to show the cost of the Re-dependent lookup;
* batched: 1000 perturbed designs (chord, twist) under jax.vmap, value and value+gradient.
Reference point (WISDEM's Fortran CCBlade with analytic derivatives): 1.9 ms value, 3.9 ms
value + derivatives; timed side by side if ``wisdem`` is importable.

Run: /tmp/venv/bin/python experiments/benchmarks/bemt.py [--profile]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

import proprotor_jax as pj

V_INF, OMEGA = 37.432, 733.04


def _timed(fn, *args, repeats=200):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    compile_s = time.perf_counter() - t0
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        samples.append(time.perf_counter() - t0)
    return compile_s, float(np.min(samples)), float(np.median(samples))


def _with(rotor, chord, twist):
    return pj.Rotor(rotor.radii, chord, twist, rotor.hub_radius, rotor.tip_radius,
                    rotor.num_blades, polar=rotor.polar)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--profile", action="store_true", help="time the solver stages too")
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    rotor = pj.rotor_from_design(pj.baseline_design())

    from proprotor_jax.bemt import native

    native_ok = native.available()
    finder = "native" if native_ok else "jax"

    def metrics_with(root_finder):
        def metrics(chord, twist, omega):
            sol = pj.bemt.solve(_with(rotor, chord, twist), V_INF, omega, root_finder=root_finder)
            return jnp.stack([sol.efficiency, sol.thrust])
        return metrics

    metrics = metrics_with(finder)

    def value_and_gradient(f):
        return jax.jit(lambda c, t, o: (f(c, t, o), jax.jacrev(f, argnums=(0, 1, 2))(c, t, o)))

    value = jax.jit(metrics)
    value_grad = value_and_gradient(metrics)
    x = (rotor.chord, rotor.twist, jnp.asarray(OMEGA))
    rows = [(f"solve (efficiency, thrust), {finder} roots", *_timed(value, *x, repeats=args.repeats), 1),
            (f"solve + gradient, {finder} roots", *_timed(value_grad, *x, repeats=args.repeats), 1)]
    if native_ok:  # the pure-JAX root finder in the same run, for the ratio
        rows += [("solve (efficiency, thrust), JAX roots", *_timed(jax.jit(metrics_with("jax")), *x,
                                                                  repeats=args.repeats), 1),
                 ("solve + gradient, JAX roots", *_timed(value_and_gradient(metrics_with("jax")), *x,
                                                         repeats=args.repeats), 1)]
    else:
        print(f"native root finder unavailable ({native.unavailable_reason()}): JAX roots only")

    # the same rotor with a single-Reynolds-number polar (the NACA 0012 row at Re = 2e5): the
    # Re-dependent lookup's share of the cost
    polar = rotor.polar
    row = int(np.argmin(np.abs(np.asarray(polar.log10_reynolds) - np.log10(2e5))))
    single = pj.Polar(polar.alpha, polar.cl_table[row], polar.cd_table[row], name="naca0012_re2e5")
    rotor_single = pj.Rotor(rotor.radii, rotor.chord, rotor.twist, rotor.hub_radius,
                            rotor.tip_radius, rotor.num_blades, polar=single)

    def metrics_single(chord, twist, omega):
        sol = pj.bemt.solve(_with(rotor_single, chord, twist), V_INF, omega, root_finder=finder)
        return jnp.stack([sol.efficiency, sol.thrust])

    single_grad = jax.jit(lambda c, t, o: (metrics_single(c, t, o),
                                           jax.jacrev(metrics_single, argnums=(0, 1, 2))(c, t, o)))
    rows.append(("solve + gradient, single-Re polar (2e5)", *_timed(single_grad, *x,
                                                                   repeats=args.repeats), 1))

    rng = np.random.default_rng(0)
    nb = 1000
    chords = jnp.asarray(np.asarray(rotor.chord) * (1 + 0.2 * rng.uniform(-1, 1, (nb, 20))))
    twists = jnp.asarray(np.asarray(rotor.twist) + np.deg2rad(3) * rng.uniform(-1, 1, (nb, 20)))
    omegas = jnp.full((nb,), OMEGA)
    batch_value = jax.jit(jax.vmap(metrics))
    batch_grad = jax.jit(jax.vmap(lambda c, t, o: jax.jacrev(metrics, argnums=(0, 1, 2))(c, t, o)))
    reps = max(3, args.repeats // 50)
    rows.append(("batched 1000 designs: value", *_timed(batch_value, chords, twists, omegas,
                                                        repeats=reps), nb))
    rows.append(("batched 1000 designs: value + gradient",
                 *_timed(batch_grad, chords, twists, omegas, repeats=reps), nb))

    if args.profile:
        from proprotor_jax.bemt import residual as res
        from proprotor_jax.bemt import root
        inp = res.StationInputs(rotor=rotor, vx=V_INF * jnp.ones(20), vy=OMEGA * rotor.radii,
                                pitch=jnp.asarray(0.0), air=pj.Atmosphere(),
                                mach_factor=jnp.asarray(0.0))
        cfg = res.Config()
        phi = jnp.full(20, 0.3)
        stages = [
            ("  residual, 20 stations", jax.jit(lambda i: res.evaluate(phi, i, cfg))),
            ("  residual + dR/dphi", jax.jit(lambda i: root.value_and_slope(phi, i, cfg))),
            ("  polar lookup, 20 points", jax.jit(lambda i: i.rotor.section_coefficients(
                phi, jnp.full(20, 2e5)))),
            ("  bracket (4 x 10 samples)", jax.jit(lambda i: root.bracket(i, cfg))),
            ("  station solve (bracket + Newton + outputs)", jax.jit(lambda i: root.solve_stations(cfg, i))),
            ("  outputs at phi", jax.jit(lambda i: res.evaluate(phi, i, cfg, outputs=True))),
        ]
        for name, fn in stages:
            rows.append((name, *_timed(fn, inp, repeats=args.repeats), 1))

    print(f"BEMT benchmark: baseline rotor, 20 stations, NACA 0012 Re-dependent polar; "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPU cores, "
          f"jax {jax.__version__} ({jax.default_backend()}), float64")
    print(f"{'case':45s} {'compile [s]':>11s} {'best [ms]':>10s} {'median [ms]':>11s} "
          f"{'per item [us]':>13s}")
    for name, comp, best, med, count in rows:
        per = f"{best / count * 1e6:13.2f}" if count > 1 else f"{'':13s}"
        print(f"{name:45s} {comp:11.2f} {best * 1e3:10.3f} {med * 1e3:11.3f} {per}")
    if native_ok:
        t = {name: best for name, _, best, _, _ in rows}
        print(f"native / JAX root finder, best times: value {t['solve (efficiency, thrust), native roots'] / t['solve (efficiency, thrust), JAX roots']:.2f}, "
              f"value + gradient {t['solve + gradient, native roots'] / t['solve + gradient, JAX roots']:.2f}")
    for name, _compile, best, _median, count in rows:
        if count > 1:
            print(f"{name}: {count / best:,.0f} designs/s (best)")
    try:
        import wisdem  # noqa: F401
        print("wisdem is importable: side-by-side timing not implemented in this script")
    except ImportError:
        print("wisdem not importable: no side-by-side CCBlade (Fortran) timing; the reference "
              "figures quoted are 1.9 ms value / 3.9 ms with derivatives.")


if __name__ == "__main__":
    main()
