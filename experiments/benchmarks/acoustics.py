"""Benchmark: compact-F1A OASPL and its gradient for the study's case.

Case: baseline propeller (3 blades x 20 stations, 7000 rpm, V = 37.432 m/s, ISA sea level),
loads from pj.bemt.solve (or smooth synthetic loads if the BEMT is unavailable), the study's
microphone (4.3456, 2.2735, 2.7095) m moving with the rotor; default discretization
(128 source times over 2 revolutions, 128 observer times over 1 revolution, Akima).
Also 100 observers at once (one vmapped call). Times are after compilation (median of
repeats); compile times are reported separately.

Run: /tmp/venv/bin/python experiments/benchmarks/acoustics.py [--figures]
(--figures also writes the baseline's directivity, time history and spectrum to
experiments/figures/acoustics_*.png)
"""

from __future__ import annotations

import os
import pathlib
import platform
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import proprotor_jax as pj

MIC = jnp.array([4.3456, 2.2735, 2.7095])
V_INF = 37.432


def _timed(fn, *args, repeats=20):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    compile_s = time.perf_counter() - t0
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        samples.append(time.perf_counter() - t0)
    return compile_s, float(np.median(samples))


def main():
    air = pj.Atmosphere()
    design = pj.baseline_design()
    rotor = pj.rotor_from_design(design, num_stations=20)
    omega = design.omega
    try:
        sol = pj.bemt.solve(rotor, v_inf=V_INF, omega=omega, air=air)
        Np, Tp, source = sol.Np, sol.Tp, "pj.bemt.solve"
    except Exception as exc:  # pragma: no cover - BEMT missing
        s = (np.asarray(rotor.radii) - rotor.radii[0]) / (rotor.radii[-1] - rotor.radii[0])
        Np, Tp, source = jnp.asarray(600 * s + 40), jnp.asarray(90 * np.sqrt(s + 0.05)), f"synthetic ({exc})"

    def level(Np, Tp, omega, v_inf, observer):
        return pj.acoustics.rotor_oaspl(rotor, Np, Tp, omega, v_inf, observer, air)

    args = (Np, Tp, jnp.asarray(omega), jnp.asarray(V_INF), MIC)
    value = jax.jit(level)
    value_grad = jax.jit(jax.value_and_grad(level, argnums=(0, 1, 2, 3, 4)))
    angles = jnp.linspace(0.05, np.pi - 0.05, 100)
    obs100 = pj.acoustics.observer_arc(float(jnp.linalg.norm(MIC)), angles, plane="xy")
    value100 = jax.jit(level)
    grad100 = jax.jit(jax.value_and_grad(lambda *a: jnp.sum(level(*a)), argnums=(0, 1, 2, 3)))
    args100 = args[:4] + (obs100,)

    rows = []
    for label, fn, a in (("1 observer: OASPL", value, args),
                         ("1 observer: OASPL + gradient", value_grad, args),
                         ("100 observers (vmap): OASPL", value100, args100),
                         ("100 observers: sum OASPL + gradient", grad100, args100)):
        c, t = _timed(fn, *a, repeats=20 if "1 observer" in label else 5)
        rows.append((label, c, t))

    print(f"compact F1A benchmark: {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPU cores, jax {jax.__version__}, {jax.devices()[0].platform}")
    print(f"loads: {source}; OASPL at the study microphone = {float(value(*args)):.6f} dB")
    print(f"{'case':<38} {'compile [s]':>12} {'run [ms]':>10}")
    for label, c, t in rows:
        print(f"{label:<38} {c:12.2f} {1e3 * t:10.2f}")

    if "--figures" in sys.argv:
        from proprotor_jax.plotting.acoustics import plot_directivity, plot_history, plot_spectrum

        out = pathlib.Path(__file__).resolve().parents[1] / "figures"
        out.mkdir(exist_ok=True)
        hist = pj.acoustics.steady_rotor_noise(rotor, Np, Tp, omega, V_INF, MIC, True, air)
        plot_history(hist, out / "acoustics_baseline_history.png", title="baseline, study microphone")
        plot_spectrum(hist, out / "acoustics_baseline_spectrum.png", num_blades=3)
        fixed = pj.acoustics.directivity(rotor, Np, Tp, omega, V_INF, obs100, air,
                                         observer_moves_with_rotor=False)
        plot_directivity(np.asarray(angles), np.stack([np.asarray(value100(*args100)), np.asarray(fixed)]),
                         out / "acoustics_baseline_directivity.png",
                         title=f"baseline OASPL [dB], r = {float(jnp.linalg.norm(MIC)):.2f} m, 0 deg = +x",
                         labels=["moving with the rotor", "fixed in the air"])
        print(f"figures written to {out}")


if __name__ == "__main__":
    main()
